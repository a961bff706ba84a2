#include "perennial/localization/pose_solver.h"
#include "perennial/sim/simulator.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <vector>

#include "perennial/common/error.h"

namespace perennial::localization {
namespace {

using geometry::Camera;
using geometry::CameraRig;
using geometry::Rigid3d;

constexpr double kDeg = std::numbers::pi / 180.0;

// The simulator's rig (libs/sim, default camera options): four Kannala-Brandt fish-eyes, 640 x 400,
// f = 190 px, looking forward, left, back and right, pitched down by 15-25 degrees.
CameraRig FisheyeRig() { return sim::MakeRig(sim::CameraOptions{}); }

// One forward-looking EuRoC-like pinhole camera, offset from the body origin.
CameraRig PinholeRig() {
  CameraRig rig;
  const Eigen::Quaterniond body_from_camera_rotation(
      Eigen::AngleAxisd(-0.5 * std::numbers::pi, Eigen::Vector3d::UnitZ()) *
      Eigen::AngleAxisd(-0.5 * std::numbers::pi, Eigen::Vector3d::UnitX()));
  rig.Add("cam0", Camera::Pinhole(752, 480, 458.0, 457.0, 367.0, 248.0),
          Rigid3d(body_from_camera_rotation, Eigen::Vector3d(0.1, -0.05, 0.02)));
  return rig;
}

struct Scene {
  Rigid3d map_from_body;
  std::vector<PoseCorrespondence> correspondences;
  std::vector<bool> is_outlier;
};

// `count` correspondences of landmarks 3-40 m around a vehicle at a random map pose, each seen
// by one camera, with Gaussian pixel noise; a fraction of them get the map point of another,
// random landmark instead (a wrong match).
Scene MakeScene(const CameraRig& rig, int count, double noise_px, double outlier_fraction,
                uint32_t seed, double min_range = 3.0, double max_range = 40.0) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  std::normal_distribution<double> noise(0.0, noise_px);
  Scene scene;
  const Eigen::Quaterniond rotation =
      Eigen::AngleAxisd(std::numbers::pi * uniform(rng), Eigen::Vector3d::UnitZ()) *
      Eigen::AngleAxisd(3.0 * kDeg * uniform(rng), Eigen::Vector3d::UnitY()) *
      Eigen::AngleAxisd(3.0 * kDeg * uniform(rng), Eigen::Vector3d::UnitX());
  scene.map_from_body = Rigid3d(
      rotation, Eigen::Vector3d(300.0 * uniform(rng), 300.0 * uniform(rng), 2.0 * uniform(rng)));
  auto random_point_in_body = [&]() {
    const double range = min_range + (max_range - min_range) * 0.5 * (1.0 + uniform(rng));
    const double azimuth = std::numbers::pi * uniform(rng);
    return Eigen::Vector3d(range * std::cos(azimuth), range * std::sin(azimuth),
                           4.0 + 5.0 * uniform(rng));
  };
  const int num_outliers = static_cast<int>(std::lround(outlier_fraction * count));
  while (static_cast<int>(scene.correspondences.size()) < count) {
    const Eigen::Vector3d point_in_body = random_point_in_body();
    for (uint32_t c = 0; c < rig.size(); ++c) {
      const geometry::Projection projection =
          rig.at(c).camera.Project(rig.at(c).body_from_camera.Inverse() * point_in_body);
      if (!projection.valid()) continue;
      PoseCorrespondence correspondence;
      correspondence.camera_index = c;
      correspondence.pixel = projection.pixel + Eigen::Vector2d(noise(rng), noise(rng));
      correspondence.point_in_map = scene.map_from_body * point_in_body;
      correspondence.landmark = map::LandmarkId(static_cast<int64_t>(scene.correspondences.size()));
      const bool outlier = static_cast<int>(scene.correspondences.size()) < num_outliers;
      if (outlier) correspondence.point_in_map = scene.map_from_body * random_point_in_body();
      scene.correspondences.push_back(correspondence);
      scene.is_outlier.push_back(outlier);
      break;
    }
  }
  return scene;
}

double PositionError(const Rigid3d& a, const Rigid3d& b) {
  return (a.translation - b.translation).norm();
}

double RotationError(const Rigid3d& a, const Rigid3d& b) {
  return geometry::RotationAngleBetween(a.rotation, b.rotation);
}

// Squared Mahalanobis distance of the estimate's error under the summary's covariance (6 dof).
double NormalizedSquaredError(const PoseSolverSummary& summary, const Rigid3d& truth) {
  const Eigen::AngleAxisd body_rotation_error(truth.rotation.conjugate() *
                                              summary.map_from_body.rotation);
  Eigen::Matrix<double, 6, 1> error;
  error.head<3>() = body_rotation_error.angle() * body_rotation_error.axis();
  error.tail<3>() = summary.map_from_body.translation - truth.translation;
  return error.dot(summary.covariance.ldlt().solve(error));
}

// Reprojection error (px) of a correspondence at a pose; infinite when it does not project.
double ReprojectionError(const CameraRig& rig, const PoseCorrespondence& c,
                         const Rigid3d& map_from_body) {
  const geometry::RigCamera& camera = rig.at(c.camera_index);
  const geometry::Projection projection =
      camera.camera.Project((map_from_body * camera.body_from_camera).Inverse() * c.point_in_map);
  return projection.valid() ? (projection.pixel - c.pixel).norm()
                            : std::numeric_limits<double>::infinity();
}

TEST(PoseSolverTest, AngularThresholdKeepsEveryCorrespondenceWithinThePixelThreshold) {
  for (const CameraRig& rig : {FisheyeRig(), PinholeRig()}) {
    constexpr double kPixels = 4.0;
    const double max_angle = std::acos(1.0 - RansacAngularThreshold(kPixels, rig));
    EXPECT_NEAR(max_angle, kPixels * MaxRadiansPerPixel(rig), 1e-12);
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> uniform(0.0, 1.0);
    for (int trial = 0; trial < 2000; ++trial) {
      const geometry::RigCamera& camera = rig.at(trial % rig.size());
      const Eigen::Vector2d pixel(uniform(rng) * (camera.camera.width() - 1),
                                  uniform(rng) * (camera.camera.height() - 1));
      const double direction = 2.0 * std::numbers::pi * uniform(rng);
      const Eigen::Vector2d moved =
          pixel + kPixels * Eigen::Vector2d(std::cos(direction), std::sin(direction));
      const auto a = camera.camera.Unproject(pixel);
      const auto b = camera.camera.Unproject(moved);
      ASSERT_TRUE(a && b);
      // Where the maximum lies between the samples of MaxRadiansPerPixel (off-centre in a
      // fish-eye), the grid misses it by a second-order amount of the smooth angle per pixel.
      EXPECT_LE(std::atan2(a->cross(*b).norm(), a->dot(*b)), max_angle * (1.0 + 1e-3));
    }
  }
  // A pinhole's pixel subtends the most at the principal point: atan(1 / f) with the smaller
  // focal length, 1 / f up to 1 / (3 f^2) = 1.6e-6 relative.
  EXPECT_NEAR(MaxRadiansPerPixel(PinholeRig()), 1.0 / 457.0, 1e-5 / 457.0);
  EXPECT_THROW(MaxRadiansPerPixel(CameraRig()), InputError);
}

// Without noise, the refinement converges to round-off: GP3P's solution is exact to about 1e-8
// and Gauss-Newton squares the error per step, so the remaining error is that of the
// bearings (Unproject's 1e-12 on the normalized plane, times ranges of up to 40 m, 4e-11 m)
// plus the convergence tolerances (1e-12 relative on parameters ~300 m: 3e-10 m). 1e-8 m,
// 1e-9 rad and 1e-6 px bound these with margin.
TEST(PoseSolverTest, RecoversThePoseExactlyWithoutNoise) {
  for (const CameraRig& rig : {FisheyeRig(), PinholeRig()}) {
    for (uint32_t seed = 1; seed <= 5; ++seed) {
      const Scene scene = MakeScene(rig, 300, 0.0, 0.0, seed);
      const PoseSolver solver(rig);
      const PoseSolverSummary summary = solver.Solve(scene.correspondences);
      ASSERT_TRUE(summary.success()) << summary.reason;
      EXPECT_EQ(summary.inliers.size(), scene.correspondences.size());
      EXPECT_LT(PositionError(summary.map_from_body, scene.map_from_body), 1e-8);
      EXPECT_LT(RotationError(summary.map_from_body, scene.map_from_body), 1e-9);
      EXPECT_LT(summary.inlier_rms_px, 1e-6);
      EXPECT_LT(summary.final_cost, 1e-12);
      EXPECT_FALSE(summary.initialized_from_prior);
      EXPECT_GE(summary.ransac_iterations, 1);
    }
  }
}

// With Gaussian pixel noise the estimate should be as good as the noise allows, no better and
// no worse: the squared Mahalanobis error under the reported covariance (computed with the true
// noise level) is chi-square with 6 degrees of freedom, mean 6. Over 20 scenes its mean has a
// standard deviation of sqrt(12 / 20) = 0.77; [3, 10] is beyond 3.9 of them on both sides.
// The RMS of the 2D error norm is sigma * sqrt(2 (1 - 3 / N)): within 10 % for N = 400
// (its standard error is about 2.5 %).
TEST(PoseSolverTest, AccuracyIsConsistentWithThePixelNoise) {
  constexpr double kNoisePx = 0.5;
  for (const CameraRig& rig : {FisheyeRig(), PinholeRig()}) {
    PoseSolverOptions options;
    options.keypoint_sigma_px = kNoisePx;
    const PoseSolver solver(rig, options);
    double sum_normalized = 0.0;
    constexpr int kScenes = 20;
    for (uint32_t seed = 1; seed <= kScenes; ++seed) {
      const Scene scene = MakeScene(rig, 400, kNoisePx, 0.0, 100 + seed);
      const PoseSolverSummary summary = solver.Solve(scene.correspondences);
      ASSERT_TRUE(summary.success()) << summary.reason;
      // 3 px is 6 sigma: a 2D Gaussian exceeds it with probability exp(-18).
      EXPECT_EQ(summary.inliers.size(), scene.correspondences.size());
      EXPECT_NEAR(summary.inlier_rms_px, kNoisePx * std::sqrt(2.0),
                  0.1 * kNoisePx * std::sqrt(2.0));
      sum_normalized += NormalizedSquaredError(summary, scene.map_from_body);
    }
    EXPECT_GT(sum_normalized / kScenes, 3.0);
    EXPECT_LT(sum_normalized / kScenes, 10.0);
  }
}

// Half the matches wrong: RANSAC (p = 0.999, sample of 4, inlier ratio 0.5: 108 iterations)
// must find the consensus, and the result must be as accurate as without outliers.
TEST(PoseSolverTest, RejectsFiftyPercentOutliers) {
  constexpr double kNoisePx = 0.5;
  for (const CameraRig& rig : {FisheyeRig(), PinholeRig()}) {
    PoseSolverOptions options;
    options.keypoint_sigma_px = kNoisePx;
    const PoseSolver solver(rig, options);
    for (uint32_t seed = 1; seed <= 5; ++seed) {
      const Scene scene = MakeScene(rig, 400, kNoisePx, 0.5, 200 + seed);
      const PoseSolverSummary summary = solver.Solve(scene.correspondences);
      ASSERT_TRUE(summary.success()) << summary.reason;
      int kept_inliers = 0, accepted_outliers = 0, outliers_fitting_truth = 0;
      for (size_t i = 0; i < scene.correspondences.size(); ++i) {
        if (!scene.is_outlier[i]) {
          kept_inliers += summary.inlier_mask[i];
          continue;
        }
        accepted_outliers += summary.inlier_mask[i];
        // A wrong map point that happens to project near its pixel is indistinguishable from
        // a right one; such chance fits (within twice the threshold under the true pose) are
        // the only outliers that may be accepted.
        outliers_fitting_truth +=
            ReprojectionError(rig, scene.correspondences[i], scene.map_from_body) <=
            2.0 * options.inlier_threshold_px;
      }
      EXPECT_EQ(kept_inliers, 200);
      EXPECT_LE(accepted_outliers, outliers_fitting_truth);
      // Chi-square with 6 dof exceeds 22.5 with probability 1e-3.
      EXPECT_LT(NormalizedSquaredError(summary, scene.map_from_body), 22.5);
    }
  }
}

TEST(PoseSolverTest, ReportsTooFewCorrespondences) {
  const CameraRig rig = FisheyeRig();
  const Scene scene = MakeScene(rig, 40, 0.0, 0.0, 3);
  const PoseSolver solver(rig);
  const std::vector<PoseCorrespondence> few(scene.correspondences.begin(),
                                            scene.correspondences.begin() + 3);
  const PoseSolverSummary summary = solver.Solve(few);
  EXPECT_FALSE(summary.success());
  EXPECT_EQ(summary.status, PoseStatus::kTooFewCorrespondences);
  EXPECT_NE(summary.reason.find("3 usable"), std::string::npos) << summary.reason;
  EXPECT_EQ(summary.inlier_mask, std::vector<bool>(3, false));
  EXPECT_EQ(solver.Solve({}).status, PoseStatus::kTooFewCorrespondences);

  // Enough correspondences, but too few that Unproject can turn into a ray: pixels far outside
  // the fish-eye's one-to-one range are skipped rather than fed to RANSAC.
  std::vector<PoseCorrespondence> unusable = scene.correspondences;
  for (size_t i = 5; i < unusable.size(); ++i) unusable[i].pixel = Eigen::Vector2d(1e5, 1e5);
  const PoseSolverSummary unusable_summary = solver.Solve(unusable);
  EXPECT_EQ(unusable_summary.status, PoseStatus::kTooFewCorrespondences);
  EXPECT_EQ(unusable_summary.num_usable, 5);
}

TEST(PoseSolverTest, ReportsRansacFailureWhenNothingIsConsistent) {
  const CameraRig rig = FisheyeRig();
  const Scene scene = MakeScene(rig, 200, 0.5, 1.0, 4);
  const PoseSolverSummary summary = PoseSolver(rig).Solve(scene.correspondences);
  EXPECT_FALSE(summary.success());
  EXPECT_TRUE(summary.status == PoseStatus::kRansacFailed ||
              summary.status == PoseStatus::kTooFewInliers)
      << PoseStatusName(summary.status) << ": " << summary.reason;
  EXPECT_FALSE(summary.reason.empty());
}

// Landmarks 50-100 km away fix the orientation but hardly the position: with 1 px noise the
// position is known to tens of metres only, which the observability bound reports as degenerate.
TEST(PoseSolverTest, ReportsDegenerateGeometry) {
  const CameraRig rig = FisheyeRig();
  const Scene scene = MakeScene(rig, 300, 0.0, 0.0, 5, 5e4, 1e5);
  const PoseSolverSummary summary = PoseSolver(rig).Solve(scene.correspondences);
  EXPECT_FALSE(summary.success());
  EXPECT_EQ(summary.status, PoseStatus::kDegenerate) << summary.reason;
  EXPECT_GT(summary.position_sigma_m, PoseSolverOptions().max_position_sigma_m);
  EXPECT_LT(summary.rotation_sigma_rad, PoseSolverOptions().max_rotation_sigma_rad);
}

// A RANSAC allowed two hypotheses cannot find 4 inliers among 85 % outliers (probability
// 2 * 0.15^4 = 1e-3); a prior 5 cm and 0.2 degrees off (about 1 px) gives the refinement its
// start instead.
TEST(PoseSolverTest, ThePriorCompetesWithRansac) {
  const CameraRig rig = FisheyeRig();
  const Scene scene = MakeScene(rig, 400, 0.5, 0.85, 6);
  PoseSolverOptions options;
  options.ransac_max_iterations = 1;
  options.keypoint_sigma_px = 0.5;
  const PoseSolver solver(rig, options);
  EXPECT_EQ(solver.Solve(scene.correspondences).status, PoseStatus::kRansacFailed);

  const Rigid3d prior =
      scene.map_from_body * Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(
                                        0.2 * kDeg, Eigen::Vector3d(1, 2, 3).normalized())),
                                    Eigen::Vector3d(0.03, -0.04, 0.0));
  const PoseSolverSummary summary = solver.Solve(scene.correspondences, prior);
  ASSERT_TRUE(summary.success()) << summary.reason;
  EXPECT_TRUE(summary.initialized_from_prior);
  EXPECT_LT(NormalizedSquaredError(summary, scene.map_from_body), 22.5);

  // With the full RANSAC budget, the prior loses against a hypothesis with more inliers only
  // when it is worse; far off, it is ignored.
  const PoseSolver full(rig, PoseSolverOptions{.keypoint_sigma_px = 0.5});
  const Rigid3d far_prior =
      scene.map_from_body * Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(5.0, 0.0, 0.0));
  const PoseSolverSummary far_summary = full.Solve(scene.correspondences, far_prior);
  ASSERT_TRUE(far_summary.success()) << far_summary.reason;
  EXPECT_FALSE(far_summary.initialized_from_prior);
  EXPECT_LT(NormalizedSquaredError(far_summary, scene.map_from_body), 22.5);
}

