#include "perennial/eval/trajectory_metrics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "perennial/common/error.h"

namespace perennial::eval {
namespace {

constexpr int64_t kMs = 1'000'000;

// A smooth 3D path (a helix with a climb), poses facing along it, stamped every `period_ns`.
Trajectory Helix(int n, int64_t start_ns, int64_t period_ns) {
  Trajectory trajectory;
  for (int i = 0; i < n; ++i) {
    const double s = 0.05 * i;
    const Eigen::Quaterniond q(Eigen::AngleAxisd(s, Eigen::Vector3d::UnitZ()));
    trajectory.poses.push_back(
        {start_ns + i * period_ns,
         geometry::Rigid3d(q, Eigen::Vector3d(10 * std::cos(s), 10 * std::sin(s), 0.3 * i))});
  }
  return trajectory;
}

Trajectory Transformed(const Trajectory& trajectory, const geometry::Sim3d& t) {
  Trajectory out = trajectory;
  for (StampedPose& pose : out.poses) pose.world_from_body = t.TransformPose(pose.world_from_body);
  return out;
}

TEST(Associate, NearestStampWithinTheMaximumDifference) {
  Trajectory reference, estimate;
  for (const int64_t ms : {0, 100, 200, 300, 400}) reference.poses.push_back({ms * kMs, {}});
  // 3 ms late, 12 ms late (beyond 10 ms), exactly between two reference stamps, and early.
  for (const int64_t ms : {103, 212, 250, 398}) estimate.poses.push_back({ms * kMs, {}});
  const auto pairs = Associate(reference, estimate);
  // The estimate is shorter, so it is walked; 212 is 12 ms from 200, 250 is 50 ms from both.
  const std::vector<std::pair<size_t, size_t>> expected = {{1, 0}, {4, 3}};
  EXPECT_EQ(pairs, expected);

  AssociationOptions wide;
  wide.max_difference_ns = 50 * kMs;
  // The tie at 250 goes to the earlier stamp (200).
  const std::vector<std::pair<size_t, size_t>> expected_wide = {{1, 0}, {2, 1}, {2, 2}, {4, 3}};
  EXPECT_EQ(Associate(reference, estimate, wide), expected_wide);

  AssociationOptions shifted;
  shifted.estimate_offset_ns = -12 * kMs;  // the estimate's clock runs 12 ms ahead
  // Shifted stamps 91, 200, 238, 386: 9 ms from 100, 0 from 200, then 38 and 14 ms off.
  const std::vector<std::pair<size_t, size_t>> expected_shifted = {{1, 0}, {2, 1}};
  EXPECT_EQ(Associate(reference, estimate, shifted), expected_shifted);
}

TEST(Associate, ByIndexWithoutStamps) {
  Trajectory a = Helix(5, 0, 1'000'000'000), b = Helix(5, 0, 1'000'000'000);
  a.has_stamps = b.has_stamps = false;
  EXPECT_EQ(Associate(a, b).size(), 5u);
  b.poses.pop_back();
  EXPECT_THROW(Associate(a, b), InputError);
  b.has_stamps = true;
  try {
    Associate(a, b);
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("the reference has no time stamps"), std::string::npos)
        << e.what();
  }
}

TEST(Statistics, AsNumpyComputesThem) {
  const ErrorStatistics s = ComputeStatistics({3.0, 1.0, 4.0, 1.0, 5.0, 9.0});
  EXPECT_EQ(s.n, 6u);
  EXPECT_DOUBLE_EQ(s.mean, 23.0 / 6.0);
  EXPECT_DOUBLE_EQ(s.median, 3.5);  // even count: mean of 3 and 4
  EXPECT_DOUBLE_EQ(s.sse, 133.0);
  EXPECT_DOUBLE_EQ(s.rmse, std::sqrt(133.0 / 6.0));
  // Population std: sqrt(mean of squares - mean^2) = sqrt(133/6 - (23/6)^2).
  EXPECT_DOUBLE_EQ(s.std, std::sqrt(133.0 / 6.0 - 529.0 / 36.0));
  EXPECT_EQ(s.min, 1.0);
  EXPECT_EQ(s.max, 9.0);
  EXPECT_DOUBLE_EQ(ComputeStatistics({2.0, 7.0, 1.0}).median, 2.0);
  EXPECT_THROW(ComputeStatistics({}), InputError);
  EXPECT_THROW(ComputeStatistics({1.0, std::nan("")}), InputError);
}

// The estimate is the reference seen through a known similarity: aligning recovers it and
// leaves errors at round-off. Positions reach ~80 m, scaled by 3 and offset by ~50 m:
// a few hundred ulp of 300 m is ~1e-11 m.
TEST(Ape, AlignmentUndoesAKnownSimilarity) {
  const Trajectory reference = Helix(200, 0, 50 * kMs);
  const geometry::Sim3d estimate_from_reference(
      3.0, Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 1, 0).normalized())),
      Eigen::Vector3d(-20.0, 50.0, 3.0));
  const Trajectory estimate = Transformed(reference, estimate_from_reference);

  ApeOptions options;
  options.alignment = Alignment::kSim3;
  const ApeResult sim3 = ComputeApe(reference, estimate, options);
  EXPECT_EQ(sim3.statistics.n, 200u);
  EXPECT_LE(sim3.statistics.max, 1e-10);
  EXPECT_NEAR(sim3.reference_from_estimate.scale, 1.0 / 3.0, 1e-12);

  // Without scale the best rigid fit leaves the shape 3x too large: large errors remain.
  options.alignment = Alignment::kSe3;
  const ApeResult se3 = ComputeApe(reference, estimate, options);
  EXPECT_EQ(se3.reference_from_estimate.scale, 1.0);
  EXPECT_GT(se3.statistics.rmse, 10.0);

  options.alignment = Alignment::kNone;
  const ApeResult none = ComputeApe(reference, estimate, options);
  // Unaligned, the error of pair i is |p_i - T p_i| exactly.
  for (size_t i = 0; i < none.errors.size(); ++i) {
    const Eigen::Vector3d p = reference.poses[i].world_from_body.translation;
    EXPECT_NEAR(none.errors[i], (p - estimate_from_reference * p).norm(), 1e-12 * 300);
  }
}

