#pragma once
// A rig's reprojection residual on a quaternion pose, with its analytic Jacobian, for Ceres
// problems on the unit-quaternion manifold (the session's adjustment, mapping/session_adjustment),
// kept free of Ceres so that it can be checked on its own. The pose solver's refinement has its
// own six-unknown form (pose_refinement.h).
//
// The refined pose is body_from_map as a quaternion q (Eigen's coefficient order x, y, z, w, as
// ceres::EigenQuaternionManifold expects) and a translation t:
//
//   point_in_body   = q * point_in_map + t
//   point_in_camera = camera_from_body * point_in_body
//   residual        = Project(point_in_camera) - observed pixel         (pixels)
#include <Eigen/Core>
#include <Eigen/Geometry>

#include "perennial/geometry/camera.h"
#include "perennial/geometry/rigid3d.h"

namespace perennial::localization {

// Evaluates the residual (2) and, when the pointers are not null, its Jacobians with respect to
// the quaternion coefficients (2x4, d/d(x, y, z, w)) and the translation (2x3). The quaternion
// Jacobian is that of the rotation formula p + 2w (v x p) + 2 v x (v x p), which equals q * p on
// the unit sphere; the manifold's Plus keeps q there, so chaining it with the manifold's
// PlusJacobian gives the derivative along the sphere. Returns false when the point projects
// outside the camera model (behind a perspective camera or beyond the fish-eye's one-to-one
// range): no residual exists there. A point projecting outside the image has one.
bool PoseReprojectionResidual(const geometry::Camera& camera,
                              const geometry::Rigid3d& camera_from_body,
                              const Eigen::Vector3d& point_in_map, const Eigen::Vector2d& pixel,
                              const double* body_from_map_rotation_xyzw,
                              const double* body_from_map_translation, Eigen::Vector2d* residual,
                              Eigen::Matrix<double, 2, 4>* jacobian_rotation,
                              Eigen::Matrix<double, 2, 3>* jacobian_translation);

}  // namespace perennial::localization
