#include "perennial/sim/gnss.h"

#include <cmath>

namespace perennial::sim {
namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

}  // namespace

GnssModel::GnssModel(const GnssOptions& o, double duration_s, Rng& rng)
    : o_(o), bias_x_(rng, 20.0, 200.0), bias_y_(rng, 20.0, 200.0), bias_z_(rng, 20.0, 200.0) {
  if (o.outages_per_min <= 0.0 || o.outage_mean_s <= 0.0) return;
  // A Poisson process of outages with exponential lengths.
  const double mean_gap_s = 60.0 / o.outages_per_min;
  for (double t = 0.0;;) {
    const double start = t - mean_gap_s * std::log(1.0 - rng.Uniform());
    if (start > duration_s) break;
    const double end = start - o.outage_mean_s * std::log(1.0 - rng.Uniform());
    outages_.emplace_back(start, end);
    t = end;
  }
}

bool GnssModel::InOutage(double t) const {
  for (const auto& [start, end] : outages_) {
    if (t >= start && t < end) return true;
  }
  return false;
}

std::optional<Eigen::Vector3d> GnssModel::Fix(double t, const Eigen::Vector3d& truth, Rng& rng) const {
  if (InOutage(t)) return std::nullopt;
  return truth + Eigen::Vector3d(o_.bias_std_m * bias_x_(t) + rng.Normal(0.0, o_.noise_std_m),
                                 o_.bias_std_m * bias_y_(t) + rng.Normal(0.0, o_.noise_std_m),
                                 o_.vertical_std_m * bias_z_(t));
}

ReferenceModel::ReferenceModel(const ReferenceOptions& o, Rng& rng)
    : o_(o),
      x_(rng, 30.0, 300.0),
      y_(rng, 30.0, 300.0),
      z_(rng, 30.0, 300.0),
      yaw_(rng, 30.0, 300.0),
      roll_(rng, 30.0, 300.0),
      pitch_(rng, 30.0, 300.0) {}

geometry::Rigid3d ReferenceModel::Pose(double t, const geometry::Rigid3d& truth) const {
  const Eigen::Vector3d dp = o_.position_std_m * Eigen::Vector3d(x_(t), y_(t), z_(t));
  const Eigen::Quaterniond dq = Eigen::AngleAxisd(o_.heading_std_deg * kDeg * yaw_(t), Eigen::Vector3d::UnitZ()) *
                                Eigen::AngleAxisd(o_.tilt_std_deg * kDeg * pitch_(t), Eigen::Vector3d::UnitY()) *
                                Eigen::AngleAxisd(o_.tilt_std_deg * kDeg * roll_(t), Eigen::Vector3d::UnitX());
  return geometry::Rigid3d((truth.rotation * dq).normalized(), truth.translation + dp);
}

}  // namespace perennial::sim
