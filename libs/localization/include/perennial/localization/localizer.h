#pragma once
// One iteration of the localization loop (METHOD.md, "Iterative localization with landmark
// selection"): candidates C_k near the prior, ranking and selection S_k, projection-guided 2D-3D
// matching of the rig's keypoints against S_k, absolute pose and refinement, and the inliers O_k
// fed back to the ranking. The same iteration can be solved with Omega(f_0, 1.0) on the same prior
// as the reference of r_obs. Knows nothing of recordings or DDS: the caller supplies the prior
// (odometry, prior.h) and the FeatureFrame, from a file or a topic.
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "perennial/features/guided_matching.h"
#include "perennial/geometry/camera_rig.h"
#include "perennial/localization/pose_solver.h"
#include "perennial/localization/ranking.h"
#include "perennial/map/map.h"
#include "perennial/msg/messages.h"

namespace perennial::localization {

struct LocalizerOptions {
  // C_k: landmarks observed from map vertices within this radius of the prior position.
  double candidate_radius_m = 30.0;
  RankerOptions ranker;
  features::GuidedMatchOptions matching;
  // After a successful solve the selected landmarks are matched again around the refined pose
  // with this radius and the pose solved once more (up to 3 times while it still moves). A prior off by decimetres (a constant-velocity
  // guess through a turn) puts wrong keypoints inside the first radius whose consensus drags the
  // pose towards the prior; around the refined pose the true matches dominate and a radius of a
  // few sigma of the keypoint noise leaves the wrong ones out. 0 disables the second pass.
  double rematch_radius_px = 5.0;
  // The re-match runs only when the first solve kept fewer than this share of its matches as
  // inliers: a prediction that put wrong keypoints inside the radius shows as rejected matches
  // (KITTI 07 frames dragged by a constant-velocity prior kept 55-65 %), while one from wheel
  // odometry keeps nearly all (99 % in bench_localization_iteration), and a second solve there
  // only doubles the cost of the iteration.
  double rematch_below_inlier_share = 0.9;
  PoseSolverOptions solver;
  // Also solve the iteration with Omega(f_0, 1.0) for r_obs (doubles the cost; evaluation only).
  bool compute_reference = false;
  // Relocalization (Relocalize): the landmarks within this radius of the coarse position (all of
  // them without one) are matched by descriptor alone, with a FLANN LSH index and the ratio test,
  // no prediction. Wider than the candidate radius: a vehicle that lost track for a few
  // iterations has dead-reckoned away from where it is.
  double relocalization_radius_m = 60.0;
  features::MatchOptions relocalization_matching;
  // Unguided matches hold many more outliers than guided ones (half or more): RANSAC gets a larger
  // budget, 20,000 GP3P hypotheses finding an all-inlier sample at 80 % outliers with probability
  // 1 - (1 - 0.2^4)^20000 > 0.9999 (a few tens of ms, paid only when lost).
  PoseSolverOptions relocalization_solver = [] {
    PoseSolverOptions o;
    o.ransac_max_iterations = 20000;
    return o;
  }();

  bool Check(std::string* why) const;
};

// An inlier of the solve: which keypoint of which camera matched which landmark (map index).
struct KeypointObservation {
  uint32_t landmark = 0;
  uint32_t camera = 0;
  uint32_t keypoint = 0;
};

struct IterationResult {
  int64_t stamp_ns = 0;
  bool localized = false;
  std::string status;  // PoseStatusName, or why nothing was solved
  geometry::Rigid3d prior_map_from_body;
  geometry::Rigid3d map_from_body;  // the refined pose when localized, else the prior
  size_t candidates = 0;
  size_t selected = 0;
  size_t matches = 0;
  size_t inliers = 0;  // |O_k|
  std::vector<uint32_t> observed;  // O_k: landmark indices of the inliers, sorted
  std::vector<KeypointObservation> keypoint_observations;  // the inliers themselves
  bool relocalization = false;     // solved by Relocalize (no prior, no ranking)
  std::optional<size_t> reference_inliers;  // |O_k| under Omega(f_0, 1.0), when computed
  std::optional<double> r_sel;
  std::optional<double> r_obs;
  double seconds = 0.0;
};

class Localizer {
 public:
  // Keeps a reference to `map` (it must outlive the localizer). Throws InputError when the options
  // do not Check, or the map's descriptors differ in size from what `descriptor_bytes` says.
  Localizer(const map::Map& map, const geometry::CameraRig& rig, const LocalizerOptions& options);

  // Runs iteration k. A frame whose camera indices are outside the rig throws InputError; every
  // other outcome (no candidate, too few matches, a failed solve) is a result with localized false,
  // and the ranking is fed back only when a pose was attempted.
  IterationResult Step(const msg::FeatureFrame& frame, const geometry::Rigid3d& prior_map_from_body);

  // Solves the frame without a prior pose: unguided matching against the landmarks near
  // `near_position` (LocalizerOptions::relocalization_radius_m; the whole map when nullopt), then
  // the absolute pose without prior. For the first frame of a sortie without an initial pose and
  // to recover after lost iterations. Does not touch the ranking (nothing was selected).
  // prior_map_from_body of the result is the pose it started from when given, else identity.
  IterationResult Relocalize(const msg::FeatureFrame& frame, const std::optional<geometry::Rigid3d>& near_pose);

  // Throws InputError when the frame's camera indices are outside the rig or its descriptors
  // differ in size from the map's.
  void CheckFrame(const msg::FeatureFrame& frame) const;

  const LocalizerOptions& options() const { return options_; }

 private:
  struct Solved {
    std::vector<uint32_t> observed;  // landmark indices of the inliers
    std::vector<KeypointObservation> keypoints;
    size_t matches = 0;
    PoseSolverSummary summary;
  };
  Solved MatchAndSolve(const msg::FeatureFrame& frame, const geometry::Rigid3d& prior,
                       const std::vector<uint32_t>& landmarks, double radius_px) const;
  // MatchAndSolve, then the re-match pass around the refined pose when it succeeded.
  Solved Track(const msg::FeatureFrame& frame, const geometry::Rigid3d& prior,
               const std::vector<uint32_t>& landmarks) const;

  const map::Map& map_;
  geometry::CameraRig rig_;
  LocalizerOptions options_;
  Ranker ranker_;
  PoseSolver solver_;
  PoseSolver relocalization_solver_;
  uint32_t descriptor_bytes_ = 0;
};

}  // namespace perennial::localization
