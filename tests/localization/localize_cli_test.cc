// `perennial localize` end to end on simulated sorties: a map from the midday traversal, then an
// afternoon traversal (covered by the map) and a night traversal (not covered).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "perennial/testing/command.h"
#include "perennial/testing/data.h"
#include "perennial/testing/suite_set_up.h"

namespace perennial::localization {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using testing::RunCommand;
using testing::ShellQuote;

// The quick scenario and a map of its midday sortie, made once for the suite; if either command
// fails, every test of the suite fails with its error (testing::SuiteSetUp).
class LocalizeCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(fs::temp_directory_path() / ("perennial_localize_" + std::to_string(::getpid())));
    set_up_.Run([] {
      fs::remove_all(*dir_);
      fs::create_directories(*dir_);
      const std::string bin = ShellQuote(testing::PerennialBin().string());
      const auto sim = RunCommand(bin + " simulate --scenario quick --seed 1 --quiet --out " +
                                  ShellQuote((*dir_ / "sim").string()));
      ASSERT_EQ(sim.exit_code, 0) << "perennial simulate: " << sim.err;
      const auto build = RunCommand(bin + " map build --poses ground-truth --frames ::2 --sortie " +
                                    ShellQuote(Sortie("sortie_00").string()) + " --out " +
                                    ShellQuote((*dir_ / "map.db").string()));
      ASSERT_EQ(build.exit_code, 0) << "perennial map build: " << build.err;
    });
  }
  void SetUp() override { set_up_.Check(); }
  static void TearDownTestSuite() {
    fs::remove_all(*dir_);
    delete dir_;
  }
  static fs::path Sortie(const std::string& prefix) {
    for (const auto& e : fs::directory_iterator(*dir_ / "sim")) {
      if (e.path().filename().string().rfind(prefix, 0) == 0) return e.path();
    }
    return {};
  }
  static testing::CommandResult Localize(const std::string& sortie, const std::string& extra) {
    return RunCommand(ShellQuote(testing::PerennialBin().string()) + " localize --quiet --map " +
                      ShellQuote((*dir_ / "map.db").string()) + " --sortie " +
                      ShellQuote(Sortie(sortie).string()) + " " + extra);
  }
  static testing::SuiteSetUp set_up_;
  static fs::path* dir_;
};
testing::SuiteSetUp LocalizeCli::set_up_;
fs::path* LocalizeCli::dir_ = nullptr;

// The paper's coverage criterion: a sortie whose prior-to-refined translation RMS stays under
// 10 cm is covered by the map (METHOD.md, map update step 2).
constexpr double kCoveredRmsM = 0.10;

TEST_F(LocalizeCli, TheAfternoonSortieIsCoveredWithFRankAtTwentyPercent) {
  const auto run = Localize("sortie_01", "--ranking frank --sr 0.2 --reference --out " +
                                             ShellQuote((*dir_ / "afternoon.json").string()));
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const json r = json::parse(run.out);
  EXPECT_EQ(r["localized"], r["iterations"]);
  EXPECT_LT(r["rms_prior_m"].get<double>(), kCoveredRmsM);
  // The refined pose is far closer to the truth than the criterion: the simulated keypoints carry
  // 0.6 px of noise on 190 px fish-eyes, a few millimetres at the landmarks' ranges.
  EXPECT_LT(r["rms_gt_m"].get<double>(), 0.05);
  EXPECT_NEAR(r["r_sel"].get<double>(), 0.2, 0.01);  // ceil(0.2 |C_k|) / |C_k|
  ASSERT_FALSE(r["r_obs"].is_null());
  const json doc = json::parse(std::ifstream(*dir_ / "afternoon.json"));
  EXPECT_EQ(doc["records"].size(), r["iterations"].get<size_t>());
}

TEST_F(LocalizeCli, TheNightSortieIsNotCoveredByTheMiddayMap) {
  const auto run = Localize("sortie_04", "--ranking frank --sr 0.2");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const json r = json::parse(run.out);
  const bool lost_mostly = r["localized"].get<size_t>() * 2 < r["iterations"].get<size_t>();
  const bool imprecise = !r["rms_prior_m"].is_null() && r["rms_prior_m"].get<double>() > kCoveredRmsM;
  EXPECT_TRUE(lost_mostly || imprecise) << r.dump();
}

