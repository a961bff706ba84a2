#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>

#include "perennial/testing/data.h"

namespace {

namespace fs = std::filesystem;

// Runs a shell command; returns its exit status and its combined output.
int RunCommand(const std::string& command, std::string* output) {
  FILE* pipe = ::popen((command + " 2>&1").c_str(), "r");
  if (pipe == nullptr) return -1;
  char buffer[4096];
  output->clear();
  while (std::fgets(buffer, sizeof(buffer), pipe) != nullptr) *output += buffer;
  const int status = ::pclose(pipe);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

class SimulateCli : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!fs::exists(perennial::testing::PerennialBin())) {
      GTEST_SKIP() << perennial::testing::PerennialBin() << " is not built";
    }
    dir_ = perennial::testing::TempDir("sim_cli");
  }
  void TearDown() override {
    if (!dir_.empty()) fs::remove_all(dir_);
  }
  fs::path dir_;
};

TEST_F(SimulateCli, WritesTheQuickScenarioAndItsManifest) {
  std::string out;
  const fs::path target = dir_ / "quick";
  ASSERT_EQ(RunCommand(perennial::testing::PerennialBin().string() + " simulate --scenario quick --seed 3 --out '" +
                    target.string() + "' --no-sync",
                &out),
            0)
      << out;
  EXPECT_NE(out.find("\"sorties\": 6"), std::string::npos) << out;
  EXPECT_NE(out.find("simulate quick"), std::string::npos) << "no progress line on stderr: " << out;
  EXPECT_TRUE(fs::exists(target / "manifest.json"));
}

TEST_F(SimulateCli, BadScenarioFieldIsNamedAndNothingIsWritten) {
  const fs::path scenario = dir_ / "bad.yaml";
  std::ofstream(scenario) << "name: bad\nworld:\n  route: [[0, 0], [50, 0]]\n  trees: {spacing_m: [3, -1]}\n"
                             "traversals: [{date: 2018-06-01, time: \"12:00\"}]\n";
  std::string out;
  const fs::path target = dir_ / "out";
  EXPECT_EQ(RunCommand(perennial::testing::PerennialBin().string() + " simulate --scenario '" + scenario.string() +
                    "' --out '" + target.string() + "'",
                &out),
            1);
  EXPECT_NE(out.find("world.trees.spacing_m[1] = -1 is out of range"), std::string::npos) << out;
  EXPECT_FALSE(fs::exists(target / "manifest.json"));
}

TEST_F(SimulateCli, UnknownScenarioNameListsTheBuiltins) {
  std::string out;
  EXPECT_EQ(RunCommand(perennial::testing::PerennialBin().string() + " simulate --scenario nope --out '" +
                    (dir_ / "x").string() + "'",
                &out),
            1);
  EXPECT_NE(out.find("quick"), std::string::npos) << out;
  EXPECT_NE(out.find("parking-lot"), std::string::npos) << out;
}

}  // namespace
