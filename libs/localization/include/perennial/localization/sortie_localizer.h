#pragma once
// A whole sortie localized against a map, iteration by iteration as the vehicle would (the offline
// localization of the map update and `perennial localize`): the prior of iteration k is the pose
// of k-1 moved by the wheel odometry between the two frames (a constant-velocity model when the
// recording has none), and the loop recovers when it loses track.
//
// Start: the first frame is solved with the ground-truth pose as its prior when the sortie has
// ground truth and InitialPose::kGroundTruth is asked for (the GNSS fix a vehicle leaves its depot
// with), else by relocalization against the whole map (Localizer::Relocalize).
// Lost: a tracking iteration that fails is retried as a relocalization around its prior
// (relocalize_on_failure); one that still fails keeps the dead-reckoned prior, so the next one searches where the
// vehicle should be; after `relocalize_after_lost` failures in a row the next iteration is a
// relocalization around the dead-reckoned pose (unguided matching, wider radius), and every
// following one too until it succeeds.
//
// Metrics (METHOD.md): rms_prior over the localized tracking iterations (a relocalization has no
// odometry prior to compare with), rms_gt over every localized iteration with ground truth,
// r_sel and r_obs as means over the iterations that have them.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "perennial/eval/trajectory.h"
#include "perennial/io/sortie.h"
#include "perennial/localization/localizer.h"
#include "perennial/map/map.h"

namespace perennial::localization {

enum class InitialPose : int32_t {
  kGroundTruth = 0,  // the ground-truth pose of the first frame (relocalize when there is none)
  kRelocalize = 1,   // relocalize against the whole map
};

// "ground-truth", "relocalize".
std::string_view InitialPoseName(InitialPose initial);
InitialPose ParseInitialPose(std::string_view name);

struct SortieLocalizerOptions {
  LocalizerOptions localizer;
  InitialPose initial = InitialPose::kGroundTruth;
  // Consecutive lost iterations before relocalizing. Dead-reckoning over 3 frames (0.24 s at
  // 12.5 Hz) drifts by millimetres, well inside the guided-matching radius, so short losses (a
  // blurred frame, a truck in front) are bridged by tracking; longer ones mean the prior is
  // probably wrong.
  uint32_t relocalize_after_lost = 3;
  // A tracking iteration that fails is retried at once as a relocalization around its prior (the
  // prior was wrong, or the selection missed what the frame sees); its cost is paid only then.
  bool relocalize_on_failure = true;
  bool show_progress = true;

  bool Check(std::string* why) const;
};

struct SortieIteration {
  size_t frame_index = 0;  // in the recording
  IterationResult result;
  std::optional<geometry::Rigid3d> ground_truth;  // when the sortie has it at this stamp
};

struct SortieLocalization {
  std::vector<SortieIteration> iterations;
  size_t localized = 0;
  size_t relocalizations = 0;  // relocalization attempts
  double rms_prior_m = 0.0;    // NaN when no tracking iteration was localized
  double rms_gt_m = 0.0;       // NaN without ground truth or localized iterations
  std::optional<double> r_obs;
  std::optional<double> r_sel;
  double ms_per_iteration = 0.0;
  eval::Trajectory estimate;  // the localized poses (map frame)
  // Landmark index -> in how many iterations it was an inlier, sorted by index: the marks of an
  // observation session, the re-observations of a rich one.
  std::vector<std::pair<uint32_t, uint32_t>> observed_counts;

  double localized_fraction() const {
    return iterations.empty() ? 0.0 : static_cast<double>(localized) / static_cast<double>(iterations.size());
  }
};

// Throws InputError naming both layouts when the map's rich sessions recorded their rig layout
// (session condition msg::kRigCondition) and none of them has the sortie's (msg::RigLayout).
void CheckSortieRig(const map::Map& map, const io::Sortie& sortie);

// Localizes every frame of `sortie` (its features must be present: features::ExtractSortieFeatures).
// Throws InputError for options that do not Check, a sortie without frames or features, a frame
// that does not fit the rig or the map's descriptors (Localizer::CheckFrame), a rig that does not
// fit the map (CheckSortieRig), and an empty map.
SortieLocalization LocalizeSortie(const map::Map& map, const io::Sortie& sortie,
                                  const SortieLocalizerOptions& options = {});

}  // namespace perennial::localization