// f_rank needs appearance classes, and a map of one session has one: there every ranking is as
// good as a random one. Grown by two observation sessions (12:30 and 16:45, ingested as the map
// update does), the map's classes tell the 17:15 dusk sortie which landmarks are still seen.
TEST_F(LocalizeCli, OnAMultiSessionMapFRankKeepsClearlyMoreObservationsThanFRand) {
  const fs::path grown = *dir_ / "grown.db";
  fs::copy_file(*dir_ / "map.db", grown, fs::copy_options::overwrite_existing);
  const std::string bin = ShellQuote(testing::PerennialBin().string());
  for (const char* sortie : {"sortie_01", "sortie_02"}) {
    const auto ingest = RunCommand(bin + " ingest --quiet --map " + ShellQuote(grown.string()) + " --sortie " +
                                   ShellQuote(Sortie(sortie).string()));
    ASSERT_EQ(ingest.exit_code, 0) << ingest.err;
    EXPECT_EQ(json::parse(ingest.out)["kind"], "observation") << ingest.out;
  }
  auto r_obs = [&](const char* ranking) {
    const auto run = RunCommand(bin + " localize --quiet --reference --sr 0.2 --ranking " + ranking + " --map " +
                                ShellQuote(grown.string()) + " --sortie " + ShellQuote(Sortie("sortie_03").string()));
    EXPECT_EQ(run.exit_code, 0) << run.err;
    return run.exit_code == 0 ? json::parse(run.out)["r_obs"].get<double>() : 0.0;
  };
  const double rank = r_obs("frank");
  const double random = r_obs("frand");
  // f_rand picks blind to appearance, so its r_obs stays near sr; "clearly above" read as at
  // least half again as many of the reference's observations.
  EXPECT_GT(rank, 1.5 * random) << "f_rank " << rank << ", f_rand " << random;
}

// --policies runs each policy as a run of its own on one map load: the same figures as a
// separate command, and r_obs against the f0:1.0 run of the same invocation.
TEST_F(LocalizeCli, PoliciesAreRunsOfTheirOwnOnOneMapLoad) {
  const auto many = Localize("sortie_01", "--frames ::3 --policies frank:0.2,f0:1.0,frank:0.2:rich");
  ASSERT_EQ(many.exit_code, 0) << many.err;
  const json policies = json::parse(many.out).at("policies");
  ASSERT_EQ(policies.size(), 3u);
  const auto one = Localize("sortie_01", "--frames ::3 --ranking frank --sr 0.2");
  ASSERT_EQ(one.exit_code, 0) << one.err;
  const json alone = json::parse(one.out);
  const json& frank = policies.at("frank:0.2");
  for (const char* key : {"iterations", "localized", "rms_gt_m", "rms_prior_m", "r_sel"}) {
    EXPECT_EQ(frank.at(key), alone.at(key)) << key;
  }
  EXPECT_EQ(policies.at("f0:1.0").at("r_obs_vs_f0").get<double>(), 1.0);
  const double r_obs = frank.at("r_obs_vs_f0").get<double>();
  EXPECT_GT(r_obs, 0.0);
  EXPECT_LT(r_obs, 1.0);
  // A map of one rich session has no observation session to leave out: the same run.
  EXPECT_EQ(policies.at("frank:0.2:rich").at("rms_gt_m"), frank.at("rms_gt_m"));
  for (const std::string bad : {"frank:2", "fbest:0.2", "frank:0.2:x", "frank", "frank:0.2,frank:0.2"}) {
    const auto run = Localize("sortie_01", "--policies " + bad);
    EXPECT_EQ(run.exit_code, 1) << bad;
    EXPECT_NE(run.err.find("--policies"), std::string::npos) << bad << ": " << run.err;
  }
  const auto with_reference = Localize("sortie_01", "--policies frank:0.2 --reference");
  EXPECT_EQ(with_reference.exit_code, 1);
  EXPECT_NE(with_reference.err.find("--reference"), std::string::npos) << with_reference.err;
}

TEST_F(LocalizeCli, BadInputIsAClearError) {
  auto run = Localize("sortie_01", "--ranking fbest");
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.err.find("fbest"), std::string::npos) << run.err;
  run = RunCommand(ShellQuote(testing::PerennialBin().string()) + " localize --quiet --map " +
                   ShellQuote((*dir_ / "absent.db").string()) + " --sortie " + ShellQuote(Sortie("sortie_01").string()));
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.err.find("absent.db"), std::string::npos) << run.err;
}

}  // namespace
}  // namespace perennial::localization
