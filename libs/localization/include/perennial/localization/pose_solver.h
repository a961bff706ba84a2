#pragma once
// Absolute pose of a multi-camera rig from 2D-3D correspondences: the pose solver of the
// localization loop (METHOD.md, steps 4 and 5).
//
//   1. Initialization: OpenGV's non-central absolute pose (GP3P, Kneip et al. 2013, all cameras
//      of the rig at once) inside OpenGV's RANSAC. A prior map_from_body, when given, competes
//      with the best RANSAC hypothesis on the same inlier count.
//   2. Refinement: Levenberg-Marquardt on the six pose unknowns (pose_refinement.h), vision-only,
//      reprojection residuals in pixels with a robust loss.
//   3. Re-classification: inliers are the correspondences whose reprojection error after the
//      refinement is at most `inlier_threshold_px`; while that set changes, refine again.
//   4. Observability check: the pose covariance from the inliers' Jacobians (keypoint noise
//      `keypoint_sigma_px`) must bound position and rotation; otherwise the geometry is degenerate.
//
// Expected outcomes (too few correspondences, no consensus, degenerate geometry) come back in the
// Summary with success() false and a reason; only malformed input throws.
#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "perennial/geometry/camera_rig.h"
#include "perennial/geometry/rigid3d.h"
#include "perennial/localization/pose_refinement.h"
#include "perennial/map/types.h"

namespace perennial::localization {

// A localized frame farther than this from the truth is a false localization: ten times the
// decimetre a lane-level map user could tolerate, and far beyond the centimetres a right solve
// has on every sequence here (so it counts wrong poses, not noisy ones). The solver's
// observability bound below is derived from it.
inline constexpr double kFalseLocalizationM = 0.5;

// One keypoint of a camera of the rig matched to a map landmark.
struct PoseCorrespondence {
  uint32_t camera_index = 0;  // into the CameraRig
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();
  Eigen::Vector3d point_in_map = Eigen::Vector3d::Zero();
  // Carried through for the caller (the inliers become O_k); the solver does not read it.
  map::LandmarkId landmark;
};

struct PoseSolverOptions {
  // RANSAC inlier threshold on the reprojection error, converted to OpenGV's angular score with
  // RansacAngularThreshold() below. Generous against the refined threshold: a 4-point hypothesis
  // from noisy points is itself off by a few pixels.
  double ransac_threshold_px = 4.0;
  double ransac_confidence = 0.999;
  int ransac_max_iterations = 1000;
  // OpenGV's RANSAC draws from std::mt19937; it is seeded with this value on every Solve, so a
  // solve is a deterministic function of its input.
  uint32_t random_seed = 1;

  // Inlier threshold after the refinement, in pixels: 3 px is 6 sigma of the 0.5 px keypoint
  // noise of the simulator and 3 sigma of 1 px real detections.
  double inlier_threshold_px = 3.0;
  // Fewer inliers than this is a failure. GP3P needs 4 points; a few more make the consensus and
  // the covariance meaningful.
  int min_inliers = 10;

  bool refine = true;
  // RobustLoss (pose_refinement.h). 1.5 px is about 1.345 sigma (Huber's 95 %-efficiency constant) of 1 px keypoint noise, so
  // inliers are treated almost as in least squares and near-threshold ones lose their pull.
  RobustLoss loss = RobustLoss::kHuber;
  double loss_scale_px = 1.5;
  int max_refinement_iterations = 25;  // Levenberg-Marquardt steps per round
  int max_refinement_rounds = 3;       // refine / re-classify rounds while the inlier set changes

  // Observability: the 1-sigma position (map frame, largest axis) and rotation (largest axis)
  // uncertainties of the refined pose must not exceed the bounds below. The covariance assumes
  // this keypoint noise, or the noise the inliers show when it is larger (the a-posteriori
  // variance factor, PoseSolverSummary::variance_factor): residuals inflated by a map or a rig
  // that differs from the truth widen it.
  double keypoint_sigma_px = 1.0;
  // A pose reported as localized must be within kFalseLocalizationM of the truth: its 3-sigma
  // position bound must be. A usable fix has centimetres; the main job's night frame 0 that
  // ended 0.66 m off with 11 inliers had 0.29 m at 1 px (0.37 m with its own residuals), and
  // passed the former 0.5 m bound.
  double max_position_sigma_m = kFalseLocalizationM / 3.0;
  // 2 degrees: far beyond what a usable fix has (hundredths of a degree), far below what a pose
  // constrained only by distant or collinear points has.
  double max_rotation_sigma_rad = 0.035;
  // A second hypothesis: a refined pose more than kFalseLocalizationM from the prior is
  // ambiguous (reported kDegenerate) when the prior itself keeps at least this share of the
  // refined pose's inlier count within inlier_threshold_px. A wrong prior (a constant-velocity
  // guess while the car accelerates, a GNSS fix metres off) keeps few of the matches that agree
  // with the true pose; a right one that lost to a consistent wrong pose keeps many: the City's
  // 17:50 sortie (seed 3, held out) tracked its first frame from the exact fix to a pose 0.53 m
  // off with 24 inliers, which the covariance bound passed. 0 turns the check off.
  double ambiguous_prior_share = 0.5;

