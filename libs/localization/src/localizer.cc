#include "perennial/localization/localizer.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "perennial/common/error.h"
#include "perennial/features/matching.h"
#include "perennial/localization/selection.h"

namespace perennial::localization {

bool LocalizerOptions::Check(std::string* why) const {
  if (!(candidate_radius_m > 0.0) || !std::isfinite(candidate_radius_m)) {
    *why = "candidate_radius_m must be a positive distance";
    return false;
  }
  std::string inner;
  if (!ranker.Check(&inner)) {
    *why = "ranker: " + inner;
    return false;
  }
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
  if (!(relocalization_radius_m > 0.0) || !std::isfinite(relocalization_radius_m)) {
    *why = "relocalization_radius_m must be a positive distance";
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
  if (!solver.Check(&inner)) {
    *why = "solver: " + inner;
    return false;
  }
  return true;
}

namespace {

const LocalizerOptions& Checked(const LocalizerOptions& options) {
  std::string why;
  if (!options.Check(&why)) throw InputError("localizer options: " + why);
  return options;
}

// The first descriptor of each landmark, one row per landmark, in the order given.
std::vector<uint8_t> GatherDescriptors(const map::Map& map, const std::vector<uint32_t>& landmarks, uint32_t bytes) {
  std::vector<uint8_t> rows(landmarks.size() * bytes);
  for (size_t i = 0; i < landmarks.size(); ++i) {
    const map::Landmark& l = map.landmarks()[landmarks[i]];
    std::copy_n(l.descriptors.begin(), bytes, rows.begin() + static_cast<std::ptrdiff_t>(i * bytes));
  }
  return rows;
}

// 2D-3D correspondences for the pose solver, each with the keypoint and landmark it came from.
struct CorrespondenceSet {
  std::vector<PoseCorrespondence> correspondences;
  std::vector<KeypointObservation> sources;  // parallel

  void Add(const map::Map& map, const msg::CameraFeatures& features, uint32_t keypoint, uint32_t landmark) {
    PoseCorrespondence c;
    c.camera_index = features.camera_index;
    c.pixel = Eigen::Vector2d(features.x[keypoint], features.y[keypoint]);
    c.point_in_map = map.landmarks()[landmark].position_in_map;
    c.landmark = map.landmarks()[landmark].id;
    correspondences.push_back(c);
    sources.push_back({landmark, features.camera_index, keypoint});
  }

  // The inliers of a successful solve: their keypoints, and O_k (their landmarks, sorted, once each).
  void Inliers(const PoseSolverSummary& summary, std::vector<uint32_t>* observed,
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

Localizer::Localizer(const map::Map& map, const geometry::CameraRig& rig, const LocalizerOptions& options)
    : map_(map),
      rig_(rig),
      options_(Checked(options)),
      ranker_(map, options.ranker),
      solver_(rig, options.solver),
      relocalization_solver_(rig, options.relocalization_solver) {
  for (const map::Landmark& l : map.landmarks()) {
    const auto bytes = static_cast<uint32_t>(l.descriptor_bytes());
    if (descriptor_bytes_ == 0) descriptor_bytes_ = bytes;
    if (bytes != descriptor_bytes_) {
      throw InputError("map landmark " + std::to_string(l.id.value()) + " has " + std::to_string(bytes) +
                       "-byte descriptors, others " + std::to_string(descriptor_bytes_));
    }
  }
}

void Localizer::CheckFrame(const msg::FeatureFrame& frame) const {
  for (const msg::CameraFeatures& features : frame.cameras) {
    if (features.camera_index >= rig_.size()) {
      throw InputError("feature frame " + std::to_string(frame.frame_index) + " has camera index " +
                       std::to_string(features.camera_index) + " but the rig has " + std::to_string(rig_.size()) +
                       " cameras");
    }
    if (features.count() > 0 && features.descriptor_bytes != descriptor_bytes_) {
      throw InputError("feature frame " + std::to_string(frame.frame_index) + " has " +
                       std::to_string(features.descriptor_bytes) + "-byte descriptors, the map " +
                       std::to_string(descriptor_bytes_) + " (features of another kind)");
    }
  }
}

Localizer::Solved Localizer::MatchAndSolve(const msg::FeatureFrame& frame, const geometry::Rigid3d& prior,
                                           const std::vector<uint32_t>& landmarks, double radius_px) const {
  Solved out;
  // The selected landmarks' descriptors, shared by every camera. The caller checked the frame.
  const std::vector<uint8_t> descriptors = GatherDescriptors(map_, landmarks, descriptor_bytes_);
  CorrespondenceSet set;
  std::vector<Eigen::Vector2d> predicted(landmarks.size());
  const double nan = std::numeric_limits<double>::quiet_NaN();
  features::GuidedMatchOptions matching = options_.matching;
  matching.radius_px = radius_px;
  for (const msg::CameraFeatures& features : frame.cameras) {
    if (features.count() == 0) continue;
    const geometry::RigCamera& camera = rig_.at(features.camera_index);
    const geometry::Rigid3d camera_from_map = (prior * camera.body_from_camera).Inverse();
    for (size_t i = 0; i < landmarks.size(); ++i) {
      const auto projection = camera.camera.Project(camera_from_map * map_.landmarks()[landmarks[i]].position_in_map);
      predicted[i] = projection.valid() ? projection.pixel : Eigen::Vector2d(nan, nan);
    }
    const features::GuidedMatcher matcher(features, radius_px);
    for (const features::Match& m : matcher.FindMatches(predicted, descriptors, descriptor_bytes_, matching)) {
      set.Add(map_, features, m.query, landmarks[m.train]);
    }
  }
  out.matches = set.correspondences.size();
  out.summary = solver_.Solve(set.correspondences, prior);
  if (out.summary.success()) set.Inliers(out.summary, &out.observed, &out.keypoints);
  return out;
}

Localizer::Solved Localizer::Track(const msg::FeatureFrame& frame, const geometry::Rigid3d& prior,
                                   const std::vector<uint32_t>& landmarks) const {
  Solved first = MatchAndSolve(frame, prior, landmarks, options_.matching.radius_px);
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
    Solved next = MatchAndSolve(frame, first.summary.map_from_body, landmarks, options_.rematch_radius_px);
    if (!next.summary.success()) break;
    const double moved = (next.summary.map_from_body.translation - first.summary.map_from_body.translation).norm();
    first = std::move(next);
    if (moved < 0.01) break;
  }
  return first;
}

IterationResult Localizer::Step(const msg::FeatureFrame& frame, const geometry::Rigid3d& prior_map_from_body) {
  const auto start = std::chrono::steady_clock::now();
  IterationResult r;
  r.stamp_ns = frame.header.stamp_ns;
  r.prior_map_from_body = prior_map_from_body;
  r.map_from_body = prior_map_from_body;
  const std::vector<uint32_t> candidates =
      map_.CandidateLandmarkIndices(prior_map_from_body.translation, options_.candidate_radius_m);
  r.candidates = candidates.size();
  CheckFrame(frame);
  if (candidates.empty()) {
    r.status = "no map landmark within " + std::to_string(options_.candidate_radius_m) + " m of the prior";
  } else {
    const RankedSelection selection = ranker_.Select(candidates);
    r.selected = selection.selected.size();
    r.r_sel = SelectionRatio(r.selected, r.candidates);
    const Solved solved = Track(frame, prior_map_from_body, selection.selected);
    r.matches = solved.matches;
    r.status = std::string(PoseStatusName(solved.summary.status));
    if (solved.summary.success()) {
      r.localized = true;
      r.map_from_body = solved.summary.map_from_body;
      r.inliers = solved.observed.size();
      r.observed = solved.observed;
      r.keypoint_observations = solved.keypoints;
    }
    ranker_.Feedback(selection.selected, solved.observed);
    if (options_.compute_reference) {
      const Solved reference = Track(frame, prior_map_from_body, candidates);
      r.reference_inliers = reference.observed.size();
      r.r_obs = ObservationRatio(r.inliers, reference.observed.size());
    }
  }
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return r;
}

IterationResult Localizer::Relocalize(const msg::FeatureFrame& frame,
                                      const std::optional<geometry::Rigid3d>& near_pose) {
  const auto start = std::chrono::steady_clock::now();
  CheckFrame(frame);
  IterationResult r;
  r.stamp_ns = frame.header.stamp_ns;
  r.relocalization = true;
  r.prior_map_from_body = near_pose.value_or(geometry::Rigid3d());
  r.map_from_body = r.prior_map_from_body;
  std::vector<uint32_t> candidates;
  if (near_pose) {
    candidates = map_.CandidateLandmarkIndices(near_pose->translation, options_.relocalization_radius_m);
  } else {
    candidates.resize(map_.landmarks().size());
    for (uint32_t i = 0; i < candidates.size(); ++i) candidates[i] = i;
  }
  r.candidates = candidates.size();
  if (candidates.empty()) {
    r.status = "no map landmark within " + std::to_string(options_.relocalization_radius_m) + " m to relocalize";
  } else {
    const features::DescriptorIndex index(GatherDescriptors(map_, candidates, descriptor_bytes_), descriptor_bytes_);
    CorrespondenceSet set;
    for (const msg::CameraFeatures& features : frame.cameras) {
      if (features.count() == 0) continue;
      for (const features::Match& m :
           index.FindMatches(features.descriptors, features.descriptor_bytes, options_.relocalization_matching)) {
        set.Add(map_, features, m.query, candidates[m.train]);
      }
    }
    r.matches = set.correspondences.size();
    const PoseSolverSummary summary = relocalization_solver_.Solve(set.correspondences);
    r.status = std::string(PoseStatusName(summary.status));
    if (summary.success()) {
      r.localized = true;
      r.map_from_body = summary.map_from_body;
      set.Inliers(summary, &r.observed, &r.keypoint_observations);
      r.inliers = r.observed.size();
    }
  }
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return r;
}

}  // namespace perennial::localization
