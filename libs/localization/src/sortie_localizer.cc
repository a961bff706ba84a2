#include "perennial/localization/sortie_localizer.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <memory>

#include "perennial/common/error.h"
#include "perennial/common/progress.h"
#include "perennial/localization/selection.h"
#include "perennial/msg/rig_conversion.h"

namespace perennial::localization {

std::string_view InitialPoseName(InitialPose initial) {
  switch (initial) {
    case InitialPose::kGroundTruth:
      return "ground-truth";
    case InitialPose::kGnss:
      return "gnss";
    case InitialPose::kReference:
      return "reference";
    case InitialPose::kRelocalize:
      break;
  }
  return "relocalize";
}

InitialPose ParseInitialPose(std::string_view name) {
  if (name == "ground-truth") return InitialPose::kGroundTruth;
  if (name == "gnss") return InitialPose::kGnss;
  if (name == "reference") return InitialPose::kReference;
  if (name == "relocalize") return InitialPose::kRelocalize;
  throw InputError("unknown initial pose '" + std::string(name) + "' (expected gnss, reference, ground-truth or relocalize)");
}

bool SortieLocalizerOptions::Check(std::string* why) const {
  std::string inner;
  if (!selector.Check(&inner)) {
    *why = "selector: " + inner;
    return false;
  }
  if (!tracker.Check(&inner)) {
    *why = "tracker: " + inner;
    return false;
  }
  return true;
}

namespace {

double Rms(double sum_sq, size_t n) {
  return n == 0 ? std::numeric_limits<double>::quiet_NaN() : std::sqrt(sum_sq / static_cast<double>(n));
}

}  // namespace

std::optional<double> ObservationRatioAgainst(const SortieLocalization& run, const SortieLocalization& reference) {
  double sum = 0.0;
  size_t n = 0;
  for (size_t i = 0; i < run.iterations.size() && i < reference.iterations.size(); ++i) {
    if (const auto r = ObservationRatio(run.iterations[i].result.inliers, reference.iterations[i].result.inliers)) {
      sum += *r;
      ++n;
    }
  }
  return n == 0 ? std::nullopt : std::optional<double>(sum / static_cast<double>(n));
}

SortieLocalization SummarizeIterations(std::vector<SortieIteration> iterations) {
  SortieLocalization out;
  std::map<map::LandmarkId, uint32_t> observed;
  double prior_sq = 0.0, gt_sq = 0.0, r_obs_sum = 0.0, r_sel_sum = 0.0, seconds = 0.0;
  size_t prior_n = 0, gt_n = 0, r_obs_n = 0, r_sel_n = 0;
  size_t false_localized = 0;
  bool any_ground_truth = false;
  for (const SortieIteration& it : iterations) {
    const IterationResult& r = it.result;
    if (r.relocalization) ++out.relocalizations;
    if (r.verified) ++out.verified;
    if (it.ground_truth) any_ground_truth = true;
    seconds += r.seconds;
    if (r.localized) {
      ++out.localized;
      if (!r.relocalization) {
        prior_sq += (r.prior_map_from_body.translation - r.map_from_body.translation).squaredNorm();
        ++prior_n;
      }
      if (it.ground_truth) {
        const double error_sq = (r.map_from_body.translation - it.ground_truth->translation).squaredNorm();
        gt_sq += error_sq;
        ++gt_n;
        if (error_sq > kFalseLocalizationM * kFalseLocalizationM) ++false_localized;
      }
      out.estimate.poses.push_back({r.stamp_ns, r.map_from_body});
      for (const map::LandmarkId l : r.observed) ++observed[l];
    }
    if (r.r_obs) { r_obs_sum += *r.r_obs; ++r_obs_n; }
    if (r.r_sel) { r_sel_sum += *r.r_sel; ++r_sel_n; }
  }
  if (any_ground_truth) out.false_localized = false_localized;
  out.rms_prior_m = Rms(prior_sq, prior_n);
  out.rms_gt_m = Rms(gt_sq, gt_n);
  if (r_obs_n) out.r_obs = r_obs_sum / static_cast<double>(r_obs_n);
  if (r_sel_n) out.r_sel = r_sel_sum / static_cast<double>(r_sel_n);
  out.ms_per_iteration = iterations.empty() ? 0.0 : 1e3 * seconds / static_cast<double>(iterations.size());
  out.observed_counts.assign(observed.begin(), observed.end());
  out.iterations = std::move(iterations);
  return out;
}

void CheckSortieRig(const map::Map& map, const io::Sortie& sortie) {
  const std::string layout = msg::RigLayout(sortie.rig_message);
  std::vector<std::string> recorded;
  for (const map::Session& session : map.sessions()) {
    const auto it = session.conditions.find(std::string(msg::kRigCondition));
    if (it == session.conditions.end()) continue;
    if (it->second == layout) return;
    if (std::find(recorded.begin(), recorded.end(), it->second) == recorded.end()) recorded.push_back(it->second);
  }
  if (recorded.empty()) return;
  std::string known;
  for (const std::string& r : recorded) known += (known.empty() ? "[" : "], [") + r;
  throw InputError(sortie.path.string() + ": the sortie's rig [" + layout + "] is not a rig this map was built with (" +
                   known + "])");
}

VehicleAcrossSorties::VehicleAcrossSorties(const map::Map& map, const SortieLocalizerOptions& options)
    : selector_(std::shared_ptr<const map::Map>(&map, [](const map::Map*) {}), options.selector),
      downlink_(options.downlink_budget) {}

SortieLocalization LocalizeSortie(const map::Map& map, const io::Sortie& sortie, const SortieLocalizerOptions& options) {
  std::string why;
  if (!options.Check(&why)) throw InputError("sortie localizer options: " + why);
  if (map.landmarks().empty()) throw InputError("the map holds no landmark: nothing to localize against");
  // The selector holds the map for this call only.
  VehicleAcrossSorties vehicle(map, options);
  return LocalizeSortie(vehicle, sortie, options);
}

SortieLocalization LocalizeSortie(VehicleAcrossSorties& vehicle, const io::Sortie& sortie,
                                  const SortieLocalizerOptions& options) {
  std::string why;
  if (!options.Check(&why)) throw InputError("sortie localizer options: " + why);
  const map::Map& map = vehicle.selector().map();
  const std::string where = sortie.path.string() + ": ";
  if (map.landmarks().empty()) throw InputError("the map holds no landmark: nothing to localize against");
  if (sortie.frames.empty()) throw InputError(where + "no frame to localize");
  if (!sortie.has_features) throw InputError(where + "the frames have no features (extract them first)");
  CheckSortieRig(map, sortie);

  LandmarkSelector& selector = vehicle.selector();
  std::optional<PoseTracker>& tracker_slot = vehicle.tracker();
  const std::string layout = msg::RigLayout(sortie.rig_message);
  if (!tracker_slot) {
    tracker_slot.emplace(sortie.rig, options.tracker);
    vehicle.set_name(sortie.rig_message.vehicle_id.empty() ? "vehicle" : sortie.rig_message.vehicle_id);
    vehicle.set_rig_layout(layout);
  } else {
    if (layout != vehicle.rig_layout()) {
      throw InputError(where + "the sortie's rig [" + layout + "] is not the rig of the vehicle's earlier sorties [" +
                       vehicle.rig_layout() + "]");
    }
    tracker_slot->Reset();
  }
  PoseTracker& tracker = *tracker_slot;
  for (const io::SortieFrame& frame : sortie.frames) {
    for (const msg::CameraFeatures& features : frame.features.cameras) {
      if (features.count() > 0 && features.descriptor_bytes != selector.descriptor_bytes()) {
        throw InputError("feature frame " + std::to_string(frame.index) + " has " +
                         std::to_string(features.descriptor_bytes) + "-byte descriptors, the map " +
                         std::to_string(selector.descriptor_bytes()) + " (features of another kind)");
      }
    }
  }
  const std::string& name = vehicle.name();
  double selection_seconds = 0.0;
  // The vehicle's end of the downlink: the selection reaches the tracker through the landmark
  // cache, as over the mesh.
  DownlinkReceiver& downlink = vehicle.downlink();
  const auto select = [&](const SelectionRequest& tracker_request) {
    SelectionRequest request = tracker_request;
    downlink.Prepare(&request);
    const auto start = std::chrono::steady_clock::now();
    Selection selection = selector.Select(name, request);
    selection_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (options.on_selection) options.on_selection(request, selection);
    return downlink.Receive(std::move(selection));
  };

  std::vector<SortieIteration> iterations;
  iterations.reserve(sortie.frames.size());
  size_t next_odometry = 0;
  size_t next_fix = 0;
  const std::string phase = "localize " + sortie.path.filename().string();
  ReportProgress(options.progress, phase, 0, sortie.frames.size());
  for (size_t k = 0; k < sortie.frames.size(); ++k) {
    const io::SortieFrame& frame = sortie.frames[k];
    SortieIteration it;
    it.frame_index = frame.index;
    it.ground_truth = sortie.GroundTruthAt(frame.stamp_ns);
    if (k == 0 && options.initial == InitialPose::kGroundTruth && it.ground_truth) {
      tracker.SetInitialPose(*it.ground_truth);
    }
    if (k == 0 && options.initial == InitialPose::kReference) {
      if (const auto reference = sortie.ReferenceAt(frame.stamp_ns)) tracker.SetInitialPose(*reference);
    }
    // The odometry up to the frame's time, the increment that spans it included (the tracker
    // interpolates within it), as the pose solver service waits for it.
    while (next_odometry < sortie.odometry.size() &&
           sortie.odometry[next_odometry].start_stamp_ns <= frame.stamp_ns) {
      tracker.AddOdometry(sortie.odometry[next_odometry++]);
    }
    // The GNSS fixes up to the frame's time, as the receiver gives them (none for a vehicle that
    // starts without one).
    while (options.initial != InitialPose::kRelocalize && next_fix < sortie.gnss.size() &&
           sortie.gnss[next_fix].stamp_ns <= frame.stamp_ns) {
      tracker.AddPositionFix(sortie.gnss[next_fix].stamp_ns, sortie.gnss[next_fix].position);
      ++next_fix;
    }
    it.result = tracker.Run(frame.features, select);
    iterations.push_back(std::move(it));
    ReportProgress(options.progress, phase, k + 1, sortie.frames.size());
  }
  SortieLocalization run = SummarizeIterations(std::move(iterations));
  run.selection_ms_per_iteration = 1e3 * selection_seconds / static_cast<double>(sortie.frames.size());
  return run;
}

}  // namespace perennial::localization
