#include "perennial/eval/trajectory.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <fstream>
#include <limits>
#include <sstream>
#include <string>

#include "perennial/common/error.h"
#include "perennial/testing/data.h"

namespace perennial::eval {
namespace {

// Message of the InputError that reading `text` throws, or "" (failing the test) if none.
template <typename Reader>
std::string ErrorOf(Reader read, const std::string& text) {
  std::istringstream in(text);
  try {
    read(in, "test.txt", TrajectoryReadOptions{});
  } catch (const InputError& e) {
    return e.what();
  }
  ADD_FAILURE() << "no InputError for:\n" << text;
  return "";
}

std::string TumError(const std::string& text) {
  return ErrorOf([](std::istream& in, const std::string& name,
                    const TrajectoryReadOptions& o) { ReadTumTrajectory(in, name, o); },
                 text);
}
std::string KittiError(const std::string& text) {
  return ErrorOf([](std::istream& in, const std::string& name,
                    const TrajectoryReadOptions& o) { ReadKittiTrajectory(in, name, o); },
                 text);
}

MATCHER_P(Contains, part, "") { return arg.find(part) != std::string::npos; }

constexpr const char* kTum =
    "# t tx ty tz qx qy qz qw\n"
    "1403715273.26214 0.878895 2.183400 0.948427 -0.824237 -0.106942 -0.551702 0.069433\n"
    "\n"
    "1403715273.31214 0.878973 2.183480 0.948329 -0.824253 -0.106951 -0.551676 0.069437  # ok\r\n";

TEST(TumFormat, ReadsPosesWithExactNanosecondTimes) {
  std::istringstream in(kTum);
  const Trajectory trajectory = ReadTumTrajectory(in, "inline");
  ASSERT_EQ(trajectory.size(), 2u);
  EXPECT_TRUE(trajectory.has_stamps);
  // Digit by digit: a double would round 1403715273.26214 s to 1403715273262139797 ns.
  EXPECT_EQ(trajectory.poses[0].stamp_ns, 1403715273262140000);
  EXPECT_EQ(trajectory.poses[1].stamp_ns, 1403715273312140000);
  EXPECT_EQ(trajectory.poses[0].world_from_body.translation, Eigen::Vector3d(0.878895, 2.1834, 0.948427));
  const Eigen::Quaterniond q = trajectory.poses[0].world_from_body.rotation;
  // Normalized: the file's quaternion has norm 1 - 1.6e-7 (6 decimals).
  EXPECT_NEAR(q.norm(), 1.0, 1e-15);
  const Eigen::Quaterniond raw(0.069433, -0.824237, -0.106942, -0.551702);
  EXPECT_LE((q.coeffs() - raw.normalized().coeffs()).norm(), 1e-15);
}

TEST(TumFormat, MalformedLinesNameFileLineAndProblem) {
  const std::string good = "1.0 0 0 0 0 0 0 1\n";
  EXPECT_THAT(TumError(good + "2.0 0 0 0 0 0 1\n"),
              Contains("test.txt:2: TUM line has 7 fields, expected 8"));
  EXPECT_THAT(TumError("# header\n\n" + good + "2.0 0 0 x 0 0 0 1\n"),
              Contains("test.txt:4: field 4 (tz) is not a number: 'x'"));
  EXPECT_THAT(TumError(good + "2.0 0 nan 0 0 0 0 1\n"), Contains("test.txt:2: field 3 (ty) is not finite"));
  EXPECT_THAT(TumError(good + "2.0 0 0 0 0 0 0 inf\n"), Contains("field 8 (qw) is not finite"));
  EXPECT_THAT(TumError("abc 0 0 0 0 0 0 1\n"), Contains("test.txt:1: field 1 (time in seconds) is not a number"));
  EXPECT_THAT(TumError(good + "2.0 0 0 0 0 0 0.9 1\n"), Contains("test.txt:2: quaternion"));
  EXPECT_THAT(TumError(good + "2.0 0 0 0 0 0 0 0\n"), Contains("has norm 0"));
  EXPECT_THAT(TumError(good + "0.5 0 0 0 0 0 0 1\n"), Contains("test.txt:2: time 0.500000000 s does not increase"));
  EXPECT_THAT(TumError(good + good), Contains("test.txt:2:"));
  EXPECT_THAT(TumError("1e30 0 0 0 0 0 0 1\n"), Contains("out of the int64 nanosecond range"));
  EXPECT_THAT(TumError("1,0,0,0,0,0,0,1\n"), Contains("has 1 fields"));
}

TEST(TumFormat, QuaternionToleranceIsAnOption) {
  const std::string text = "1.0 0 0 0 0 0 0 1.01\n";  // norm 1.01
  std::istringstream strict(text);
  EXPECT_THROW(ReadTumTrajectory(strict, "x"), InputError);
  TrajectoryReadOptions options;
  options.quaternion_norm_tolerance = 0.02;
  std::istringstream lenient(text);
  EXPECT_EQ(ReadTumTrajectory(lenient, "x", options).size(), 1u);
  options.quaternion_norm_tolerance = -1.0;
  std::string why;
  EXPECT_FALSE(options.Check(&why));
  EXPECT_THAT(why, Contains("quaternion_norm_tolerance"));
}

TEST(KittiFormat, ReadsMatricesWithIndexTime) {
  std::istringstream in(
      "1 0 0 0.5 0 1 0 -1 0 0 1 2\n"
      "0 -1 0 1 1 0 0 2 0 0 1 3\n");
  const Trajectory trajectory = ReadKittiTrajectory(in, "inline");
  ASSERT_EQ(trajectory.size(), 2u);
  EXPECT_FALSE(trajectory.has_stamps);
  EXPECT_EQ(trajectory.poses[1].stamp_ns, 1'000'000'000);
  EXPECT_EQ(trajectory.poses[0].world_from_body.translation, Eigen::Vector3d(0.5, -1, 2));
  // Row-major: the second pose turns x into y (a +90 degree yaw).
  const Eigen::Vector3d x_in_world = trajectory.poses[1].world_from_body.rotation * Eigen::Vector3d::UnitX();
  EXPECT_LE((x_in_world - Eigen::Vector3d::UnitY()).norm(), 1e-15);
}

TEST(KittiFormat, MalformedLinesNameFileLineAndProblem) {
  const std::string good = "1 0 0 0 0 1 0 0 0 0 1 0\n";
  EXPECT_THAT(KittiError(good + "1 0 0 0 0 1 0 0 0 0 1\n"),
              Contains("test.txt:2: KITTI line has 11 fields, expected 12"));
  EXPECT_THAT(KittiError(good + good + "1 0 0 0 0 1 0 0 0 0 1 -nan\n"),
              Contains("test.txt:3: field 12 (row 3 col 4) is not finite"));
  EXPECT_THAT(KittiError("1 0 0 0 0 1 0 0 0 0 1 0x10\n"), Contains("test.txt:1: field 12 (row 3 col 4) is not a number"));
  EXPECT_THAT(KittiError(good + "2 0 0 0 0 2 0 0 0 0 2 0\n"), Contains("test.txt:2: rotation block is not orthonormal"));
  EXPECT_THAT(KittiError("1 0 0 0 0 1 0 0 0 0 -1 0\n"), Contains("test.txt:1: rotation block is a reflection"));
}

TEST(KittiFormat, TimesFileGivesStamps) {
  const std::filesystem::path dir = perennial::testing::TempDir("kitti_times");
  {
    std::ofstream(dir / "poses.txt") << "1 0 0 0 0 1 0 0 0 0 1 0\n1 0 0 1 0 1 0 0 0 0 1 0\n";
    std::ofstream(dir / "times.txt") << "0.000000e+00\n1.037359e-01\n";
    std::ofstream(dir / "short.txt") << "0.0\n";
  }
  const Trajectory trajectory = ReadKittiTrajectory(dir / "poses.txt", dir / "times.txt");
  EXPECT_TRUE(trajectory.has_stamps);
  EXPECT_EQ(trajectory.poses[1].stamp_ns, 103735900);
  try {
    ReadKittiTrajectory(dir / "poses.txt", dir / "short.txt");
    ADD_FAILURE() << "no error for a times file of the wrong length";
  } catch (const InputError& e) {
    EXPECT_THAT(std::string(e.what()), Contains("has 1 times but"));
  }
  EXPECT_THROW(ReadKittiTrajectory(dir / "missing.txt"), NotFoundError);
  std::filesystem::remove_all(dir);
}

TEST(TrajectoryFormat, DetectedFromTheFieldCount) {
  const std::filesystem::path dir = perennial::testing::TempDir("detect");
  std::ofstream(dir / "tum.txt") << "# comment\n" << "1.0 0 0 0 0 0 0 1\n";
  std::ofstream(dir / "kitti.txt") << "1 0 0 0 0 1 0 0 0 0 1 0\n";
  std::ofstream(dir / "other.txt") << "\n1 2 3\n";
  std::ofstream(dir / "empty.txt") << "# nothing\n";
  EXPECT_EQ(DetectTrajectoryFormat(dir / "tum.txt"), TrajectoryFormat::kTum);
  EXPECT_EQ(DetectTrajectoryFormat(dir / "kitti.txt"), TrajectoryFormat::kKitti);
  try {
    DetectTrajectoryFormat(dir / "other.txt");
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_THAT(std::string(e.what()), Contains("other.txt:2: cannot tell the trajectory format"));
  }
  EXPECT_THROW(DetectTrajectoryFormat(dir / "empty.txt"), InputError);
  EXPECT_EQ(ReadTrajectory(dir / "tum.txt").size(), 1u);
  EXPECT_FALSE(ReadTrajectory(dir / "kitti.txt").has_stamps);
  EXPECT_THROW(ReadTrajectory(dir / "tum.txt", TrajectoryFormat::kKitti), InputError);
  EXPECT_THROW(ReadTrajectory(dir / "tum.txt", std::nullopt, dir / "kitti.txt"), InputError);
  EXPECT_EQ(TrajectoryFormatFromName(TrajectoryFormatName(TrajectoryFormat::kKitti)),
            TrajectoryFormat::kKitti);
  std::filesystem::remove_all(dir);
}

TEST(TrajectoryFormat, WriteThenReadIsExact) {
  Trajectory trajectory;
  for (int i = 0; i < 50; ++i) {
    const Eigen::Quaterniond q(Eigen::AngleAxisd(0.1 * i, Eigen::Vector3d(1, 2, 3).normalized()));
    trajectory.poses.push_back({1403715273262140001 + i * 50'000'001LL,
                                geometry::Rigid3d(q, Eigen::Vector3d(0.1 * i, -1.0 / 3.0, 1e-7 * i))});
  }
  std::stringstream tum;
  WriteTumTrajectory(tum, trajectory);
  const Trajectory from_tum = ReadTumTrajectory(tum, "tum");
  ASSERT_EQ(from_tum.size(), trajectory.size());
  for (size_t i = 0; i < trajectory.size(); ++i) {
    EXPECT_EQ(from_tum.poses[i].stamp_ns, trajectory.poses[i].stamp_ns);
    EXPECT_EQ(from_tum.poses[i].world_from_body.translation, trajectory.poses[i].world_from_body.translation);
    // The reader re-normalizes the quaternion: one rounding of a unit-norm value.
    EXPECT_LE((from_tum.poses[i].world_from_body.rotation.coeffs() -
               trajectory.poses[i].world_from_body.rotation.coeffs()).norm(),
              4 * std::numeric_limits<double>::epsilon());
  }
  std::stringstream kitti;
  WriteKittiTrajectory(kitti, trajectory);
  const Trajectory from_kitti = ReadKittiTrajectory(kitti, "kitti");
  ASSERT_EQ(from_kitti.size(), trajectory.size());
  for (size_t i = 0; i < trajectory.size(); ++i) {
    EXPECT_EQ(from_kitti.poses[i].world_from_body.translation, trajectory.poses[i].world_from_body.translation);
    // Quaternion -> matrix -> SVD -> quaternion: a few dozen roundings of unit-size values.
    EXPECT_LE(geometry::RotationAngleBetween(from_kitti.poses[i].world_from_body.rotation,
                                             trajectory.poses[i].world_from_body.rotation),
              1e-14);
  }
}

TEST(SecondsText, ExactConversion) {
  EXPECT_EQ(ParseSecondsToNs("1403715273.26214"), 1403715273262140000);
  EXPECT_EQ(ParseSecondsToNs("-0.000000001"), -1);
  EXPECT_EQ(ParseSecondsToNs("+2"), 2'000'000'000);
  EXPECT_EQ(ParseSecondsToNs(".5"), 500'000'000);
  EXPECT_EQ(ParseSecondsToNs("0.0000000015"), 2);  // rounds the 10th decimal
  EXPECT_EQ(ParseSecondsToNs("1.5e-3"), 1'500'000);
  EXPECT_EQ(ParseSecondsToNs("9223372036.854775807"), std::numeric_limits<int64_t>::max());
  EXPECT_FALSE(ParseSecondsToNs("9223372036.854775808"));
  EXPECT_FALSE(ParseSecondsToNs("nan"));
  EXPECT_FALSE(ParseSecondsToNs("1.0.0"));
  EXPECT_FALSE(ParseSecondsToNs(""));
  EXPECT_EQ(FormatNsAsSeconds(1403715273262140000), "1403715273.262140000");
  EXPECT_EQ(FormatNsAsSeconds(-1), "-0.000000001");
  EXPECT_EQ(FormatNsAsSeconds(std::numeric_limits<int64_t>::min()), "-9223372036.854775808");
}

TEST(TumFormat, ReadsTheEurocGroundTruth) {
  PERENNIAL_REQUIRE_DATA(path, "euroc_v101/groundtruth_tum.txt");
  const Trajectory trajectory = ReadTrajectory(path);
  EXPECT_TRUE(trajectory.has_stamps);
  // 95 stereo pairs at 20 Hz span ~4.7 s; the ground truth covers that window.
  ASSERT_GT(trajectory.size(), 90u);
  const double span_s = (trajectory.poses.back().stamp_ns - trajectory.poses.front().stamp_ns) * 1e-9;
  EXPECT_GT(span_s, 4.0);
  EXPECT_LT(span_s, 10.0);
}

TEST(KittiFormat, ReadsTheKittiGroundTruth) {
  PERENNIAL_REQUIRE_DATA(path, "trajectories/KITTI_00_gt.txt");
  const Trajectory trajectory = ReadTrajectory(path);
  EXPECT_EQ(trajectory.size(), 4541u);
  EXPECT_FALSE(trajectory.has_stamps);
}

}  // namespace
}  // namespace perennial::eval