  // False, with the reason in `why`, when a threshold, scale or count is not positive or not
  // finite, the confidence is not in (0, 1), or the inlier threshold exceeds the RANSAC one.
  bool Check(std::string* why) const;
};

enum class PoseStatus : uint8_t {
  kSuccess,
  kTooFewCorrespondences,  // fewer usable correspondences than min_inliers (or 4)
  kRansacFailed,           // no hypothesis (nor the prior) reached min_inliers
  kTooFewInliers,          // the refined pose keeps fewer than min_inliers
  kRefinementFailed,       // the refinement found no finite pose
  kDegenerate,             // the inliers do not constrain the pose (the sigma bounds), or the prior
                           // far from it is about as well supported (ambiguous_prior_share)
};

// "success", "too-few-correspondences", "ransac-failed", "too-few-inliers", "refinement-failed",
// "degenerate".
std::string_view PoseStatusName(PoseStatus status);

struct PoseSolverSummary {
  PoseStatus status = PoseStatus::kTooFewCorrespondences;
  // Human-readable: what failed and the numbers behind it; on success a one-line digest.
  std::string reason;
  bool success() const { return status == PoseStatus::kSuccess; }

  // The estimate; on failure the best one reached (the RANSAC or prior hypothesis, or identity
  // when there was none), for diagnostics only.
  geometry::Rigid3d map_from_body;
  // Parallel to the input correspondences; and the indices of the true entries, ascending. On
  // failure those of the final estimate for kTooFewInliers and kDegenerate, otherwise none.
  std::vector<bool> inlier_mask;
  std::vector<uint32_t> inliers;

  int num_usable = 0;         // correspondences whose pixel could be unprojected
  int ransac_iterations = 0;  // hypotheses OpenGV evaluated
  int ransac_inliers = 0;     // inliers of the initialization under the angular threshold
  bool initialized_from_prior = false;
  // Correspondences within inlier_threshold_px at the prior (-1 without a prior): the support of
  // the second hypothesis (ambiguous_prior_share).
  int prior_support = -1;
  int refinement_rounds = 0;
  int refinement_iterations = 0;  // Levenberg-Marquardt steps over all rounds
  // The final cost of the last round: 1/2 sum of the robust loss of the squared pixel
  // residuals of that round's inliers (px^2).
  double final_cost = 0.0;
  // Root mean square of the inliers' reprojection error norm (px) at the final pose.
  double inlier_rms_px = 0.0;
  // The a-posteriori variance factor: the inliers' residual variance per coordinate,
  // sum |r|^2 / (2 n - 6), over keypoint_sigma_px^2, and at least 1 (inliers that fit better
  // than the assumed noise do not shrink the covariance). Set with the covariance.
  double variance_factor = 1.0;
  // Covariance of the pose from the inliers' Jacobians at keypoint_sigma_px, times variance_factor, over
  // (w, dc): map_from_body = (R exp([w]x), c + dc), i.e. the rotation perturbed on the body side
  // (radians) and the position in the map frame (metres). All infinite when the information
  // matrix is singular. The sigmas are the square roots of the largest eigenvalues of its two
  // diagonal 3x3 blocks. Set for success, kTooFewInliers excepted.
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Zero();
  double position_sigma_m = 0.0;
  double rotation_sigma_rad = 0.0;

  // Wall time of the two stages: unprojection, RANSAC and the prior's scoring; then the refinement, the
  // re-classification and the covariance.
  double ransac_seconds = 0.0;
  double refinement_seconds = 0.0;
};

// Largest angle (radians) between the rays of two pixels one pixel apart, over a grid across
// the image of every camera of `rig` (steps along x and y). For the pinhole model it is 1/f at
// the principal point; fish-eye pixels subtend the most near the centre as well when the
// distortion is mild. Throws InputError for an empty rig.
double MaxRadiansPerPixel(const geometry::CameraRig& rig);

// OpenGV scores a correspondence by 1 - cos(angle between the observed bearing and the bearing
// of the reprojected point). A reprojection error of e pixels is an angle of at most
// e * MaxRadiansPerPixel(rig), so the threshold 1 - cos(e * MaxRadiansPerPixel(rig)) keeps every
// correspondence within e pixels; where pixels subtend less (off-axis in a pinhole image) it also
// keeps some a little beyond e, which the pixel re-classification after the refinement removes.
double RansacAngularThreshold(double pixels, const geometry::CameraRig& rig);

class PoseSolver {
 public:
  // Copies the rig. Throws InputError for an empty rig or options failing Check().
  PoseSolver(const geometry::CameraRig& rig, const PoseSolverOptions& options = {});

  // Solves map_from_body. Throws InputError when a correspondence has a camera index outside the
  // rig or a non-finite pixel or point, or when the prior is not finite; every other outcome is
  // reported in the summary.
  PoseSolverSummary Solve(std::span<const PoseCorrespondence> correspondences,
                          const std::optional<geometry::Rigid3d>& prior_map_from_body = {}) const;

  const geometry::CameraRig& rig() const { return rig_; }
  const PoseSolverOptions& options() const { return options_; }
  double ransac_angular_threshold() const { return ransac_angular_threshold_; }

 private:
  geometry::CameraRig rig_;
  PoseSolverOptions options_;
  double ransac_angular_threshold_ = 0.0;
};

}  // namespace perennial::localization
