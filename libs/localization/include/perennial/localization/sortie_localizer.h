#pragma once
// A whole sortie localized against a map, iteration by iteration as the vehicle would (the offline
// localization of the map update and `perennial localize`): the LandmarkSelector and the
// PoseTracker of the mesh's services, stepped in one process with the same requests and answers
// they exchange over DDS (pose_tracker.h has the loop's policy: priors, relocalization, lost
// state). The sortie's wheel odometry reaches the tracker before each frame, as it would arrive
// on the vehicle.
//
// Start (InitialPose): by default the vehicle's GNSS fixes (/gnss/fix) reach the tracker as they
// come, so the first frame is relocalized around the first fix and every pose is checked against
// the fixes (pose_tracker.h); a recording without fixes starts against the whole map.
// kReference tracks the first frame from the recording's reference trajectory (the vehicle's
// GNSS/INS solution, decimetres off, which an offline localization has: the map update's start),
// kGroundTruth from its ground-truth pose (exact: evaluating the loop without its start), and
// kRelocalize ignores the fixes (a vehicle without GNSS).
//
// Metrics (METHOD.md): rms_prior over the localized tracking iterations (a relocalization has no
// odometry prior to compare with), rms_gt over every localized iteration with ground truth,
// r_sel and r_obs as means over the iterations that have them.
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "perennial/common/progress.h"
#include "perennial/eval/trajectory.h"
#include "perennial/io/sortie.h"
#include "perennial/localization/downlink.h"
#include "perennial/localization/landmark_selector.h"
#include "perennial/localization/pose_tracker.h"
#include "perennial/map/map.h"

namespace perennial::localization {

enum class InitialPose : int32_t {
  kGroundTruth = 0,  // the ground-truth pose of the first frame (relocalize when there is none), and the fixes
  kRelocalize = 1,   // relocalize against the whole map, no GNSS
  kGnss = 2,         // relocalize around the first GNSS fix (the whole map without one), and the fixes
  kReference = 3,    // Sortie::ReferenceAt the first frame (as kGnss when there is none), and the fixes
};

// "ground-truth", "relocalize", "gnss", "reference".
std::string_view InitialPoseName(InitialPose initial);
InitialPose ParseInitialPose(std::string_view name);

struct SortieLocalizerOptions {
  LandmarkSelectorOptions selector;
  PoseTrackerOptions tracker;
  InitialPose initial = InitialPose::kReference;
  // One step, "localize <file>", in frames (none when empty).
  ProgressCallback progress;
  // The vehicle's downlink budget in bytes per second (0: none), sent with every request.
  uint32_t downlink_budget = 0;
  // Each request as sent and the selector's answer, in order (the downlink's benchmark); may be
  // empty.
  std::function<void(const SelectionRequest&, const Selection&)> on_selection;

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
  // Iterations whose result is a relocalization's: one without a prior (the start, or every frame
  // of a tracker that never had a pose), or a retry that replaced the tracking solve. A retry that
  // failed after a failed tracking attempt leaves the tracking result, and is not counted.
  size_t relocalizations = 0;
  size_t verified = 0;         // weak tracking solves checked by a relocalization (PoseTrackerOptions)
  // Frames reported localized more than kFalseLocalizationM (pose_solver.h) from the ground truth (none without
  // it): a confident wrong answer, which must not happen.
  std::optional<size_t> false_localized;
  double rms_prior_m = 0.0;    // NaN when no tracking iteration was localized
  double rms_gt_m = 0.0;       // NaN without ground truth or localized iterations
  std::optional<double> r_obs;
  std::optional<double> r_sel;
  double ms_per_iteration = 0.0;  // the vehicle's share: guided matching and the pose solve
  // The selector's share (candidates, ranking, Ω) per iteration; set where the selection ran in
  // the same process (LocalizeSortie), not through the mesh.
  std::optional<double> selection_ms_per_iteration;
  eval::Trajectory estimate;  // the localized poses (map frame)
  // Landmark -> in how many iterations it was an inlier, sorted by id: the marks of an
  // observation session, the re-observations of a rich one.
  std::vector<std::pair<map::LandmarkId, uint32_t>> observed_counts;

  double localized_fraction() const {
    return iterations.empty() ? 0.0 : static_cast<double>(localized) / static_cast<double>(iterations.size());
  }
};

// The metrics above (and the estimate, the observed counts) of a sortie's iterations, however
// they were run: LocalizeSortie in one process, `perennial play` through the mesh.
SortieLocalization SummarizeIterations(std::vector<SortieIteration> iterations);

// r_obs of `run` with another run over the same frames as the reference (Omega(f_0, 1.0) on the
// same map): per frame, run's |O_k| over the reference's where the reference observed any
// (ObservationRatio), averaged; nullopt when it observed nothing anywhere. (compute_reference
// solves f_0 again on each iteration's own prior instead; the two priors differ by the two runs'
// pose differences, millimetres.)
std::optional<double> ObservationRatioAgainst(const SortieLocalization& run, const SortieLocalization& reference);

// Throws InputError naming both layouts when the map's rich sessions recorded their rig layout
// (session condition msg::kRigCondition) and none of them has the sortie's (msg::RigLayout).
void CheckSortieRig(const map::Map& map, const io::Sortie& sortie);

// One vehicle over several sorties, as the mesh's pose solver and selector hold it when they keep
// running between sorties: the selector (its ranking starts afresh with each sortie, its mirror of
// the vehicle's landmark cache does not), the vehicle's cache (downlink.h), and one pose tracker,
// reset between sorties, whose request ids go on. Made from the selector options and downlink
// budget of `options`; the map must outlive it.
class VehicleAcrossSorties {
 public:
  VehicleAcrossSorties(const map::Map& map, const SortieLocalizerOptions& options);

  LandmarkSelector& selector() { return selector_; }
  DownlinkReceiver& downlink() { return downlink_; }
  // Null before the first sortie; every later sortie must have this rig.
  std::optional<PoseTracker>& tracker() { return tracker_; }
  const std::string& name() const { return name_; }
  void set_name(std::string name) { name_ = std::move(name); }
  // msg::RigLayout of the rig of its sorties (empty before the first).
  const std::string& rig_layout() const { return rig_layout_; }
  void set_rig_layout(std::string layout) { rig_layout_ = std::move(layout); }

 private:
  LandmarkSelector selector_;
  DownlinkReceiver downlink_;
  std::optional<PoseTracker> tracker_;
  std::string name_;
  std::string rig_layout_;
};

// Localizes every frame of `sortie` (its features must be present: features::ExtractSortieFeatures).
// Throws InputError for options that do not Check, a sortie without frames or features, a frame
// that does not fit the rig or has descriptors of another size than the map's, a rig that does
// not fit the map (CheckSortieRig), and an empty map.
SortieLocalization LocalizeSortie(const map::Map& map, const io::Sortie& sortie,
                                  const SortieLocalizerOptions& options = {});
// The same for the next sortie of `vehicle` (warm: its cache holds what earlier sorties were
// sent). options.selector and options.downlink_budget are the vehicle's; the rest applies. Throws
// like the above, and InputError for a sortie with another rig than the vehicle's earlier ones.
SortieLocalization LocalizeSortie(VehicleAcrossSorties& vehicle, const io::Sortie& sortie,
                                  const SortieLocalizerOptions& options = {});

}  // namespace perennial::localization