TEST(Ape, RigidMotionIsRemovedBySe3) {
  const Trajectory reference = Helix(100, 0, 50 * kMs);
  const geometry::Sim3d moved(1.0, Eigen::Quaterniond(Eigen::AngleAxisd(-2.0, Eigen::Vector3d::UnitZ())),
                              Eigen::Vector3d(5.0, 6.0, 7.0));
  ApeOptions options;
  options.alignment = Alignment::kSe3;
  EXPECT_LE(ComputeApe(reference, Transformed(reference, moved), options).statistics.max, 1e-10);
}

TEST(Ape, ConstantOffsetWithoutAlignment) {
  const Trajectory reference = Helix(100, 0, 50 * kMs);
  Trajectory estimate = reference;
  for (StampedPose& pose : estimate.poses) pose.world_from_body.translation += Eigen::Vector3d(0.3, 0.4, 0.0);
  const ApeResult result = ComputeApe(reference, estimate);
  EXPECT_NEAR(result.statistics.rmse, 0.5, 1e-12);
  EXPECT_NEAR(result.statistics.std, 0.0, 1e-12);
}

TEST(Ape, ClearErrors) {
  const Trajectory reference = Helix(100, 0, 50 * kMs);
  const Trajectory later = Helix(100, 3'600'000 * kMs, 50 * kMs);  // an hour later
  EXPECT_THROW(ComputeApe(reference, later), InputError);
  Trajectory line;
  for (int i = 0; i < 10; ++i) line.poses.push_back({i * 50 * kMs, geometry::Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(i, 0, 0))});
  ApeOptions options;
  options.alignment = Alignment::kSe3;
  try {
    ComputeApe(line, line, options);
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("collinear"), std::string::npos) << e.what();
  }
}

TEST(Rpe, InvariantToRigidMotionAndMeasuresDrift) {
  const Trajectory reference = Helix(101, 0, 50 * kMs);
  const geometry::Sim3d moved(1.0, Eigen::Quaterniond(Eigen::AngleAxisd(1.0, Eigen::Vector3d::UnitX())),
                              Eigen::Vector3d(5.0, 6.0, 7.0));
  RpeOptions options;
  options.delta = 10;
  const RpeResult same = ComputeRpe(reference, Transformed(reference, moved), options);
  EXPECT_EQ(same.statistics.n, 10u);  // pairs (0,10), (10,20), ..., (90,100)
  EXPECT_LE(same.statistics.max, 1e-10);
  options.all_pairs = true;
  EXPECT_EQ(ComputeRpe(reference, reference, options).statistics.n, 91u);

  // A body-frame forward drift of 1 cm per frame shows as 10 cm per 10 frames.
  Trajectory drifting = reference;
  for (size_t i = 0; i < drifting.size(); ++i) {
    auto& pose = drifting.poses[i].world_from_body;
    pose.translation += pose.rotation * Eigen::Vector3d(0.01 * i, 0, 0);
  }
  options.all_pairs = false;
  const RpeResult drift = ComputeRpe(reference, drifting, options);
  // Body-frame offsets 0.01 i composed: (ref_i^-1 ref_j)^-1 (est_i^-1 est_j) translates by
  // R_j^T R_i (0.01 i e_x) vs 0.01 j e_x; with yaw 0.05/frame the error is
  // |0.01 j e_x - Rz(-0.5) 0.01 i e_x|, computed here independently.
  for (size_t k = 0; k < drift.errors.size(); ++k) {
    const double i = 10.0 * k, j = i + 10.0;
    const Eigen::Vector3d expected =
        0.01 * j * Eigen::Vector3d::UnitX() -
        Eigen::AngleAxisd(-0.5, Eigen::Vector3d::UnitZ()) * (0.01 * i * Eigen::Vector3d::UnitX());
    EXPECT_NEAR(drift.errors[k], expected.norm(), 1e-10) << k;
  }
  options.delta = 0;
  EXPECT_THROW(ComputeRpe(reference, reference, options), InputError);
  options.delta = 200;
  EXPECT_THROW(ComputeRpe(reference, reference, options), InputError);
}

TEST(Alignment, Names) {
  for (const Alignment a : {Alignment::kNone, Alignment::kSe3, Alignment::kSim3}) {
    EXPECT_EQ(AlignmentFromName(AlignmentName(a)), a);
  }
  EXPECT_FALSE(AlignmentFromName("sim2").has_value());
}

}  // namespace
}  // namespace perennial::eval
