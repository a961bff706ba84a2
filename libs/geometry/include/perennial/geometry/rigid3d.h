#pragma once
// Rigid transforms of 3D space, named after the frames they map between: `target_from_source`
// maps a point expressed in `source` to the same point expressed in `target`:
//
//   point_in_world = world_from_body * point_in_body
//   world_from_camera = world_from_body * body_from_camera
#include <Eigen/Core>
#include <Eigen/Geometry>

namespace perennial::geometry {

// A rotation followed by a translation: x -> rotation * x + translation.
// Invariant: `rotation` is a unit quaternion. Every function here that builds a Rigid3d keeps it;
// code that writes the members directly must keep it too (Normalized() restores it).
struct Rigid3d {
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();

  Rigid3d() = default;
  Rigid3d(const Eigen::Quaterniond& rotation_in, const Eigen::Vector3d& translation_in)
      : rotation(rotation_in), translation(translation_in) {}

  static Rigid3d Identity() { return Rigid3d(); }

  // source_from_target for a target_from_source.
  Rigid3d Inverse() const {
    const Eigen::Quaterniond inverse_rotation = rotation.conjugate();
    return Rigid3d(inverse_rotation, -(inverse_rotation * translation));
  }

  // The same transform with the rotation re-normalized (after accumulating round-off).
  Rigid3d Normalized() const { return Rigid3d(rotation.normalized(), translation); }

  Eigen::Matrix3d RotationMatrix() const { return rotation.toRotationMatrix(); }
  Eigen::Matrix<double, 3, 4> ToMatrix3x4() const;
  Eigen::Matrix4d ToMatrix4() const;

  // From a homogeneous matrix whose top-left 3x3 block is a rotation up to round-off (text files
  // keep 6 to 9 significant digits). The block is re-orthonormalized to the nearest rotation (in
  // the Frobenius norm, by SVD). Throws InputError when a singular value of the block differs from
  // 1 by more than `tolerance`, when the block is a reflection (det < 0), when a value is not
  // finite, or (FromMatrix4) when the last row is not (0 0 0 1) within `tolerance`.
  static Rigid3d FromMatrix3x4(const Eigen::Matrix<double, 3, 4>& matrix,
                               double tolerance = kDefaultOrthonormalityTolerance);
  static Rigid3d FromMatrix4(const Eigen::Matrix4d& matrix,
                             double tolerance = kDefaultOrthonormalityTolerance);

  // A rotation block written with 6 significant digits (KITTI ground truth: %e with 6 decimals)
  // has singular values within about 3 * 5e-7 of 1, float-precision output (ORB-SLAM) within
  // 1e-7; 1e-4 accepts both with a wide margin while still rejecting a scaled or sheared block.
  static constexpr double kDefaultOrthonormalityTolerance = 1e-4;
};

inline Rigid3d operator*(const Rigid3d& a_from_b, const Rigid3d& b_from_c) {
  return Rigid3d(a_from_b.rotation * b_from_c.rotation,
                 a_from_b.translation + a_from_b.rotation * b_from_c.translation);
}

inline Eigen::Vector3d operator*(const Rigid3d& target_from_source,
                                 const Eigen::Vector3d& point_in_source) {
  return target_from_source.rotation * point_in_source + target_from_source.translation;
}

// Pose at fraction `t` between `a` (t = 0) and `b` (t = 1): rotation by slerp along the shorter
// arc, translation by linear interpolation. `t` outside [0, 1] extrapolates.
Rigid3d Interpolate(const Rigid3d& a, const Rigid3d& b, double t);

// The cross-product matrix: Skew(v) * x = v.cross(x).
inline Eigen::Matrix3d Skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return m;
}

// Angle in radians, in [0, pi], of the rotation that takes orientation `a` to orientation `b`.
double RotationAngleBetween(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b);

}  // namespace perennial::geometry
