#include "perennial/localization/prior.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "perennial/common/error.h"

namespace perennial::localization {
namespace {

geometry::Rigid3d ToRigid(const msg::Pose& pose) {
  return geometry::Rigid3d(pose.orientation.normalized(), pose.position);
}

}  // namespace

geometry::Rigid3d ScaleMotion(const geometry::Rigid3d& delta, double s) {
  const Eigen::AngleAxisd axis_angle(delta.rotation);
  return geometry::Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(axis_angle.angle() * s, axis_angle.axis())),
                           delta.translation * s);
}

OdometryIntegrator::OdometryIntegrator(const std::vector<msg::WheelOdometry>& increments) {
  for (const msg::WheelOdometry& m : increments) Add(m);
}

void OdometryIntegrator::Add(const msg::WheelOdometry& m) {
  const std::string where = "wheel odometry increment " + std::to_string(added_) + " (stamp " +
                            std::to_string(m.header.stamp_ns) + " ns)";
  if (m.start_stamp_ns > m.header.stamp_ns) throw InputError(where + " starts after it ends");
  if (!m.previous_from_current.position.allFinite() || !m.previous_from_current.orientation.coeffs().allFinite() ||
      m.previous_from_current.orientation.norm() < 0.5) {
    throw InputError(where + " is not a finite rigid motion");
  }
  if (!stamps_ns_.empty() && m.start_stamp_ns < stamps_ns_.back()) {
    throw InputError(where + " starts before the previous increment ends (" + std::to_string(stamps_ns_.back()) +
                     " ns): increments must be sorted and disjoint");
  }
  ++added_;
  geometry::Rigid3d odom_from_body = odom_from_body_.empty() ? geometry::Rigid3d::Identity() : odom_from_body_.back();
  if (stamps_ns_.empty() || m.start_stamp_ns > stamps_ns_.back()) {
    stamps_ns_.push_back(m.start_stamp_ns);  // a gap: the body stood still until this start
    odom_from_body_.push_back(odom_from_body);
  }
  odom_from_body = (odom_from_body * ToRigid(m.previous_from_current)).Normalized();
  if (m.header.stamp_ns == stamps_ns_.back()) {
    odom_from_body_.back() = odom_from_body;  // an instantaneous increment
  } else {
    stamps_ns_.push_back(m.header.stamp_ns);
    odom_from_body_.push_back(odom_from_body);
  }
}

void OdometryIntegrator::DropBefore(int64_t stamp_ns) {
  const auto it = std::upper_bound(stamps_ns_.begin(), stamps_ns_.end(), stamp_ns);
  if (it - stamps_ns_.begin() <= 1) return;
  const auto keep_from = (it - stamps_ns_.begin()) - 1;  // the last knot at or before stamp_ns
  stamps_ns_.erase(stamps_ns_.begin(), stamps_ns_.begin() + keep_from);
  odom_from_body_.erase(odom_from_body_.begin(), odom_from_body_.begin() + keep_from);
}

geometry::Rigid3d OdometryIntegrator::PoseAt(int64_t stamp_ns) const {
  const auto it = std::lower_bound(stamps_ns_.begin(), stamps_ns_.end(), stamp_ns);
  const size_t i = static_cast<size_t>(it - stamps_ns_.begin());
  if (stamps_ns_[i] == stamp_ns || i == 0) return odom_from_body_[i];
  const double t = static_cast<double>(stamp_ns - stamps_ns_[i - 1]) /
                   static_cast<double>(stamps_ns_[i] - stamps_ns_[i - 1]);
  const geometry::Rigid3d increment = odom_from_body_[i - 1].Inverse() * odom_from_body_[i];
  return odom_from_body_[i - 1] * ScaleMotion(increment, t);
}

std::optional<geometry::Rigid3d> OdometryIntegrator::Motion(int64_t from_ns, int64_t to_ns) const {
  if (stamps_ns_.empty()) return std::nullopt;
  const auto covered = [&](int64_t t) { return t >= stamps_ns_.front() && t <= stamps_ns_.back(); };
  if (!covered(from_ns) || !covered(to_ns)) return std::nullopt;
  return (PoseAt(from_ns).Inverse() * PoseAt(to_ns)).Normalized();
}

void ConstantVelocityModel::Update(int64_t stamp_ns, const geometry::Rigid3d& map_from_body) {
  if (count_ > 0 && stamp_ns <= last_ns_) {
    throw InputError("constant-velocity model: stamp " + std::to_string(stamp_ns) +
                     " ns does not follow the last one (" + std::to_string(last_ns_) + " ns)");
  }
  previous_ = last_;
  previous_ns_ = last_ns_;
  last_ = map_from_body;
  last_ns_ = stamp_ns;
  count_ = std::min(count_ + 1, 2);
}

std::optional<geometry::Rigid3d> ConstantVelocityModel::Predict(int64_t stamp_ns) const {
  if (count_ == 0) return std::nullopt;
  if (count_ == 1) return last_;
  const geometry::Rigid3d velocity_step = previous_.Inverse() * last_;
  const double s = static_cast<double>(stamp_ns - last_ns_) / static_cast<double>(last_ns_ - previous_ns_);
  return (last_ * ScaleMotion(velocity_step, s)).Normalized();
}

}  // namespace perennial::localization
