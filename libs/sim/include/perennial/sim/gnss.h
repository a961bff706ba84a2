#pragma once
// The simulated vehicle's GNSS receiver and GNSS/INS reference trajectory (scenario sections
// `gnss` and `reference`, scenario.h has the options and their defaults), drawn per traversal
// from a stream of their own so that the other topics do not depend on them.
#include <optional>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "perennial/geometry/rigid3d.h"
#include "perennial/sim/random.h"
#include "perennial/sim/scenario.h"

namespace perennial::sim {

// GnssOptions over one traversal of `duration_s`: the slowly varying errors and the outages are
// drawn at construction, the white noise per fix.
class GnssModel {
 public:
  GnssModel(const GnssOptions& options, double duration_s, Rng& rng);
  // The fix at time t (seconds since the start) of a receiver at `truth`; nullopt in an outage.
  std::optional<Eigen::Vector3d> Fix(double t, const Eigen::Vector3d& truth, Rng& rng) const;
  bool InOutage(double t) const;
  // [start, end) of each outage, in seconds since the start, in time order.
  const std::vector<std::pair<double, double>>& outages() const { return outages_; }

 private:
  GnssOptions o_;
  SmoothNoise bias_x_, bias_y_, bias_z_;
  std::vector<std::pair<double, double>> outages_;
};

// ReferenceOptions: smooth errors on each position axis, the heading and the tilt.
class ReferenceModel {
 public:
  ReferenceModel(const ReferenceOptions& options, Rng& rng);
  // The reference pose at time t of a body whose true pose is `truth`.
  geometry::Rigid3d Pose(double t, const geometry::Rigid3d& truth) const;

 private:
  ReferenceOptions o_;
  SmoothNoise x_, y_, z_, yaw_, roll_, pitch_;
};

}  // namespace perennial::sim
