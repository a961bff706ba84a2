#include "perennial/localization/pose_solver_residual.h"

namespace perennial::localization {

using geometry::Skew;

bool PoseReprojectionResidual(const geometry::Camera& camera,
                              const geometry::Rigid3d& camera_from_body,
                              const Eigen::Vector3d& point_in_map, const Eigen::Vector2d& pixel,
                              const double* body_from_map_rotation_xyzw,
                              const double* body_from_map_translation, Eigen::Vector2d* residual,
                              Eigen::Matrix<double, 2, 4>* jacobian_rotation,
                              Eigen::Matrix<double, 2, 3>* jacobian_translation) {
  const Eigen::Map<const Eigen::Vector3d> v(body_from_map_rotation_xyzw);
  const double w = body_from_map_rotation_xyzw[3];
  const Eigen::Map<const Eigen::Vector3d> t(body_from_map_translation);
  const Eigen::Vector3d& p = point_in_map;

  // Eigen's own formula for q * p, spelled out so that the Jacobian below is of the same function.
  const Eigen::Vector3d v_cross_p = v.cross(p);
  const Eigen::Vector3d point_in_body = p + 2.0 * w * v_cross_p + 2.0 * v.cross(v_cross_p) + t;
  const Eigen::Matrix3d camera_rotation = camera_from_body.RotationMatrix();
  const Eigen::Vector3d point_in_camera =
      camera_rotation * point_in_body + camera_from_body.translation;

  const bool want_jacobian = jacobian_rotation != nullptr || jacobian_translation != nullptr;
  Eigen::Matrix<double, 2, 3> d_pixel_d_camera;
  const geometry::Projection projection = want_jacobian
                                              ? camera.Project(point_in_camera, &d_pixel_d_camera)
                                              : camera.Project(point_in_camera);
  if (projection.status != geometry::ProjectionStatus::kValid &&
      projection.status != geometry::ProjectionStatus::kOutsideImage) {
    return false;
  }
  *residual = projection.pixel - pixel;
  if (!want_jacobian) return true;

  const Eigen::Matrix<double, 2, 3> d_pixel_d_body = d_pixel_d_camera * camera_rotation;
  if (jacobian_translation != nullptr) *jacobian_translation = d_pixel_d_body;
  if (jacobian_rotation != nullptr) {
    // d/dv [2w (v x p)] = -2w [p]x ;  d/dv [2 v x (v x p)] = 2 ((v.p) I + v p^T - 2 p v^T).
    Eigen::Matrix<double, 3, 4> d_body_d_q;
    d_body_d_q.leftCols<3>() =
        -2.0 * w * Skew(p) + 2.0 * (v.dot(p) * Eigen::Matrix3d::Identity() + v * p.transpose() -
                                    2.0 * p * v.transpose());
    d_body_d_q.col(3) = 2.0 * v_cross_p;
    *jacobian_rotation = d_pixel_d_body * d_body_d_q;
  }
  return true;
}

}  // namespace perennial::localization
