// Priors from wheel odometry and from a constant-velocity model, on motions with known answers.
#include "perennial/localization/prior.h"

#include <gtest/gtest.h>

#include <cmath>

#include "perennial/common/error.h"

namespace perennial::localization {
namespace {

using geometry::Rigid3d;

// A vehicle on a circle: speed v, yaw rate w, odom_from_body(t) exactly.
struct Circle {
  double v = 10.0;  // m/s
  double w = 0.5;   // rad/s
  Rigid3d At(int64_t t_ns) const {
    const double t = 1e-9 * static_cast<double>(t_ns);
    const double yaw = w * t;
    return Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ())),
                   Eigen::Vector3d(v / w * std::sin(yaw), v / w * (1.0 - std::cos(yaw)), 0.0));
  }
};

msg::WheelOdometry Increment(const Circle& c, int64_t start_ns, int64_t end_ns) {
  msg::WheelOdometry m;
  m.header.stamp_ns = end_ns;
  m.start_stamp_ns = start_ns;
  const Rigid3d d = c.At(start_ns).Inverse() * c.At(end_ns);
  m.previous_from_current.position = d.translation;
  m.previous_from_current.orientation = d.rotation;
  return m;
}

constexpr int64_t kStep = 20'000'000;  // 50 Hz, the simulator's odometry rate

std::vector<msg::WheelOdometry> CircleOdometry(const Circle& c, int steps) {
  std::vector<msg::WheelOdometry> out;
  for (int i = 0; i < steps; ++i) out.push_back(Increment(c, i * kStep, (i + 1) * kStep));
  return out;
}

TEST(OdometryIntegrator, ComposesIncrementsExactlyAtTheirBoundaries) {
  const Circle c;
  const OdometryIntegrator odometry(CircleOdometry(c, 500));  // 10 s, 100 m, 5 rad of yaw
  for (const auto& [a, b] : {std::pair{0, 500}, {37, 38}, {100, 321}, {250, 250}}) {
    const auto motion = odometry.Motion(a * kStep, b * kStep);
    ASSERT_TRUE(motion.has_value());
    const Rigid3d truth = c.At(a * kStep).Inverse() * c.At(b * kStep);
    // 500 compositions of unit quaternions and 20 cm steps: round-off grows like n * eps * |p|,
    // about 500 * 2.2e-16 * 100 m = 1e-11 m; 1e-9 leaves room for the normalizations.
    EXPECT_LT((motion->translation - truth.translation).norm(), 1e-9) << a << "->" << b;
    EXPECT_LT(geometry::RotationAngleBetween(motion->rotation, truth.rotation), 1e-9);
  }
}

TEST(OdometryIntegrator, InterpolatesWithinAnIncrementUpToTheChordOfOneStep) {
  const Circle c;
  const OdometryIntegrator odometry(CircleOdometry(c, 100));
  // Within one increment the motion follows the chord, not the arc: the largest gap between the
  // two is the sagitta L*theta/8 of one step (L = v dt, theta = w dt); along the track the
  // constant-speed parametrizations differ by less than that again, hence L*theta/4.
  const double length = c.v * 1e-9 * kStep;
  const double theta = c.w * 1e-9 * kStep;
  const double bound = length * theta / 4.0;
  double worst = 0.0;
  for (int64_t t = 3 * kStep + 1'000'000; t < 90 * kStep; t += 3'300'000) {
    const Rigid3d truth = c.At(0).Inverse() * c.At(t);
    const auto motion = odometry.Motion(0, t);
    ASSERT_TRUE(motion.has_value());
    worst = std::max(worst, (motion->translation - truth.translation).norm());
  }
  EXPECT_LT(worst, bound);
  EXPECT_GT(worst, 0.0);  // the interpolation really is between knots
}

TEST(OdometryIntegrator, AGapIsStandingStillAndOutsideIsUnknown) {
  const Circle c;
  std::vector<msg::WheelOdometry> increments = {Increment(c, 0, kStep)};
  msg::WheelOdometry later = Increment(c, kStep, 2 * kStep);
  later.start_stamp_ns += 5 * kStep;  // reported 100 ms late: a gap of 5 steps
  later.header.stamp_ns += 5 * kStep;
  increments.push_back(later);
  const OdometryIntegrator odometry(increments);
  const auto during_gap = odometry.Motion(kStep, 4 * kStep);
  ASSERT_TRUE(during_gap.has_value());
  EXPECT_LT(during_gap->translation.norm(), 1e-12);
  const auto across = odometry.Motion(0, 7 * kStep);
  ASSERT_TRUE(across.has_value());
  const Rigid3d truth = c.At(0).Inverse() * c.At(2 * kStep);
  EXPECT_LT((across->translation - truth.translation).norm(), 1e-12);
  EXPECT_FALSE(odometry.Motion(0, 8 * kStep).has_value());
  EXPECT_FALSE(odometry.Motion(-1, kStep).has_value());
  EXPECT_FALSE(OdometryIntegrator().Motion(0, 0).has_value());
}

