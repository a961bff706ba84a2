#include "perennial/localization/pose_tracker.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iomanip>
#include <limits>
#include <sstream>

#include "perennial/common/error.h"
#include "perennial/localization/selection.h"

namespace perennial::localization {

bool PoseTrackerOptions::Check(std::string* why) const {
  std::string inner;
  if (!matching.Check(&inner)) {
    *why = "matching: " + inner;
    return false;
  }
  if (!(rematch_radius_px >= 0.0) || !std::isfinite(rematch_radius_px)) {
    *why = "rematch_radius_px must be 0 (off) or a positive radius";
    return false;
  }
  if (!(rematch_below_inlier_share >= 0.0 && rematch_below_inlier_share <= 1.0)) {
    *why = "rematch_below_inlier_share must be in [0, 1]";
    return false;
  }
  if (!(gnss_sigma_m > 0.0) || !std::isfinite(gnss_sigma_m)) {
    *why = "gnss_sigma_m must be a positive distance";
    return false;
  }
  if (!(gnss_gate_sigmas >= 0.0) || !std::isfinite(gnss_gate_sigmas)) {
    *why = "gnss_gate_sigmas must be 0 (off) or a positive number of sigma";
    return false;
  }
  if (!(gnss_max_age_s >= 0.0) || !std::isfinite(gnss_max_age_s)) {
    *why = "gnss_max_age_s must be a non-negative duration";
    return false;
  }
  if (!(verify_below_inlier_share >= 0.0 && verify_below_inlier_share <= 1.0)) {
    *why = "verify_below_inlier_share must be in [0, 1]";
    return false;
  }
  if (!solver.Check(&inner)) {
    *why = "solver: " + inner;
    return false;
  }
  if (!relocalization_matching.Check(&inner)) {
    *why = "relocalization_matching: " + inner;
    return false;
  }
  if (!relocalization_solver.Check(&inner)) {
    *why = "relocalization_solver: " + inner;
    return false;
  }
  return true;
}

namespace {

using Clock = std::chrono::steady_clock;

const PoseTrackerOptions& Checked(const PoseTrackerOptions& options) {
  std::string why;
  if (!options.Check(&why)) throw InputError("pose tracker options: " + why);
  return options;
}

double SecondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// 2D-3D correspondences for the pose solver, each with the keypoint and landmark it came from.
struct CorrespondenceSet {
  std::vector<PoseCorrespondence> correspondences;
  std::vector<KeypointObservation> sources;  // parallel

  void Add(const LandmarkSet& set, const msg::CameraFeatures& features, uint32_t keypoint, uint32_t landmark) {
    PoseCorrespondence c;
    c.camera_index = features.camera_index;
    c.pixel = Eigen::Vector2d(features.x[keypoint], features.y[keypoint]);
    c.point_in_map = set.positions[landmark];
    c.landmark = set.ids[landmark];
    correspondences.push_back(c);
    sources.push_back({set.ids[landmark], features.camera_index, keypoint});
  }

