#include "perennial/eval/trajectory_metrics.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>

#include "perennial/common/error.h"

namespace perennial::eval {
namespace {

template <typename Options>
void CheckOptions(const Options& options) {
  std::string why;
  if (!options.Check(&why)) throw InputError(why);
}

// Index in `stamps` (sorted) of the stamp nearest to `target`, the earlier on a tie.
size_t Nearest(const std::vector<int64_t>& stamps, int64_t target) {
  const auto after = std::lower_bound(stamps.begin(), stamps.end(), target);
  if (after == stamps.begin()) return 0;
  if (after == stamps.end()) return stamps.size() - 1;
  const auto before = after - 1;
  // Differences of int64 stamps may overflow in extreme cases; compare in long double.
  const long double d_before = static_cast<long double>(target) - *before;
  const long double d_after = static_cast<long double>(*after) - target;
  return static_cast<size_t>((d_after < d_before ? after : before) - stamps.begin());
}

std::vector<int64_t> Stamps(const Trajectory& trajectory, int64_t offset_ns) {
  std::vector<int64_t> stamps;
  stamps.reserve(trajectory.size());
  for (const StampedPose& pose : trajectory.poses) stamps.push_back(pose.stamp_ns + offset_ns);
  return stamps;
}

}  // namespace

bool AssociationOptions::Check(std::string* why) const {
  if (max_difference_ns < 0) {
    if (why) *why = "AssociationOptions.max_difference_ns must not be negative";
    return false;
  }
  return true;
}

std::vector<std::pair<size_t, size_t>> Associate(const Trajectory& reference,
                                                 const Trajectory& estimate,
                                                 const AssociationOptions& options) {
  CheckOptions(options);
  std::vector<std::pair<size_t, size_t>> pairs;
  if (reference.has_stamps != estimate.has_stamps) {
    throw InputError(std::string("cannot associate a trajectory with time stamps with one without "
                                 "(KITTI without a times file): the ") +
                     (reference.has_stamps ? "estimate" : "reference") + " has no time stamps");
  }
  if (!reference.has_stamps) {
    if (reference.size() != estimate.size()) {
      throw InputError("trajectories without time stamps are associated by index and must have "
                       "as many poses: reference has " + std::to_string(reference.size()) +
                       ", estimate " + std::to_string(estimate.size()));
    }
    for (size_t i = 0; i < reference.size(); ++i) pairs.emplace_back(i, i);
    return pairs;
  }
  if (reference.empty() || estimate.empty()) return pairs;

  const std::vector<int64_t> reference_stamps = Stamps(reference, 0);
  const std::vector<int64_t> estimate_stamps = Stamps(estimate, options.estimate_offset_ns);
  const bool walk_reference = reference.size() <= estimate.size();
  const std::vector<int64_t>& walked = walk_reference ? reference_stamps : estimate_stamps;
  const std::vector<int64_t>& searched = walk_reference ? estimate_stamps : reference_stamps;
  for (size_t i = 0; i < walked.size(); ++i) {
    const size_t j = Nearest(searched, walked[i]);
    const long double difference = std::abs(static_cast<long double>(searched[j]) - walked[i]);
    if (difference > options.max_difference_ns) continue;
    pairs.emplace_back(walk_reference ? i : j, walk_reference ? j : i);
  }
  return pairs;
}

std::string_view AlignmentName(Alignment alignment) {
  switch (alignment) {
    case Alignment::kNone:
      return "none";
    case Alignment::kSe3:
      return "se3";
    case Alignment::kSim3:
      return "sim3";
  }
  return "unknown";
}

std::optional<Alignment> AlignmentFromName(std::string_view name) {
  if (name == "none") return Alignment::kNone;
  if (name == "se3") return Alignment::kSe3;
  if (name == "sim3") return Alignment::kSim3;
  return std::nullopt;
}

geometry::Sim3d AlignPositions(const std::vector<Eigen::Vector3d>& reference_positions,
                               const std::vector<Eigen::Vector3d>& estimate_positions,
                               Alignment alignment) {
  if (reference_positions.size() != estimate_positions.size()) {
    throw InputError("alignment needs associated pairs: " +
                     std::to_string(reference_positions.size()) + " reference positions but " +
                     std::to_string(estimate_positions.size()) + " estimate positions");
  }
  if (alignment == Alignment::kNone) return geometry::Sim3d();
  geometry::UmeyamaOptions options;
  options.estimate_scale = alignment == Alignment::kSim3;
  const std::optional<geometry::Sim3d> reference_from_estimate =
      geometry::EstimateUmeyama(estimate_positions, reference_positions, options);
  if (!reference_from_estimate) {
    throw InputError(std::string(AlignmentName(alignment)) +
                     " alignment is not determined: the associated positions are collinear or "
                     "coincide");
  }
  return *reference_from_estimate;
}

ErrorStatistics ComputeStatistics(const std::vector<double>& errors) {
  if (errors.empty()) throw InputError("no errors to summarize (no associated poses)");
  ErrorStatistics s;
  s.n = errors.size();
  const double n = static_cast<double>(s.n);
  s.min = errors.front();
  s.max = errors.front();
  double sum = 0.0;
  for (const double e : errors) {
    if (!std::isfinite(e)) throw InputError("an error value is not finite");
    sum += e;
    s.sse += e * e;
    s.min = std::min(s.min, e);
    s.max = std::max(s.max, e);
  }
  s.mean = sum / n;
  s.rmse = std::sqrt(s.sse / n);
  // Two passes for the variance, as numpy: no cancellation between sse/n and mean^2.
  double squared_deviation = 0.0;
  for (const double e : errors) squared_deviation += (e - s.mean) * (e - s.mean);
  s.std = std::sqrt(squared_deviation / n);
  std::vector<double> sorted = errors;
  const size_t middle = sorted.size() / 2;
  std::nth_element(sorted.begin(), sorted.begin() + middle, sorted.end());
  s.median = sorted[middle];
  if (sorted.size() % 2 == 0) {
    const double below = *std::max_element(sorted.begin(), sorted.begin() + middle);
    s.median = 0.5 * (below + s.median);
  }
  return s;
}

bool ApeOptions::Check(std::string* why) const { return association.Check(why); }

ApeResult ComputeApe(const Trajectory& reference, const Trajectory& estimate,
                     const ApeOptions& options) {
  CheckOptions(options);
  ApeResult result;
  result.pairs = Associate(reference, estimate, options.association);
  if (result.pairs.empty()) {
    throw InputError("no pose of the estimate associates with the reference (" +
                     std::to_string(estimate.size()) + " and " + std::to_string(reference.size()) +
                     " poses; check the time base, the offset and the maximum difference)");
  }
  std::vector<Eigen::Vector3d> reference_positions, estimate_positions;
  reference_positions.reserve(result.pairs.size());
  estimate_positions.reserve(result.pairs.size());
  for (const auto& [r, e] : result.pairs) {
    reference_positions.push_back(reference.poses[r].world_from_body.translation);
    estimate_positions.push_back(estimate.poses[e].world_from_body.translation);
  }
  result.reference_from_estimate =
      AlignPositions(reference_positions, estimate_positions, options.alignment);
  result.errors.reserve(result.pairs.size());
  for (size_t i = 0; i < result.pairs.size(); ++i) {
    result.errors.push_back(
        (reference_positions[i] - result.reference_from_estimate * estimate_positions[i]).norm());
  }
  result.statistics = ComputeStatistics(result.errors);
  return result;
}

bool RpeOptions::Check(std::string* why) const {
  if (delta < 1) {
    if (why) *why = "RpeOptions.delta must be at least 1 frame, got " + std::to_string(delta);
    return false;
  }
  return association.Check(why);
}

RpeResult ComputeRpe(const Trajectory& reference, const Trajectory& estimate,
                     const RpeOptions& options) {
  CheckOptions(options);
  const std::vector<std::pair<size_t, size_t>> pairs =
      Associate(reference, estimate, options.association);
  const size_t delta = static_cast<size_t>(options.delta);
  if (pairs.size() <= delta) {
    throw InputError("relative pose error over " + std::to_string(delta) + " frames needs at least " +
                     std::to_string(delta + 1) + " associated poses, got " +
                     std::to_string(pairs.size()));
  }
  std::vector<geometry::Rigid3d> reference_poses, estimate_poses;
  std::vector<Eigen::Vector3d> reference_positions, estimate_positions;
  for (const auto& [r, e] : pairs) {
    reference_poses.push_back(reference.poses[r].world_from_body);
    estimate_poses.push_back(estimate.poses[e].world_from_body);
    reference_positions.push_back(reference_poses.back().translation);
    estimate_positions.push_back(estimate_poses.back().translation);
  }
  const geometry::Sim3d reference_from_estimate =
      AlignPositions(reference_positions, estimate_positions, options.alignment);
  for (geometry::Rigid3d& pose : estimate_poses) pose = reference_from_estimate.TransformPose(pose);

  RpeResult result;
  const size_t stride = options.all_pairs ? 1 : delta;
  for (size_t i = 0; i + delta < pairs.size(); i += stride) {
    const size_t j = i + delta;
    const geometry::Rigid3d reference_i_from_j = reference_poses[i].Inverse() * reference_poses[j];
    const geometry::Rigid3d estimate_i_from_j = estimate_poses[i].Inverse() * estimate_poses[j];
    result.errors.push_back((reference_i_from_j.Inverse() * estimate_i_from_j).translation.norm());
  }
  result.statistics = ComputeStatistics(result.errors);
  return result;
}

}  // namespace perennial::eval