TEST(OdometryIntegrator, RejectsBadIncrements) {
  const Circle c;
  std::vector<msg::WheelOdometry> overlapping = {Increment(c, 0, 2 * kStep), Increment(c, kStep, 3 * kStep)};
  EXPECT_THROW(OdometryIntegrator{overlapping}, InputError);
  std::vector<msg::WheelOdometry> reversed = {Increment(c, 0, kStep)};
  std::swap(reversed[0].start_stamp_ns, reversed[0].header.stamp_ns);
  EXPECT_THROW(OdometryIntegrator{reversed}, InputError);
  std::vector<msg::WheelOdometry> nan = {Increment(c, 0, kStep)};
  nan[0].previous_from_current.position.x() = std::nan("");
  try {
    OdometryIntegrator{nan};
    FAIL() << "a NaN increment was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("increment 0"), std::string::npos) << e.what();
  }
}

TEST(OdometryIntegrator, IncrementsAddedAsTheyArriveGiveTheBatchResultBitForBit) {
  const Circle c;
  std::vector<msg::WheelOdometry> increments = CircleOdometry(c, 50);
  increments.insert(increments.begin() + 20, Increment(c, 20 * kStep, 20 * kStep));  // instantaneous
  const OdometryIntegrator batch(increments);
  OdometryIntegrator live;
  for (const msg::WheelOdometry& m : increments) live.Add(m);
  for (int64_t from : {int64_t{0}, 7 * kStep + 3, 33 * kStep}) {
    const auto a = batch.Motion(from, 49 * kStep + 11);
    const auto b = live.Motion(from, 49 * kStep + 11);
    ASSERT_TRUE(a && b);
    EXPECT_EQ(a->translation, b->translation);
    EXPECT_EQ(a->rotation.coeffs(), b->rotation.coeffs());
  }
}

TEST(OdometryIntegrator, DroppingTheOldKnotsKeepsLaterMotionsExact) {
  const Circle c;
  const std::vector<msg::WheelOdometry> increments = CircleOdometry(c, 50);
  const OdometryIntegrator whole(increments);
  OdometryIntegrator pruned(increments);
  const int64_t from = 30 * kStep + kStep / 3;  // inside an increment
  pruned.DropBefore(from);
  EXPECT_LE(pruned.start_ns(), from);
  const auto a = whole.Motion(from, 45 * kStep);
  const auto b = pruned.Motion(from, 45 * kStep);
  ASSERT_TRUE(a && b);
  // The knots keep their absolute values, so the motion between two kept times is unchanged up to
  // the rounding of one composition (1e-12 m over metres).
  EXPECT_LT((a->translation - b->translation).norm(), 1e-12);
  EXPECT_FALSE(pruned.Motion(29 * kStep, 45 * kStep).has_value());  // before what was kept
}

TEST(OdometryIntegrator, ARefusedIncrementLeavesWhatItHeld) {
  const Circle c;
  OdometryIntegrator live;
  live.Add(Increment(c, 0, kStep));
  EXPECT_THROW(live.Add(Increment(c, kStep / 2, 2 * kStep)), InputError);  // overlaps
  live.Add(Increment(c, kStep, 2 * kStep));
  EXPECT_EQ(live.end_ns(), 2 * kStep);
  ASSERT_TRUE(live.Motion(0, 2 * kStep).has_value());
}

TEST(ConstantVelocityModel, ExtrapolatesAConstantScrewExactly) {
  const Circle c;
  ConstantVelocityModel model;
  EXPECT_FALSE(model.Predict(0).has_value());
  model.Update(0, c.At(0));
  ASSERT_TRUE(model.Predict(kStep).has_value());
  EXPECT_LT((model.Predict(kStep)->translation - c.At(0).translation).norm(), 1e-15);  // no velocity yet
  model.Update(4 * kStep, c.At(4 * kStep));
  // On a circle at constant speed the body-frame motion per unit time is constant, so the
  // extrapolation (rotation angle and chord scaled together) lands on the circle at whole
  // multiples of the last interval, up to round-off.
  const Rigid3d predicted = *model.Predict(8 * kStep);
  EXPECT_LT((predicted.translation - c.At(8 * kStep).translation).norm(), 1e-12);
  EXPECT_LT(geometry::RotationAngleBetween(predicted.rotation, c.At(8 * kStep).rotation), 1e-12);
  EXPECT_THROW(model.Update(4 * kStep, c.At(4 * kStep)), InputError);
}

}  // namespace
}  // namespace perennial::localization
