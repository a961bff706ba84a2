// `perennial traj ape|rpe`, run as a user would, against evo's published result on KITTI 00.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "perennial/testing/data.h"

namespace perennial::eval {
namespace {

// Single-quoted for the shell (the paths used here hold no quote).
std::string Quoted(const std::filesystem::path& path) {
  std::ostringstream quoted;
  quoted << '\'' << path.string() << '\'';
  return quoted.str();
}

struct CliRun {
  int exit_code = -1;
  std::string out;
  std::string err;
};

std::string Slurp(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

CliRun RunPerennial(const std::string& arguments) {
  const std::filesystem::path dir = perennial::testing::TempDir("traj_cli");
  std::ostringstream command;
  command << Quoted(perennial::testing::PerennialBin()) << ' ' << arguments << " > " << Quoted(dir / "out") << " 2> "
          << Quoted(dir / "err");
  const int status = std::system(command.str().c_str());
  CliRun run;
  run.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  run.out = Slurp(dir / "out");
  run.err = Slurp(dir / "err");
  std::filesystem::remove_all(dir);
  return run;
}


TEST(TrajCli, ApeSe3ReproducesEvoOnKitti00) {
  PERENNIAL_REQUIRE_DATA(dir, "trajectories");
  ASSERT_TRUE(std::filesystem::exists(perennial::testing::PerennialBin())) << perennial::testing::PerennialBin() << " is not built";
  const CliRun run = RunPerennial("traj ape " + Quoted(dir / "KITTI_00_gt.txt") + " " +
                               Quoted(dir / "KITTI_00_ORB.txt") + " --align se3");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const nlohmann::json ours = nlohmann::json::parse(run.out);
  const nlohmann::json evo = nlohmann::json::parse(Slurp(dir / "KITTI_00_ORB_ape_se3_stats.json"));
  // Same formulas in double precision; only the summation order and the SVD routine differ
  // (relative ~1e-13 on these 4541 poses). 1e-6 relative is the agreement asked for.
  for (const char* key : {"rmse", "mean", "median", "std", "min", "max", "sse"}) {
    ASSERT_TRUE(ours.contains(key)) << key;
    const double expected = evo.at(key).get<double>();
    EXPECT_NEAR(ours.at(key).get<double>(), expected, 1e-6 * std::abs(expected)) << key;
  }
  // The gt and the estimate have 4541 poses each, associated one to one by index.
  EXPECT_EQ(ours.at("n").get<int>(), 4541);
}

TEST(TrajCli, AlignmentsOrderAsExpected) {
  PERENNIAL_REQUIRE_DATA(dir, "trajectories");
  const std::string files = Quoted(dir / "KITTI_00_gt.txt") + " " + Quoted(dir / "KITTI_00_ORB.txt");
  auto rmse = [&](const std::string& options) {
    const CliRun run = RunPerennial("traj ape " + files + " " + options);
    EXPECT_EQ(run.exit_code, 0) << run.err;
    return nlohmann::json::parse(run.out).at("rmse").get<double>();
  };
  const double none = rmse("--align none --ref-format kitti --est-format kitti");
  const double se3 = rmse("--align se3");
  const double sim3 = rmse("--align sim3");
  // Each alignment minimizes the sum of squares over a larger family: sim3 <= se3 <= none.
  EXPECT_LE(sim3, se3);
  EXPECT_LE(se3, none);

  const CliRun rpe = RunPerennial("traj rpe " + files + " --delta 10");
  ASSERT_EQ(rpe.exit_code, 0) << rpe.err;
  EXPECT_EQ(nlohmann::json::parse(rpe.out).at("n").get<int>(), 454);  // (0,10), ..., (4530,4540)
}

TEST(TrajCli, BadInputIsAClearErrorWithExitCode1) {
  const std::filesystem::path dir = perennial::testing::TempDir("traj_cli_bad");
  std::ofstream(dir / "ref.txt") << "1.0 0 0 0 0 0 0 1\n2.0 0 0 0 0 0 0 1\n";
  std::ofstream(dir / "bad.txt") << "1.0 0 0 0 0 0 0 1\n# comment\n2.0 0 0 zero 0 0 0 1\n";
  const CliRun run = RunPerennial("traj ape " + Quoted(dir / "ref.txt") + " " + Quoted(dir / "bad.txt"));
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.err.find("perennial: error: "), std::string::npos) << run.err;
  EXPECT_NE(run.err.find("bad.txt:3: field 4 (tz) is not a number: 'zero'"), std::string::npos)
      << run.err;

  const CliRun missing = RunPerennial("traj ape " + Quoted(dir / "ref.txt") + " " + Quoted(dir / "nope.txt"));
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_NE(missing.err.find("cannot open trajectory file"), std::string::npos) << missing.err;
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace perennial::eval
