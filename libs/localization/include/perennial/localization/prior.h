#pragma once
// Prior poses of the localization loop (METHOD.md, step 1): the last refined pose composed with
// the wheel-odometry motion since then, or, for a recording without odometry, a constant-velocity
// model over the last two refined poses.
#include <cstdint>
#include <optional>
#include <vector>

#include "perennial/geometry/rigid3d.h"
#include "perennial/msg/messages.h"

namespace perennial::localization {

// The body motion measured by wheel odometry between any two times it covers.
//
// Increments are composed in time order; within one increment the motion is taken at constant
// velocity (interpolated, slerp + lerp), which is exact at increment boundaries and, for 50 Hz
// odometry at vehicle speeds, off by the chord-versus-arc difference of one 20 ms increment
// (sub-millimetre) in between. A gap between increments counts as standing still: odometry that
// stops reporting is a stopped vehicle or a lost message, and neither is better guessed.
//
// Increments are added as they arrive (Add), or all at once from a recording; the result is the
// same. A long-running tracker drops what it no longer needs with DropBefore.
class OdometryIntegrator {
 public:
  OdometryIntegrator() = default;
  // Add for each increment in order.
  explicit OdometryIntegrator(const std::vector<msg::WheelOdometry>& increments);

  // Appends the next increment. Throws InputError, and keeps what it holds, when the increment is
  // not finite, has start > end, or starts before the previous one ends (increments must arrive
  // sorted and must not overlap).
  void Add(const msg::WheelOdometry& increment);
  // Forgets the knots before `stamp_ns`, keeping one at or before it so that Motion from
  // `stamp_ns` on stays exact.
  void DropBefore(int64_t stamp_ns);

  bool empty() const { return stamps_ns_.empty(); }
  int64_t start_ns() const { return stamps_ns_.front(); }
  int64_t end_ns() const { return stamps_ns_.back(); }

  // body(from_ns)_from_body(to_ns): where the body is at `to_ns` seen from where it was at
  // `from_ns`. nullopt when either time lies outside [start_ns(), end_ns()].
  std::optional<geometry::Rigid3d> Motion(int64_t from_ns, int64_t to_ns) const;

 private:
  // odom_from_body at a covered time.
  geometry::Rigid3d PoseAt(int64_t stamp_ns) const;

  // Knots of the integrated trajectory: odom_from_body at stamps_ns_[i]. Each increment adds its
  // start knot (if not equal to the previous end) and its end knot.
  std::vector<int64_t> stamps_ns_;
  std::vector<geometry::Rigid3d> odom_from_body_;
  size_t added_ = 0;  // increments added, for error messages
};

// Extrapolates the last two poses at constant linear and angular velocity (screw-free: rotation
// and translation extrapolated independently, the same approximation the odometry uses).
class ConstantVelocityModel {
 public:
  void Update(int64_t stamp_ns, const geometry::Rigid3d& map_from_body);
  void Reset() { count_ = 0; }
  // nullopt before the first Update; the last pose after one Update (no velocity known yet).
  std::optional<geometry::Rigid3d> Predict(int64_t stamp_ns) const;

 private:
  int count_ = 0;
  int64_t previous_ns_ = 0;
  int64_t last_ns_ = 0;
  geometry::Rigid3d previous_;
  geometry::Rigid3d last_;
};

// `delta` scaled by `s` along the constant-velocity path: rotation angle and translation times s.
geometry::Rigid3d ScaleMotion(const geometry::Rigid3d& delta, double s);

}  // namespace perennial::localization
