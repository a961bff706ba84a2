#pragma once
// Trajectory errors as the evo tool computes them (Grupp, github.com/MichaelGrupp/evo), so that
// figures are comparable with published ones:
//   - association of an estimate with a reference by time stamp (nearest stamp within a maximum
//     difference, like evo's `associate_trajectories`), or by index when a side has no time;
//   - optional alignment of the estimate to the reference: none, SE(3) or Sim(3) (Umeyama on the
//     associated positions);
//   - absolute pose error of the translation part (APE): |p_ref,i - T p_est,i| per pair;
//   - relative pose error of the translation part (RPE) over pose pairs `delta` frames apart:
//     the translation of (ref_i^-1 ref_j)^-1 (est_i^-1 est_j);
//   - statistics rmse, mean, median, std (population), min, max, sse over the errors, as numpy.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "perennial/eval/trajectory.h"
#include "perennial/geometry/sim3d.h"

namespace perennial::eval {

struct AssociationOptions {
  // Largest |t_ref - (t_est + offset)| of an associated pair; evo's default is 0.01 s.
  int64_t max_difference_ns = 10'000'000;
  // Added to the estimate's stamps before matching (a known clock offset).
  int64_t estimate_offset_ns = 0;

  bool Check(std::string* why) const;
};

// Index pairs (reference, estimate), in increasing order of the first element.
//
// Both with stamps: the shorter trajectory (the reference when equal) is walked in order, and
// each of its poses is paired with the pose of the other whose stamp is nearest (the earlier on
// a tie) when within max_difference_ns. As in evo, one pose of the longer trajectory may then be
// paired more than once when the shorter is denser in places.
// Neither with stamps (KITTI without times): pose i with pose i; the sizes must be equal.
// Throws InputError when one side has stamps and the other not, for unequal sizes by index, or
// bad options. An empty result is not an error here (ComputeApe reports it).
std::vector<std::pair<size_t, size_t>> Associate(const Trajectory& reference,
                                                 const Trajectory& estimate,
                                                 const AssociationOptions& options = {});

enum class Alignment { kNone, kSe3, kSim3 };

std::string_view AlignmentName(Alignment alignment);  // "none", "se3", "sim3"
std::optional<Alignment> AlignmentFromName(std::string_view name);

// reference_from_estimate that best maps the estimate's positions onto the reference's (least
// squares, Umeyama), identity for kNone. The vectors are associated pairs. Throws InputError when
// the sizes differ, fewer than 3 pairs are given for se3/sim3, or the positions are degenerate
// (collinear), since then the rotation is not determined.
geometry::Sim3d AlignPositions(const std::vector<Eigen::Vector3d>& reference_positions,
                               const std::vector<Eigen::Vector3d>& estimate_positions,
                               Alignment alignment);

struct ErrorStatistics {
  double rmse = 0.0;
  double mean = 0.0;
  double median = 0.0;  // the mean of the two middle values for an even count, as numpy
  double std = 0.0;     // population standard deviation (divides by n), as numpy.std
  double min = 0.0;
  double max = 0.0;
  double sse = 0.0;  // sum of squared errors
  size_t n = 0;
};

// Throws InputError for an empty list (no statistic is defined) or a non-finite error.
ErrorStatistics ComputeStatistics(const std::vector<double>& errors);

struct ApeOptions {
  Alignment alignment = Alignment::kNone;
  AssociationOptions association;

  bool Check(std::string* why) const;
};

struct ApeResult {
  ErrorStatistics statistics;
  // Per associated pair, in the order of `pairs` (reference index, estimate index).
  std::vector<double> errors;
  std::vector<std::pair<size_t, size_t>> pairs;
  geometry::Sim3d reference_from_estimate;  // the alignment applied
};

// Throws InputError when nothing associates, or as Associate and AlignPositions.
ApeResult ComputeApe(const Trajectory& reference, const Trajectory& estimate,
                     const ApeOptions& options = {});

struct RpeOptions {
  // Alignment applied before the relative poses: only the scale of a Sim(3) changes them.
  Alignment alignment = Alignment::kNone;
  AssociationOptions association;
  // Frames between the two poses of a pair, counted in the associated sequence.
  int delta = 1;
  // False: pairs (0, delta), (delta, 2 delta), ... (evo's default); true: every (i, i + delta).
  bool all_pairs = false;

  bool Check(std::string* why) const;
};

struct RpeResult {
  ErrorStatistics statistics;
  std::vector<double> errors;  // per pose pair, in order
};

// Throws InputError when fewer than delta + 1 poses associate, or as ComputeApe.
RpeResult ComputeRpe(const Trajectory& reference, const Trajectory& estimate,
                     const RpeOptions& options = {});

}  // namespace perennial::eval