  // The inliers of a successful solve: their keypoints, and O_k (their landmarks, sorted, once each).
  void Inliers(const PoseSolverSummary& summary, std::vector<map::LandmarkId>* observed,
               std::vector<KeypointObservation>* keypoints) const {
    for (uint32_t i : summary.inliers) {
      observed->push_back(sources[i].landmark);
      keypoints->push_back(sources[i]);
    }
    std::sort(observed->begin(), observed->end());
    observed->erase(std::unique(observed->begin(), observed->end()), observed->end());
  }
};

}  // namespace

// A solve that a check outside the solver refuses (`why` not empty): no pose, no inliers, so no
// feedback either.
void PoseTracker::Refuse(const std::string& why, Solved* solved, std::string* status) {
  if (why.empty()) return;
  solved->summary.status = PoseStatus::kDegenerate;
  solved->observed.clear();
  solved->keypoints.clear();
  *status = why;
}

namespace {

bool FinitePose(const geometry::Rigid3d& pose) {
  return pose.translation.allFinite() && pose.rotation.coeffs().allFinite() && pose.rotation.norm() > 0.5;
}

}  // namespace

PoseTracker::PoseTracker(const geometry::CameraRig& rig, const PoseTrackerOptions& options)
    : rig_(rig),
      options_(Checked(options)),
      solver_(rig, options.solver),
      relocalization_solver_(rig, options.relocalization_solver) {
  if (rig_.size() == 0) throw InputError("pose tracker: the rig has no camera");
}

void PoseTracker::AddOdometry(const msg::WheelOdometry& increment) {
  odometry_.Add(increment);
  DropOldOdometry();
}

void PoseTracker::DropOldOdometry() {
  // Only the motion since the last frame (or the latest fix, when older) is ever asked for; a day
  // of 50 Hz odometry would otherwise be kept whole.
  if (!last_ns_) return;
  odometry_.DropBefore(fix_ ? std::min(*last_ns_, fix_->stamp_ns) : *last_ns_);
}

void PoseTracker::AddPositionFix(int64_t stamp_ns, const Eigen::Vector3d& position_in_map) {
  if (!position_in_map.allFinite()) {
    throw InputError("pose tracker: the GNSS fix at stamp " + std::to_string(stamp_ns) + " ns is not finite");
  }
  if (fix_ && stamp_ns < fix_->stamp_ns) return;  // an older fix than the one held says nothing new
  fix_ = Fix{stamp_ns, position_in_map};
}

bool PoseTracker::HasFreshFix(int64_t stamp_ns) const {
  return fix_ && std::abs(static_cast<double>(stamp_ns - fix_->stamp_ns)) <= options_.gnss_max_age_s * 1e9;
}

std::string PoseTracker::GnssDisagreement(const geometry::Rigid3d& map_from_body, int64_t stamp_ns) const {
  if (options_.gnss_gate_sigmas <= 0.0 || !HasFreshFix(stamp_ns)) return {};
  const auto moved = odometry_.Motion(std::min(stamp_ns, fix_->stamp_ns), std::max(stamp_ns, fix_->stamp_ns));
  if (!moved) return {};
  const double distance = (map_from_body.translation - fix_->position).head<2>().norm();
  const double gate = options_.gnss_gate_sigmas * options_.gnss_sigma_m + moved->translation.norm();
  if (distance <= gate) return {};
  std::ostringstream why;
  why << std::fixed << std::setprecision(1) << "gnss-disagrees: " << distance << " m from the GNSS fix (gate "
      << gate << " m)";
  return why.str();
}

void PoseTracker::SetInitialPose(const geometry::Rigid3d& map_from_body) {
  if (!FinitePose(map_from_body)) throw InputError("pose tracker: the initial pose is not finite");
  last_ = map_from_body;
}

void PoseTracker::Reset() {
  if (open_) throw InputError("pose tracker: reset while frame " + std::to_string(open_->frame.frame_index) + " is open");
  odometry_ = OdometryIntegrator();
  constant_velocity_.Reset();
  last_.reset();
  last_ns_.reset();
  fix_.reset();
  lost_in_a_row_ = 0;
  last_inliers_ = 0;
  began_ = false;
  feedback_request_id_ = 0;
  feedback_map_version_ = 0;
  feedback_.clear();
}

void PoseTracker::CheckFrame(const msg::FeatureFrame& frame) const {
  for (const msg::CameraFeatures& features : frame.cameras) {
    if (features.camera_index >= rig_.size()) {
      throw InputError("feature frame " + std::to_string(frame.frame_index) + " has camera index " +
                       std::to_string(features.camera_index) + " but the rig has " + std::to_string(rig_.size()) +
                       " cameras");
    }
  }
}

void PoseTracker::CheckAnswer(const Selection& answer) const {
  if (!open_) throw InputError("pose tracker: an answer without an open iteration");
  if (answer.request_id != open_->request.request_id) {
    throw InputError("pose tracker: the answer is for request " + std::to_string(answer.request_id) +
                     ", the open one is " + std::to_string(open_->request.request_id));
  }
  answer.landmarks.Check("selection of request " + std::to_string(answer.request_id));
  answer.reference.Check("reference of request " + std::to_string(answer.request_id));
  for (const LandmarkSet* set : {&answer.landmarks, &answer.reference}) {
    if (set->empty()) continue;
    for (const msg::CameraFeatures& features : open_->frame.cameras) {
      if (features.count() > 0 && features.descriptor_bytes != set->descriptor_bytes) {
        throw InputError("feature frame " + std::to_string(open_->frame.frame_index) + " has " +
                         std::to_string(features.descriptor_bytes) + "-byte descriptors, the map " +
                         std::to_string(set->descriptor_bytes) + " (features of another kind)");
      }
    }
  }
}

SelectionRequest PoseTracker::MakeRequest(RequestPurpose purpose) {
  SelectionRequest request;
  request.stamp_ns = open_->frame.header.stamp_ns;
  request.frame_index = open_->frame.frame_index;
  request.request_id = next_request_id_++;
  request.purpose = purpose;
  request.prior_map_from_body = open_->prior;
  if (!request.prior_map_from_body && open_->search_centre) {
    // A position to search around; the selector reads no orientation from a relocalization's prior.
    request.prior_map_from_body = geometry::Rigid3d(Eigen::Quaterniond::Identity(), *open_->search_centre);
  }
  request.with_reference = options_.compute_reference && purpose == RequestPurpose::kTrack;
  request.sortie_start = !began_;
  began_ = true;
  request.feedback_request_id = feedback_request_id_;
  request.feedback_map_version = feedback_map_version_;
  request.observed = std::move(feedback_);
  feedback_request_id_ = 0;
  feedback_map_version_ = 0;
  feedback_.clear();
  open_->request = request;
  return request;
}

SelectionRequest PoseTracker::Begin(const msg::FeatureFrame& frame) {
  if (open_) {
    throw InputError("pose tracker: frame " + std::to_string(frame.frame_index) + " begun while frame " +
                     std::to_string(open_->frame.frame_index) + " is still open");
  }
  CheckFrame(frame);
  const int64_t stamp = frame.header.stamp_ns;
  if (last_ns_ && stamp <= *last_ns_) {
    throw InputError("feature frame " + std::to_string(frame.frame_index) + " (stamp " + std::to_string(stamp) +
                     " ns) does not follow the previous frame (" + std::to_string(*last_ns_) + " ns)");
  }
  Open open;
  open.frame = frame;
  if (last_) {
    geometry::Rigid3d prior = *last_;
    if (last_ns_) {
      if (const auto motion = odometry_.Motion(*last_ns_, stamp)) {
        prior = *last_ * *motion;
      } else if (const auto predicted = constant_velocity_.Predict(stamp)) {
        prior = *predicted;  // no odometry
      }
    }
    open.prior = prior;
  } else if (HasFreshFix(stamp)) {
    open.search_centre = fix_->position;
  }
  open.result.stamp_ns = stamp;
  open.result.frame_index = frame.frame_index;
  open.result.prior_map_from_body = open.prior.value_or(geometry::Rigid3d());
  open.result.map_from_body = open.result.prior_map_from_body;
  open_ = std::move(open);
  const bool track =
      open_->prior && (options_.relocalize_after_lost == 0 || lost_in_a_row_ < options_.relocalize_after_lost);
  SelectionRequest request = MakeRequest(track ? RequestPurpose::kTrack : RequestPurpose::kRelocalize);
  open_->result.request_id = request.request_id;
  return request;
}

PoseTracker::Solved PoseTracker::MatchAndSolve(const msg::FeatureFrame& frame, const geometry::Rigid3d& prior,
                                               const LandmarkSet& set, double radius_px) const {
  Solved out;
  CorrespondenceSet correspondences;
  std::vector<Eigen::Vector2d> predicted(set.size());
  const double nan = std::numeric_limits<double>::quiet_NaN();
  features::GuidedMatchOptions matching = options_.matching;
  matching.radius_px = radius_px;
  for (const msg::CameraFeatures& features : frame.cameras) {
    if (features.count() == 0) continue;
    const geometry::RigCamera& camera = rig_.at(features.camera_index);
    const geometry::Rigid3d camera_from_map = (prior * camera.body_from_camera).Inverse();
    for (size_t i = 0; i < set.size(); ++i) {
      const auto projection = camera.camera.Project(camera_from_map * set.positions[i]);
      predicted[i] = projection.valid() ? projection.pixel : Eigen::Vector2d(nan, nan);
    }
    const features::GuidedMatcher matcher(features, radius_px);
    for (const features::Match& m : matcher.FindMatches(predicted, set.descriptors, set.descriptor_bytes, matching)) {
      correspondences.Add(set, features, m.query, m.train);
    }
  }
  out.matches = correspondences.correspondences.size();
  out.summary = solver_.Solve(correspondences.correspondences, prior);
  if (out.summary.success()) correspondences.Inliers(out.summary, &out.observed, &out.keypoints);
  return out;
}

PoseTracker::Solved PoseTracker::Track(const msg::FeatureFrame& frame, const geometry::Rigid3d& prior,
                                       const LandmarkSet& set) const {
  Solved first = MatchAndSolve(frame, prior, set, options_.matching.radius_px);
  if (!first.summary.success() || options_.rematch_radius_px <= 0.0) return first;
  // A prediction good enough that the solve kept nearly every match leaves nothing to re-match.
  if (static_cast<double>(first.summary.inliers.size()) >=
      options_.rematch_below_inlier_share * static_cast<double>(first.matches)) {
    return first;
  }
  // One re-match, then more (up to kPasses) while the pose still moves by more than a centimetre:
  // each pass starts closer to the truth, so more true matches fall inside the radius. Gating the
  // first pass on how far the solve moved does not work: a pose dragged towards a wrong prior is
  // precisely one that moved little (KITTI 07 without odometry: 3.3 cm RMS gated, 1.0 cm always).
  constexpr int kPasses = 3;
  for (int pass = 0; pass < kPasses; ++pass) {
    Solved next = MatchAndSolve(frame, first.summary.map_from_body, set, options_.rematch_radius_px);
    if (!next.summary.success()) break;
    const double moved = (next.summary.map_from_body.translation - first.summary.map_from_body.translation).norm();
    first = std::move(next);
    if (moved < 0.01) break;
  }
  return first;
}

PoseTracker::Solved PoseTracker::Relocalize(const msg::FeatureFrame& frame, const LandmarkSet& set) const {
  Solved out;
  const features::DescriptorIndex index(set.descriptors, set.descriptor_bytes);
  CorrespondenceSet correspondences;
  for (const msg::CameraFeatures& features : frame.cameras) {
    if (features.count() == 0) continue;
    for (const features::Match& m :
         index.FindMatches(features.descriptors, features.descriptor_bytes, options_.relocalization_matching)) {
      correspondences.Add(set, features, m.query, m.train);
    }
  }
  out.matches = correspondences.correspondences.size();
  out.summary = relocalization_solver_.Solve(correspondences.correspondences);
  if (out.summary.success()) correspondences.Inliers(out.summary, &out.observed, &out.keypoints);
  return out;
}

TrackerStep PoseTracker::Continue(const Selection& answer) {
  CheckAnswer(answer);
  const auto start = Clock::now();
  Open& open = *open_;
  IterationResult& r = open.result;
  TrackerStep step;
  if (open.request.purpose == RequestPurpose::kTrack) {
    open.tracked = true;
    r.map_version = answer.map_version;
    r.candidates = answer.candidates;
    if (!answer.ok()) {
      r.status = answer.status;
    } else {
      r.selected = answer.landmarks.size();
      r.r_sel = SelectionRatio(r.selected, r.candidates);
      Solved solved = Track(open.frame, *open.prior, answer.landmarks);
      r.matches = solved.matches;
      r.status = std::string(PoseStatusName(solved.summary.status));
      if (solved.summary.success()) Refuse(GnssDisagreement(solved.summary.map_from_body, r.stamp_ns), &solved, &r.status);
      if (solved.summary.success()) {
        r.localized = true;
        r.map_from_body = solved.summary.map_from_body;
        r.covariance = solved.summary.covariance;
        r.inliers = solved.observed.size();
        r.observed = solved.observed;
        r.keypoint_observations = solved.keypoints;
      }
      // O_k goes back with the next request, whatever happens next in this iteration.
      feedback_request_id_ = answer.request_id;
      feedback_map_version_ = answer.map_version;
      feedback_ = solved.observed;
      if (options_.compute_reference && !answer.reference.empty()) {
        const Solved reference = Track(open.frame, *open.prior, answer.reference);
        r.reference_inliers = reference.observed.size();
        r.r_obs = ObservationRatio(r.inliers, reference.observed.size());
      }
    }
    r.seconds = SecondsSince(start);
    const bool weak = r.localized && last_inliers_ > 0 &&
                      static_cast<double>(r.inliers) < options_.verify_below_inlier_share * static_cast<double>(last_inliers_);
    if ((!r.localized || weak) && options_.relocalize_on_failure) {
      r.verified = weak;
      step.request = MakeRequest(RequestPurpose::kRelocalize);
      return step;
    }
    step.result = Finish();
    return step;
  }

  // A relocalization: the iteration's first attempt (no prior, or lost for too long), or the retry
  // of a failed tracking attempt, which it replaces only when it succeeds.
  IterationResult again;
  again.stamp_ns = r.stamp_ns;
  again.frame_index = r.frame_index;
  again.request_id = r.request_id;
  again.map_version = answer.map_version;
  again.relocalization = true;
  again.prior_map_from_body = r.prior_map_from_body;
  again.map_from_body = r.prior_map_from_body;
  again.candidates = answer.candidates;
  again.selected = answer.landmarks.size();
  if (!answer.ok()) {
    again.status = answer.status;
  } else {
    Solved solved = Relocalize(open.frame, answer.landmarks);
    again.matches = solved.matches;
    again.status = std::string(PoseStatusName(solved.summary.status));
    if (solved.summary.success()) Refuse(GnssDisagreement(solved.summary.map_from_body, r.stamp_ns), &solved, &again.status);
    if (solved.summary.success()) {
      again.localized = true;
      again.map_from_body = solved.summary.map_from_body;
      again.covariance = solved.summary.covariance;
      again.observed = solved.observed;
      again.keypoint_observations = solved.keypoints;
      again.inliers = again.observed.size();
    }
  }
  again.seconds = SecondsSince(start);
  if (!open.tracked) {
    r = std::move(again);
  } else if (again.localized && (!r.localized || again.inliers > r.inliers)) {
    // It replaces a failed tracking solve, or a weak one it outnumbers in inliers.
    again.seconds += r.seconds;
    again.verified = r.verified;
    r = std::move(again);
  } else {
    r.seconds += again.seconds;
  }
  step.result = Finish();
  return step;
}

IterationResult PoseTracker::Abandon(const std::string& why) {
  if (!open_) throw InputError("pose tracker: nothing to abandon");
  IterationResult& r = open_->result;
  if (!r.localized) r.status = why;
  return Finish();
}

IterationResult PoseTracker::Finish() {
  IterationResult r = std::move(open_->result);
  const bool had_prior = open_->prior.has_value();
  open_.reset();
  if (r.localized) {
    lost_in_a_row_ = 0;
    // Tracking solves are compared with tracking solves: a relocalization matches every landmark
    // sent around the prior, not the selection, and keeps more inliers than tracking will.
    if (!r.relocalization) last_inliers_ = r.inliers;
    constant_velocity_.Update(r.stamp_ns, r.map_from_body);
    last_ = r.map_from_body;
  } else {
    ++lost_in_a_row_;
    // Dead-reckon: keep the prior. Without one (a failed relocalization against the whole map) the
    // pose stays unknown.
    if (had_prior) last_ = r.map_from_body;
  }
  last_ns_ = r.stamp_ns;
  DropOldOdometry();
  return r;
}

}  // namespace perennial::localization
