// `perennial summarize` through the real binary.
#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "perennial/map/map_store.h"
#include "perennial/map/synthetic.h"
#include "perennial/testing/command.h"
#include "perennial/testing/data.h"

namespace perennial::summarization {
namespace {

namespace fs = std::filesystem;
using perennial::testing::RunCommand;
using perennial::testing::ShellQuote;

class SummarizeCliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = perennial::testing::TempDir("summarize_cli");
    path_ = dir_ / "map.db";
    map::SyntheticMapOptions o;
    o.num_rich_sessions = 2;
    o.num_observation_sessions = 1;
    o.num_vertices = 300;
    o.num_landmarks = 4000;
    map::MapStore store = map::MapStore::Open(path_, map::OpenMode::kCreate);
    map::WriteSyntheticMap(o, &store);
  }
  void TearDown() override {
    if (!HasFailure()) fs::remove_all(dir_);
  }
  perennial::testing::CommandResult Summarize(const std::string& args) const {
    return RunCommand(ShellQuote(perennial::testing::PerennialBin().string()) + " summarize " + args);
  }
  std::string Map() const { return "--map " + ShellQuote(path_.string()); }

  fs::path dir_;
  fs::path path_;
};

TEST_F(SummarizeCliTest, BadBudgetOrMissingMapIsAClearError) {
  for (const std::string budget : {"0", "-5"}) {
    const auto r = Summarize(Map() + " --budget " + budget + " --quiet");
    EXPECT_EQ(r.exit_code, 1) << budget;
    EXPECT_NE(r.err.find("perennial: error: --budget must be a positive number"), std::string::npos)
        << r.err;
  }
  const auto missing = Summarize("--map " + ShellQuote((dir_ / "absent.db").string()) +
                                 " --budget 10 --quiet");
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_NE(missing.err.find("no map store at"), std::string::npos) << missing.err;
  const auto solver = Summarize(Map() + " --budget 10 --solver simplex --quiet");
  EXPECT_EQ(solver.exit_code, 1);
  EXPECT_NE(solver.err.find("unknown summarization solver 'simplex'"), std::string::npos) << solver.err;
  // Nothing was changed by the failed calls.
  EXPECT_EQ(map::MapStore::Open(path_, map::OpenMode::kReadOnly).version(), 3);
}

TEST_F(SummarizeCliTest, PrintsTheReportAndAppliesIt) {
  for (const std::string solver : {"cbc", "ipopt"}) {
    const int64_t budget = solver == "cbc" ? 3000 : 2000;
    const auto r = Summarize(Map() + " --budget " + std::to_string(budget) + " --solver " + solver +
                             " --time-limit 30 --quiet");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_TRUE(r.err.empty()) << "--quiet prints nothing on stderr: " << r.err;
    const nlohmann::json doc = nlohmann::json::parse(r.out);
    for (const char* key : {"kept", "removed", "objective", "bound", "gap", "seconds", "solver",
                            "status", "total_slack", "vertices_short", "version"}) {
      EXPECT_TRUE(doc.contains(key)) << key;
    }
    EXPECT_EQ(doc.at("solver").get<std::string>(), solver);
    EXPECT_EQ(doc.at("kept").get<int64_t>(), budget);
    EXPECT_EQ(doc.at("removed").get<int64_t>(), doc.at("landmarks_before").get<int64_t>() - budget);
    EXPECT_GE(doc.at("gap").get<double>(), 0.0);
    EXPECT_LE(doc.at("bound").get<double>(), doc.at("objective").get<double>());
    EXPECT_EQ(doc.at("version").get<int64_t>(), doc.at("version_before").get<int64_t>() + 1);
    const map::Map m = map::MapStore::Open(path_, map::OpenMode::kReadOnly).Load();
    EXPECT_EQ(static_cast<int64_t>(m.landmarks().size()), budget);
  }
  // At the budget already: nothing to do, the version stays.
  const auto r = Summarize(Map() + " --budget 2000 --quiet");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json doc = nlohmann::json::parse(r.out);
  EXPECT_EQ(doc.at("status").get<std::string>(), "under_budget");
  EXPECT_EQ(doc.at("removed").get<int64_t>(), 0);
  EXPECT_EQ(doc.at("version"), doc.at("version_before"));
}

}  // namespace
}  // namespace perennial::summarization