// Two consistent sets of matches: `right` at the prior, `wrong` at a pose 0.8 m away (repeated
// structure matched to the wrong instances, or landmarks of a misplaced session). The larger
// wrong set wins RANSAC; when the prior keeps at least half as many matches as the refined pose,
// the pose is ambiguous and refused; when it keeps fewer, the refined pose stands.
TEST(PoseSolverTest, APoseFarFromAPriorThatIsAboutAsWellSupportedIsAmbiguous) {
  const CameraRig rig = FisheyeRig();
  const Scene right = MakeScene(rig, 60, 0.5, 0.0, 11);
  const Scene other = MakeScene(rig, 100, 0.5, 0.0, 12);
  const Rigid3d wrong_pose = right.map_from_body * Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.8, 0.0, 0.0));
  auto combined = [&](int num_right) {
    std::vector<PoseCorrespondence> c(right.correspondences.begin(), right.correspondences.begin() + num_right);
    for (PoseCorrespondence w : other.correspondences) {
      w.point_in_map = wrong_pose * (other.map_from_body.Inverse() * w.point_in_map);
      c.push_back(w);
    }
    return c;
  };
  PoseSolverOptions options;
  options.keypoint_sigma_px = 0.5;
  const PoseSolver solver(rig, options);
  const PoseSolverSummary ambiguous = solver.Solve(combined(60), right.map_from_body);
  EXPECT_EQ(ambiguous.status, PoseStatus::kDegenerate) << ambiguous.reason;
  EXPECT_NE(ambiguous.reason.find("ambiguous"), std::string::npos) << ambiguous.reason;
  EXPECT_GE(ambiguous.prior_support, 60);
  EXPECT_LT(PositionError(ambiguous.map_from_body, wrong_pose), 0.05);  // the wrong set won

  const PoseSolverSummary clear = solver.Solve(combined(30), right.map_from_body);
  ASSERT_TRUE(clear.success()) << clear.reason;
  EXPECT_LT(PositionError(clear.map_from_body, wrong_pose), 0.05);
  // The prior also explains some of the wrong set (distant points move little over 0.8 m), but
  // fewer than half of the refined pose's inliers.
  EXPECT_LT(clear.prior_support, PoseSolverOptions().ambiguous_prior_share * static_cast<double>(clear.inliers.size()));

  options.ambiguous_prior_share = 0.0;  // off
  EXPECT_TRUE(PoseSolver(rig, options).Solve(combined(60), right.map_from_body).success());
  // Without a prior there is no second hypothesis to compare with.
  const PoseSolverSummary no_prior = solver.Solve(combined(60));
  EXPECT_TRUE(no_prior.success()) << no_prior.reason;
  EXPECT_EQ(no_prior.prior_support, -1);
}

