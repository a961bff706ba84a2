#pragma once
// The vehicle half of the localization loop (METHOD.md, steps 1 and 4-7): the prior of iteration k
// (the last pose moved by the wheel odometry since then, or a constant-velocity guess without
// odometry), projection-guided 2D-3D matching of the rig's keypoints against the landmarks the
// selector sent, the absolute pose and its refinement, O_k for the feedback, and the lost-state
// policy. It holds no map: only the LandmarkSet of each answer (landmark_selector.h).
//
// One iteration is an exchange of messages, so that it can be stepped in one process or run over
// DDS with the selector on another host:
//
//   SelectionRequest request = tracker.Begin(frame);        // -> selector
//   for (;;) {
//     TrackerStep step = tracker.Continue(selection);       // <- selector's answer
//     if (step.result) break;                               // the iteration is over
//     request = *step.request;                              // a relocalization around the prior
//   }
//
// (Run does exactly this with a synchronous selector.) Policy, as LocalizeSortie had it:
// - Start: with SetInitialPose (a surveyed start) the first frame is tracked from that pose; with a
//   fresh GNSS fix (AddPositionFix) it is relocalized around the fix; without either, against the
//   whole map.
// - A pose that a fresh GNSS fix contradicts by more than its error explains is refused.
// - A tracking iteration that fails is retried at once as a relocalization around its prior
//   (relocalize_on_failure): the prior was wrong, or the selection missed what the frame sees.
// - One that still fails keeps the dead-reckoned prior, so the next one searches where the
//   vehicle should be, tracking from it first again (relocalize_after_lost: by default the
//   tracker never gives up its dead-reckoned prior for relocalizations alone).
// - The feedback O_k of a kTrack selection goes out with the next request.
//
// Deterministic: no clock decides anything (IterationResult::seconds only measures), and the
// same frames, odometry and answers give the same poses bit for bit. Not thread-safe.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "perennial/features/guided_matching.h"
#include "perennial/features/matching.h"
#include "perennial/geometry/camera_rig.h"
#include "perennial/msg/messages.h"
#include "perennial/localization/landmark_selector.h"
#include "perennial/localization/pose_solver.h"
#include "perennial/localization/prior.h"

namespace perennial::localization {

struct PoseTrackerOptions {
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
  // Relocalization: the landmarks sent are matched by descriptor alone, with a FLANN LSH index
  // and the ratio test, no prediction.
  features::MatchOptions relocalization_matching;
  // Unguided matches hold many more outliers than guided ones (half or more): RANSAC gets a larger
  // budget, 20,000 GP3P hypotheses finding an all-inlier sample at 80 % outliers with probability
  // 1 - (1 - 0.2^4)^20000 > 0.9999 (a few tens of ms, paid only when lost).
  PoseSolverOptions relocalization_solver = [] {
    PoseSolverOptions o;
    o.ransac_max_iterations = 20000;
    return o;
  }();
  // Consecutive lost iterations after which the tracking attempt is skipped and every iteration
  // is a relocalization around the dead-reckoned pose until one succeeds; 0: never skipped.
  // Never, by default: a failed tracking attempt is followed by a relocalization anyway
  // (relocalize_on_failure), and wheel odometry keeps the dead-reckoned prior within the
  // guided-matching radius for hundreds of metres, where it finds matches that the
  // relocalization's descriptor-only matching misses among repeated structure under changed
  // light. The quick scenario's dusk (seed 1, the development seed) with Omega(f_rank, 0.2):
  // after 3 lost frames, 149 of 191 frames localized, every 3rd frame 19 of 64; tracked first,
  // 177 of 191 and 61 of 64, none of them falsely. Without odometry the constant-velocity prior
  // drifts away within seconds; a bound then saves the tracking attempts' selections.
  uint32_t relocalize_after_lost = 0;
  bool relocalize_on_failure = true;
  // A tracking solve that keeps fewer inliers than this share of the previous tracking solve's
  // is checked by a second hypothesis: a relocalization around its prior (as after a failure),
  // whose pose replaces the tracking one when it keeps more inliers. Guided matching around a
  // wrong prior (a constant-velocity guess while the car accelerates, a frame 2-3 m on) finds a
  // consistent wrong pose among the keypoints inside the radius: on KITTI 07 strided by 4 and 6
  // frames such solves kept 4-11 % of the previous frame's inliers (14-32 inliers, 0.13-0.45 m
  // off), the relocalization of the next frame 140-480, while consecutive right solves kept
  // 52 % and more. Half is a frame seeing fewer than half the landmarks its predecessor did,
  // which the overlap of consecutive frames does not explain; a check that was not needed costs
  // one relocalization and changes nothing (the tracking pose keeps more inliers). Needs
  // relocalize_on_failure; 0 turns it off.
  double verify_below_inlier_share = 0.5;
  // GNSS (AddPositionFix): the receiver's horizontal error per axis, 1 sigma. The simulator's
  // receiver (sim::GnssOptions) is off by 1.5 m slowly and 0.5 m per fix: 1.6 m together.
  double gnss_sigma_m = 1.6;
  // A pose farther from the latest fix than this many sigma, plus the distance the wheel odometry
  // says the vehicle moved between the fix and the frame, is refused ("gnss-disagrees"): the
  // distance of a right pose to a fix is Rayleigh-distributed, so 5 sigma (8 m) refuses one with
  // probability exp(-25 / 2) = 4e-6 per frame, while a pose on a sibling facade or a parallel
  // street tens of metres off is refused. It catches gross errors only; the 0.5 m that makes a
  // localization false is the pose solver's to catch. Checked only where the odometry covers
  // both stamps. 0 turns the check off.
  double gnss_gate_sigmas = 5.0;
  // A fix older than this (the receiver is in an outage) neither centres a search nor checks a pose.
  double gnss_max_age_s = 1.0;
  // Ask for every candidate too and solve the iteration with Omega(f_0, 1.0) on the same prior,
  // for r_obs (doubles the cost and the downlink; evaluation only).
  bool compute_reference = false;

