#include "perennial/localization/pose_refinement.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "perennial/common/error.h"
#include "perennial/localization/pose_solver_residual.h"

namespace perennial::localization {
namespace {

using geometry::Camera;
using geometry::Rigid3d;

std::vector<Camera> Cameras() {
  return {Camera::Pinhole(752, 480, 458.0, 457.0, 367.0, 248.0),
          Camera::RadialTangential(752, 480, 458.0, 457.0, 367.0, 248.0, -0.28, 0.07, 2e-4, 2e-5),
          Camera::Equidistant(640, 400, 190.0, 190.0, 319.5, 199.5, 0.06, -0.012, 0.002, -0.0002)};
}

// Two cameras of a rig looking forward and sideways.
std::vector<Rigid3d> CamerasFromBody() {
  const Rigid3d forward(Eigen::Quaterniond(Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitX())),
                        Eigen::Vector3d(0.3, -0.2, 1.1));
  const Rigid3d side(Eigen::Quaterniond(Eigen::AngleAxisd(1.4, Eigen::Vector3d::UnitY())),
                     Eigen::Vector3d(-0.5, 0.1, 0.4));
  return {forward, side};
}

Rigid3d RandomBodyFromMap(std::mt19937& rng) {
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  // ~300 m from the map's origin, as the City's poses are.
  return Rigid3d(Eigen::Quaterniond::UnitRandom(),
                 Eigen::Vector3d(300.0 * uniform(rng), 300.0 * uniform(rng), uniform(rng)));
}

// `n` terms split over the two cameras, each a point 4-30 m in front of its camera and inside the
// image, observed at its exact projection plus Gaussian noise of `noise_px`.
std::vector<ReprojectionTerm> MakeTerms(const Camera& camera, const Rigid3d& body_from_map, int n,
                                        double noise_px, std::mt19937& rng) {
  const std::vector<Rigid3d> cameras_from_body = CamerasFromBody();
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  std::normal_distribution<double> noise(0.0, noise_px);
  std::vector<ReprojectionTerm> terms;
  while (static_cast<int>(terms.size()) < n) {
    const Rigid3d& camera_from_body = cameras_from_body[terms.size() % cameras_from_body.size()];
    const Eigen::Vector2d pixel(camera.width() * uniform(rng), camera.height() * uniform(rng));
    const std::optional<Eigen::Vector3d> ray = camera.Unproject(pixel);
    if (!ray) continue;
    const Eigen::Vector3d point_in_camera = ray->normalized() * (4.0 + 26.0 * uniform(rng));
    ReprojectionTerm term;
    term.camera = &camera;
    term.camera_from_body_rotation = camera_from_body.RotationMatrix();
    term.camera_from_body_translation = camera_from_body.translation;
    term.point_in_map = body_from_map.Inverse() * (camera_from_body.Inverse() * point_in_camera);
    term.pixel = camera.Project(point_in_camera).pixel + Eigen::Vector2d(noise(rng), noise(rng));
    terms.push_back(term);
  }
  return terms;
}

Rigid3d Plus(const Rigid3d& x, const Eigen::Matrix<double, 6, 1>& step) {
  const Eigen::Vector3d dw = step.head<3>();
  const Eigen::Quaterniond exp_dw(Eigen::AngleAxisd(dw.norm(), dw.norm() > 0 ? dw.normalized() : Eigen::Vector3d::UnitX()));
  return Rigid3d(exp_dw * x.rotation, exp_dw * x.translation + step.tail<3>());
}

// The residual is the one the session's adjustment minimizes on its quaternion form: the two
// spellings of one reprojection agree to round-off (1e-15 of ~300 m coordinates, times ~100 px/m).
TEST(PoseRefinementTest, TheResidualIsTheRigsReprojectionError) {
  std::mt19937 rng(1);
  for (const Camera& camera : Cameras()) {
    const Rigid3d body_from_map = RandomBodyFromMap(rng);
    const std::vector<Rigid3d> cameras_from_body = CamerasFromBody();
    const std::vector<ReprojectionTerm> terms = MakeTerms(camera, body_from_map, 40, 2.0, rng);
    const double q[4] = {body_from_map.rotation.x(), body_from_map.rotation.y(), body_from_map.rotation.z(),
                         body_from_map.rotation.w()};
    const double t[3] = {body_from_map.translation.x(), body_from_map.translation.y(), body_from_map.translation.z()};
    for (size_t i = 0; i < terms.size(); ++i) {
      Eigen::Vector2d residual, expected;
      ASSERT_TRUE(TermResidual(terms[i], body_from_map.RotationMatrix(), body_from_map.translation, &residual));
      ASSERT_TRUE(PoseReprojectionResidual(camera, cameras_from_body[i % 2], terms[i].point_in_map, terms[i].pixel, q,
                                           t, &expected, nullptr, nullptr));
      EXPECT_LT((residual - expected).norm(), 1e-8);
      EXPECT_GT(residual.norm(), 0.0);  // the noise is there
    }
  }
}

// Central differences of the left update with h = 1e-6 (radians, metres): the truncation error
// h^2/6 times third derivatives of ~f/z^3 and the round-off eps |r| / h are both below 1e-6 of
// the Jacobian's size; a wrong sign or term is off by O(1).
TEST(PoseRefinementTest, TheJacobianIsThatOfTheLeftUpdate) {
  std::mt19937 rng(2);
  constexpr double kStep = 1e-6;
  for (const Camera& camera : Cameras()) {
    const Rigid3d body_from_map = RandomBodyFromMap(rng);
    for (const ReprojectionTerm& term : MakeTerms(camera, body_from_map, 20, 1.0, rng)) {
      Eigen::Vector2d residual;
      Eigen::Matrix<double, 2, 6> jacobian;
      ASSERT_TRUE(TermResidual(term, body_from_map.RotationMatrix(), body_from_map.translation, &residual, &jacobian));
      Eigen::Matrix<double, 2, 6> numeric;
      for (int k = 0; k < 6; ++k) {
        Eigen::Matrix<double, 6, 1> step = Eigen::Matrix<double, 6, 1>::Zero();
        step(k) = kStep;
        Eigen::Vector2d plus, minus;
        const Rigid3d x_plus = Plus(body_from_map, step), x_minus = Plus(body_from_map, -step);
        ASSERT_TRUE(TermResidual(term, x_plus.RotationMatrix(), x_plus.translation, &plus));
        ASSERT_TRUE(TermResidual(term, x_minus.RotationMatrix(), x_minus.translation, &minus));
        numeric.col(k) = (plus - minus) / (2.0 * kStep);
      }
      EXPECT_LT((numeric - jacobian).norm(), 1e-6 * jacobian.norm()) << "analytic\n"
                                                                   << jacobian << "\nnumeric\n"
                                                                   << numeric;
    }
  }
}

std::vector<int> All(size_t n) {
  std::vector<int> active(n);
  for (size_t i = 0; i < n; ++i) active[i] = static_cast<int>(i);
  return active;
}

// Without noise, from a start 0.3 m and ~1 degree off, the minimum is the true pose: Gauss-Newton
// squares the error per step, so what is left is round-off (1e-15 of 300 m coordinates) and the
// step tolerance (1e-12 relative to |x| ~ 300: 3e-10 m); 1e-8 m and 1e-10 rad bound both.
TEST(PoseRefinementTest, ConvergesToTheExactPoseWithoutNoise) {
  std::mt19937 rng(3);
  for (const Camera& camera : Cameras()) {
    for (int trial = 0; trial < 5; ++trial) {
      const Rigid3d truth = RandomBodyFromMap(rng);
      const std::vector<ReprojectionTerm> terms = MakeTerms(camera, truth, 300, 0.0, rng);
      Eigen::Matrix<double, 6, 1> offset;
      offset << 0.01, -0.012, 0.008, 0.2, -0.15, 0.15;
      Rigid3d estimate = Plus(truth, offset);
      PoseRefinementOptions options;
      const PoseRefinementResult result = RefinePose(terms, All(terms.size()), options, &estimate);
      ASSERT_TRUE(result.ok) << result.message;
      EXPECT_GT(result.initial_cost, 1e3);
      EXPECT_LT(result.final_cost, 1e-12);
      EXPECT_LE(result.iterations, options.max_iterations);
      EXPECT_LT((estimate.translation - truth.translation).norm(), 1e-8);
      EXPECT_LT(estimate.rotation.angularDistance(truth.rotation), 1e-10);
    }
  }
}

// With noise and outliers, the returned pose is where the robust cost stops falling: no small
// move along any of the six directions lowers it. The cost's curvature along a unit of each axis
// is ~sum |J|^2 ~ 1e5-1e7 px^2, so a pose whose gradient vanished only to the function tolerance
// (1e-6 of the cost, ~1e2 px^2 here) sits ~1e-4 of an axis unit from the minimum and a probe of
// 1e-3 cannot lower the cost by more than 1e-6 of it.
TEST(PoseRefinementTest, StopsAtTheRobustCostsMinimum) {
  std::mt19937 rng(4);
  for (const RobustLoss loss : {RobustLoss::kHuber, RobustLoss::kCauchy}) {
    for (const Camera& camera : Cameras()) {
      const Rigid3d truth = RandomBodyFromMap(rng);
      std::vector<ReprojectionTerm> terms = MakeTerms(camera, truth, 300, 1.0, rng);
      for (size_t i = 0; i < terms.size(); i += 10) terms[i].pixel += Eigen::Vector2d(25.0, -18.0);  // outliers
      Eigen::Matrix<double, 6, 1> offset;
      offset << -0.004, 0.006, 0.01, 0.1, 0.05, -0.2;
      Rigid3d estimate = Plus(truth, offset);
      PoseRefinementOptions options;
      options.loss = loss;
      const PoseRefinementResult result = RefinePose(terms, All(terms.size()), options, &estimate);
      ASSERT_TRUE(result.ok) << result.message;
      auto cost_at = [&](const Rigid3d& x) {
        double cost = 0.0;
        for (const ReprojectionTerm& term : terms) {
          Eigen::Vector2d r;
          EXPECT_TRUE(TermResidual(term, x.RotationMatrix(), x.translation, &r));
          const double s = r.squaredNorm(), a = options.loss_scale_px;
          cost += loss == RobustLoss::kHuber ? (s <= a * a ? s : 2.0 * a * std::sqrt(s) - a * a)
                                             : a * a * std::log1p(s / (a * a));
        }
        return 0.5 * cost;
      };
      const double at_result = cost_at(estimate);
      EXPECT_NEAR(at_result, result.final_cost, 1e-9 * at_result);
      for (int k = 0; k < 6; ++k) {
        for (const double sign : {-1.0, 1.0}) {
          Eigen::Matrix<double, 6, 1> probe = Eigen::Matrix<double, 6, 1>::Zero();
          probe(k) = sign * (k < 3 ? 1e-5 : 1e-3);  // radians, metres: ~1e-3 of a pixel-scale move each
          EXPECT_GE(cost_at(Plus(estimate, probe)), at_result * (1.0 - 1e-6)) << "axis " << k;
        }
      }
      // The loss is what keeps the outliers from pulling the pose: least squares (a scale no
      // residual reaches) on the same terms ends several times farther from the truth.
      Rigid3d least_squares = Plus(truth, offset);
      PoseRefinementOptions quadratic = options;
      quadratic.loss = RobustLoss::kHuber;
      quadratic.loss_scale_px = 1e9;
      ASSERT_TRUE(RefinePose(terms, All(terms.size()), quadratic, &least_squares).ok);
      const auto error_m = [&](const Rigid3d& x) { return (x.Inverse().translation - truth.Inverse().translation).norm(); };
      EXPECT_LT(error_m(estimate), 0.25 * error_m(least_squares))
          << "robust " << error_m(estimate) << " m, least squares " << error_m(least_squares) << " m";
    }
  }
}

TEST(PoseRefinementTest, ATermWithoutResidualAtTheStartIsReportedAndBadIndicesThrow) {
  std::mt19937 rng(5);
  const std::vector<Camera> cameras = Cameras();
  const Rigid3d truth = RandomBodyFromMap(rng);
  std::vector<ReprojectionTerm> terms = MakeTerms(cameras[0], truth, 20, 0.5, rng);
  const std::vector<int> all = All(terms.size());
  Rigid3d estimate = truth;
  EXPECT_THROW(RefinePose(terms, std::vector<int>{0, 20}, {}, &estimate), InputError);
  ReprojectionTerm no_camera = terms[0];
  no_camera.camera = nullptr;
  EXPECT_THROW(RefinePose(std::vector<ReprojectionTerm>{no_camera}, std::vector<int>{0}, {}, &estimate), InputError);
  // A point behind the pinhole camera: no residual.
  terms[3].point_in_map = truth.Inverse() * (CamerasFromBody()[1].Inverse() * Eigen::Vector3d(0.0, 0.0, -5.0));
  const PoseRefinementResult result = RefinePose(terms, all, {}, &estimate);
  EXPECT_FALSE(result.ok);
  EXPECT_FALSE(result.message.empty());
  EXPECT_EQ(estimate.translation, truth.translation);  // untouched
}

}  // namespace
}  // namespace perennial::localization
