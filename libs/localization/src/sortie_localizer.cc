#include "perennial/localization/sortie_localizer.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

#include "perennial/common/error.h"
#include "perennial/common/progress.h"
#include "perennial/localization/prior.h"
#include "perennial/msg/rig_conversion.h"

namespace perennial::localization {

std::string_view InitialPoseName(InitialPose initial) {
  return initial == InitialPose::kGroundTruth ? "ground-truth" : "relocalize";
}

InitialPose ParseInitialPose(std::string_view name) {
  if (name == "ground-truth") return InitialPose::kGroundTruth;
  if (name == "relocalize") return InitialPose::kRelocalize;
  throw InputError("unknown initial pose '" + std::string(name) + "' (expected ground-truth or relocalize)");
}

bool SortieLocalizerOptions::Check(std::string* why) const {
  std::string inner;
  if (!localizer.Check(&inner)) {
    *why = "localizer: " + inner;
    return false;
  }
  if (relocalize_after_lost == 0) {
    *why = "relocalize_after_lost must be at least 1";
    return false;
  }
  return true;
}

namespace {

double Rms(double sum_sq, size_t n) {
  return n == 0 ? std::numeric_limits<double>::quiet_NaN() : std::sqrt(sum_sq / static_cast<double>(n));
}

}  // namespace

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

SortieLocalization LocalizeSortie(const map::Map& map, const io::Sortie& sortie, const SortieLocalizerOptions& options) {
  std::string why;
  if (!options.Check(&why)) throw InputError("sortie localizer options: " + why);
  const std::string where = sortie.path.string() + ": ";
  if (map.landmarks().empty()) throw InputError("the map holds no landmark: nothing to localize against");
  if (sortie.frames.empty()) throw InputError(where + "no frame to localize");
  if (!sortie.has_features) throw InputError(where + "the frames have no features (extract them first)");
  CheckSortieRig(map, sortie);

  Localizer localizer(map, sortie.rig, options.localizer);
  const OdometryIntegrator odometry(sortie.odometry);
  ConstantVelocityModel constant_velocity;

  SortieLocalization out;
  std::map<uint32_t, uint32_t> observed;
  double prior_sq = 0.0, gt_sq = 0.0, r_obs_sum = 0.0, r_sel_sum = 0.0, seconds = 0.0;
  size_t prior_n = 0, gt_n = 0, r_obs_n = 0, r_sel_n = 0;
  std::optional<geometry::Rigid3d> last;  // pose of the previous iteration (refined or dead-reckoned)
  int64_t last_ns = 0;
  uint32_t lost_in_a_row = 0;
  Progress progress("localize " + sortie.path.filename().string(), sortie.frames.size(), options.show_progress);
  for (size_t k = 0; k < sortie.frames.size(); ++k) {
    const io::SortieFrame& frame = sortie.frames[k];
    SortieIteration it;
    it.frame_index = frame.index;
    it.ground_truth = sortie.GroundTruthAt(frame.stamp_ns);
    if (k == 0 && options.initial == InitialPose::kGroundTruth && it.ground_truth) last = it.ground_truth;

    if (!last) {
      it.result = localizer.Relocalize(frame.features, std::nullopt);
    } else {
      geometry::Rigid3d prior = *last;
      if (k > 0) {
        if (const auto motion = odometry.Motion(last_ns, frame.stamp_ns)) {
          prior = *last * *motion;
        } else if (const auto predicted = constant_velocity.Predict(frame.stamp_ns)) {
          prior = *predicted;  // a recording without odometry
        }
      }
      if (lost_in_a_row >= options.relocalize_after_lost) {
        it.result = localizer.Relocalize(frame.features, prior);
      } else {
        it.result = localizer.Step(frame.features, prior);
        if (!it.result.localized && options.relocalize_on_failure) {
          IterationResult again = localizer.Relocalize(frame.features, prior);
          again.seconds += it.result.seconds;
          if (again.localized) it.result = std::move(again);
        }
      }
    }
    const IterationResult& r = it.result;
    if (r.relocalization) ++out.relocalizations;
    seconds += r.seconds;
    if (r.localized) {
      ++out.localized;
      lost_in_a_row = 0;
      if (!r.relocalization) {
        prior_sq += (r.prior_map_from_body.translation - r.map_from_body.translation).squaredNorm();
        ++prior_n;
      }
      if (it.ground_truth) {
        gt_sq += (r.map_from_body.translation - it.ground_truth->translation).squaredNorm();
        ++gt_n;
      }
      out.estimate.poses.push_back({frame.stamp_ns, r.map_from_body});
      constant_velocity.Update(frame.stamp_ns, r.map_from_body);
      for (uint32_t l : r.observed) ++observed[l];
      last = r.map_from_body;
    } else {
      ++lost_in_a_row;
      // Dead-reckon: keep the prior (identity after a failed global relocalization means "still unknown").
      if (last || !r.relocalization) last = r.map_from_body;
    }
    last_ns = frame.stamp_ns;
    if (r.r_obs) { r_obs_sum += *r.r_obs; ++r_obs_n; }
    if (r.r_sel) { r_sel_sum += *r.r_sel; ++r_sel_n; }
    out.iterations.push_back(std::move(it));
    progress.Advance();
  }
  progress.Finish();
  out.rms_prior_m = Rms(prior_sq, prior_n);
  out.rms_gt_m = Rms(gt_sq, gt_n);
  if (r_obs_n) out.r_obs = r_obs_sum / static_cast<double>(r_obs_n);
  if (r_sel_n) out.r_sel = r_sel_sum / static_cast<double>(r_sel_n);
  out.ms_per_iteration = 1e3 * seconds / static_cast<double>(sortie.frames.size());
  out.observed_counts.assign(observed.begin(), observed.end());
  return out;
}

}  // namespace perennial::localization