  bool Check(std::string* why) const;
};

// An inlier of the solve: which keypoint of which camera matched which landmark.
struct KeypointObservation {
  map::LandmarkId landmark;
  uint32_t camera = 0;
  uint32_t keypoint = 0;
};

struct IterationResult {
  int64_t stamp_ns = 0;
  uint64_t frame_index = 0;
  uint64_t request_id = 0;  // the first request of the iteration
  map::MapVersion map_version = 0;  // of the selection it was solved against
  bool localized = false;
  std::string status;  // PoseStatusName, or why nothing was solved
  geometry::Rigid3d prior_map_from_body;
  geometry::Rigid3d map_from_body;  // the refined pose when localized, else the prior
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Zero();  // PoseSolverSummary::covariance
  size_t candidates = 0;
  size_t selected = 0;
  size_t matches = 0;
  size_t inliers = 0;  // |O_k|
  std::vector<map::LandmarkId> observed;  // O_k, sorted, once each
  std::vector<KeypointObservation> keypoint_observations;  // the inliers themselves
  bool relocalization = false;  // solved by a relocalization (no ranking; selected = all sent)
  // The tracking solve was weak (verify_below_inlier_share) and a relocalization checked it;
  // relocalization says which pose won.
  bool verified = false;
  std::optional<size_t> reference_inliers;  // |O_k| under Omega(f_0, 1.0), when computed
  std::optional<double> r_sel;
  std::optional<double> r_obs;
  double seconds = 0.0;  // matching and solving, measured
};

// What Continue did: either the iteration is over (result), or it needs another answer (request).
struct TrackerStep {
  std::optional<SelectionRequest> request;
  std::optional<IterationResult> result;
};

class PoseTracker {
 public:
  // Throws InputError when the options do not Check or the rig is empty.
  PoseTracker(const geometry::CameraRig& rig, const PoseTrackerOptions& options);

  // Wheel odometry as it arrives (in time order; see OdometryIntegrator::Add for what it refuses).
  void AddOdometry(const msg::WheelOdometry& increment);
  // The pose of the vehicle before its first frame (a surveyed start): that frame is tracked from
  // it. Throws InputError for a non-finite pose.
  void SetInitialPose(const geometry::Rigid3d& map_from_body);
  // A GNSS position fix in the map frame, as it arrives. While the tracker has no pose (the start,
  // after Reset, or after a failed relocalization) and the fix is fresh, an iteration is a
  // relocalization around it; every solved pose is checked against it (gnss_gate_sigmas). Throws
  // InputError for a non-finite position.
  void AddPositionFix(int64_t stamp_ns, const Eigen::Vector3d& position_in_map);

  // Starts the iteration of `frame`. Throws InputError when an iteration is already open, the
  // frame's camera indices are outside the rig, or its stamp does not follow the previous frame's.
  SelectionRequest Begin(const msg::FeatureFrame& frame);
  // Continues the open iteration with the answer to its last request. Throws InputError when no
  // iteration is open, the answer is for another request, or its landmarks are malformed or have
  // descriptors of another size than the frame's; the iteration stays open then.
  TrackerStep Continue(const Selection& answer);
  // Ends the open iteration without a pose (the selector did not answer in time): the vehicle
  // dead-reckons, and the iteration counts as lost. Throws InputError when none is open.
  IterationResult Abandon(const std::string& why);