TEST(PoseSolverTest, IsDeterministicForAGivenSeed) {
  const CameraRig rig = FisheyeRig();
  const Scene scene = MakeScene(rig, 300, 0.5, 0.4, 8);
  const PoseSolver solver(rig);
  const PoseSolverSummary a = solver.Solve(scene.correspondences);
  const PoseSolverSummary b = solver.Solve(scene.correspondences);
  ASSERT_TRUE(a.success() && b.success());
  EXPECT_EQ(a.ransac_iterations, b.ransac_iterations);
  EXPECT_EQ(a.inliers, b.inliers);
  EXPECT_EQ(a.map_from_body.translation, b.map_from_body.translation);
  EXPECT_EQ(a.map_from_body.rotation.coeffs(), b.map_from_body.rotation.coeffs());
}

TEST(PoseSolverTest, RejectsMalformedInput) {
  const CameraRig rig = FisheyeRig();
  const Scene scene = MakeScene(rig, 50, 0.0, 0.0, 9);
  const PoseSolver solver(rig);
  std::vector<PoseCorrespondence> bad = scene.correspondences;
  bad[7].pixel.x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(solver.Solve(bad), InputError);
  bad = scene.correspondences;
  bad[3].point_in_map.z() = std::numeric_limits<double>::infinity();
  EXPECT_THROW(solver.Solve(bad), InputError);
  bad = scene.correspondences;
  bad[2].camera_index = 4;
  try {
    solver.Solve(bad);
    ADD_FAILURE() << "no exception for a camera index outside the rig";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("camera index 4"), std::string::npos) << e.what();
  }
  Rigid3d nan_prior;
  nan_prior.translation.x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(solver.Solve(scene.correspondences, nan_prior), InputError);

  EXPECT_THROW(PoseSolver{CameraRig{}}, InputError);
  EXPECT_THROW((PoseSolver{rig, PoseSolverOptions{.ransac_threshold_px = -1.0}}), InputError);
  std::string why;
  EXPECT_FALSE(
      (PoseSolverOptions{.ransac_threshold_px = 2.0, .inlier_threshold_px = 3.0}.Check(&why)));
  EXPECT_NE(why.find("inlier_threshold_px"), std::string::npos);
  EXPECT_FALSE((PoseSolverOptions{.ransac_confidence = 1.0}.Check(&why)));
  EXPECT_TRUE(PoseSolverOptions().Check(&why));
}

}  // namespace
}  // namespace perennial::localization