  // A new sortie: forgets the pose, the odometry, the lost count and the pending feedback (the
  // iteration must not be open: InputError); request ids go on increasing, since the selector
  // names a vehicle's requests by them.
  void Reset();

  // Begin, then Continue with `select`'s answers until the iteration is over.
  template <typename SelectFn>
  IterationResult Run(const msg::FeatureFrame& frame, SelectFn&& select) {
    SelectionRequest request = Begin(frame);
    for (;;) {
      TrackerStep step = Continue(select(request));
      if (step.result) return std::move(*step.result);
      request = std::move(*step.request);
    }
  }

  bool iteration_open() const { return open_.has_value(); }
  // Whether a GNSS fix no older than gnss_max_age_s at `stamp_ns` is held.
  bool HasFreshFix(int64_t stamp_ns) const;
  // The request the open iteration waits for an answer to (0 when none is open).
  uint64_t open_request_id() const { return open_ ? open_->request.request_id : 0; }
  // The stamp of the last frame begun; nullopt before the first (and after Reset).
  const std::optional<int64_t>& last_stamp_ns() const { return last_ns_; }
  // The last pose (refined, or dead-reckoned while lost); nullopt before the first fix.
  const std::optional<geometry::Rigid3d>& last_pose() const { return last_; }
  uint32_t lost_in_a_row() const { return lost_in_a_row_; }
  const PoseTrackerOptions& options() const { return options_; }

 private:
  struct Solved {
    std::vector<map::LandmarkId> observed;
    std::vector<KeypointObservation> keypoints;
    size_t matches = 0;
    PoseSolverSummary summary;
  };
  // The open iteration.
  struct Open {
    msg::FeatureFrame frame;
    std::optional<geometry::Rigid3d> prior;
    // Without a prior, where a relocalization searches (a fresh GNSS fix); else the whole map.
    std::optional<Eigen::Vector3d> search_centre;
    SelectionRequest request;  // the last one sent
    IterationResult result;    // what is known so far
    bool tracked = false;      // the kTrack attempt was made
  };

  void CheckFrame(const msg::FeatureFrame& frame) const;
  void CheckAnswer(const Selection& answer) const;
  SelectionRequest MakeRequest(RequestPurpose purpose);
  Solved MatchAndSolve(const msg::FeatureFrame& frame, const geometry::Rigid3d& prior, const LandmarkSet& set,
                       double radius_px) const;
  Solved Track(const msg::FeatureFrame& frame, const geometry::Rigid3d& prior, const LandmarkSet& set) const;
  Solved Relocalize(const msg::FeatureFrame& frame, const LandmarkSet& set) const;
  IterationResult Finish();
  static void Refuse(const std::string& why, Solved* solved, std::string* status);
  // Why the latest GNSS fix refuses `map_from_body` at `stamp_ns`; empty when it does not (or
  // there is no fresh fix, or no odometry between the two stamps).
  std::string GnssDisagreement(const geometry::Rigid3d& map_from_body, int64_t stamp_ns) const;
  // Drops the odometry before the previous frame and the latest fix (what is still asked for).
  void DropOldOdometry();

  geometry::CameraRig rig_;
  PoseTrackerOptions options_;
  PoseSolver solver_;
  PoseSolver relocalization_solver_;
  OdometryIntegrator odometry_;
  ConstantVelocityModel constant_velocity_;
  std::optional<geometry::Rigid3d> last_;  // pose of the previous iteration (refined or dead-reckoned)
  std::optional<int64_t> last_ns_;
  struct Fix {
    int64_t stamp_ns = 0;
    Eigen::Vector3d position;
  };
  std::optional<Fix> fix_;  // the latest GNSS fix
  uint32_t lost_in_a_row_ = 0;
  size_t last_inliers_ = 0;  // of the last localized tracking solve (0: none since Reset)
  uint64_t next_request_id_ = 1;
  bool began_ = false;  // a request was sent since construction or Reset
  // O_k of the last kTrack selection, not yet sent.
  uint64_t feedback_request_id_ = 0;
  map::MapVersion feedback_map_version_ = 0;
  std::vector<map::LandmarkId> feedback_;
  std::optional<Open> open_;
};

}  // namespace perennial::localization
