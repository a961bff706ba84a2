// The ingest of returned sorties on the simulator's quick scenario: the main job's sequence (five
// sorties in time order with a budget of 12,000: the first session, three observation sessions,
// the night a rich session summarized back to 12,000), the same figures from `perennial ingest`,
// and the steps that another writer's commit made stale prepared again.
#include "perennial/ingest/ingest.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "perennial/common/error.h"
#include "perennial/map/invariants.h"
#include "perennial/map/map_store.h"
#include "perennial/testing/command.h"
#include "perennial/testing/data.h"
#include "perennial/testing/suite_set_up.h"
#include "quick_scenario.h"

namespace perennial::ingest {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using testing::RunCommand;
using testing::ShellQuote;

constexpr uint64_t kBudget = 12000;  // the main job's (deploy/run.sh)

IngestOptions Options(std::optional<uint64_t> budget) {
  IngestOptions o;
  o.budget = budget;
  o.summarization.time_limit_s = 30.0;
  return o;
}

// Another writer's commit: an observation session that marks the map's first landmark.
void CommitFromAnotherWriter(const fs::path& path) {
  map::MapStore other = map::MapStore::Open(path, map::OpenMode::kOpenExisting);
  const map::Map m = other.Load({.check_invariants = false});
  map::ObservationSessionInput input;
  input.session.name = "another writer";
  input.marks.push_back({m.landmarks().front().id, 1});
  other.AddObservationSession(input);
}

// The quick scenario simulated, and its five sorties ingested in time order, once per suite.
class QuickScenario : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    set_up_.Run([] {
      dir_ = new fs::path(fs::temp_directory_path() / ("perennial_ingest_" + std::to_string(::getpid())));
      fs::remove_all(*dir_);
      fs::create_directories(*dir_);
      testing::SimulateQuick(Sim());
      results_ = new std::vector<IngestResult>;
      for (const fs::path& sortie : Sorties()) {
        results_->push_back(IngestFile(*dir_ / "grown.db", sortie, Options(kBudget)));
      }
    });
  }
  static void TearDownTestSuite() {
    if (dir_ != nullptr) fs::remove_all(*dir_);
    delete dir_;
    delete results_;
    dir_ = nullptr;
    results_ = nullptr;
  }
  void SetUp() override { set_up_.Check(); }

  static fs::path Sim() { return *dir_ / "sim"; }
  // The sorties in time order (their names start with their index).
  static std::vector<fs::path> Sorties() { return testing::SortiesThroughTheFirstNight(Sim()); }
  // A map of the first 40 midday frames.
  static fs::path SmallMap(const std::string& name) {
    IngestOptions o = Options(std::nullopt);
    o.update.frames = io::ParseFrameSlice("0:40");
    const fs::path path = *dir_ / name;
    IngestFile(path, Sorties().front(), o);
    return path;
  }

  static testing::SuiteSetUp set_up_;
  static fs::path* dir_;
  static std::vector<IngestResult>* results_;
};
testing::SuiteSetUp QuickScenario::set_up_;
fs::path* QuickScenario::dir_ = nullptr;
std::vector<IngestResult>* QuickScenario::results_ = nullptr;

TEST_F(QuickScenario, FiveSortiesGrowAMapThatTheBudgetBringsBackTo12000) {
  const std::vector<IngestResult>& r = *results_;
  ASSERT_EQ(r.size(), 5u);
  // Midday starts the map; afternoon, late afternoon and dusk are covered; the night is not.
  const std::vector<mapping::UpdateKind> kinds = {mapping::UpdateKind::kFirst, mapping::UpdateKind::kObservation,
                                                  mapping::UpdateKind::kObservation, mapping::UpdateKind::kObservation,
                                                  mapping::UpdateKind::kRich};
  for (size_t i = 0; i < r.size(); ++i) {
    EXPECT_EQ(r[i].update.decision.kind, kinds[i]) << i << ": " << r[i].update.decision.reason;
    EXPECT_TRUE(r[i].update.committed);
    EXPECT_EQ(r[i].update_attempts, 1);
    EXPECT_EQ(r[i].update.version, static_cast<map::MapVersion>(i + 1));
  }
  // The first session (11,110 landmarks: the facades' repeated windows break some tracks, so
  // there are more and shorter ones than the 8,859 of a world without aliasing, and the cameras'
  // calibration error moves some points past the triangulation's checks) is within the budget:
  // summarized, nothing removed.
  EXPECT_EQ(r[0].update.landmarks_added, 11110u);
  ASSERT_TRUE(r[0].summary.has_value());
  EXPECT_EQ(r[0].summary->result.status, summarization::SummaryStatus::kUnderBudget);
  EXPECT_FALSE(r[0].summary->applied);
  EXPECT_EQ(r[0].version, 1);
  // Observation sessions are never summarized and add no landmark.
  for (size_t i = 1; i <= 3; ++i) {
    EXPECT_FALSE(r[i].summary.has_value()) << i;
    EXPECT_EQ(r[i].landmarks_total, 11110u) << i;
    EXPECT_GT(r[i].update.landmarks_reobserved, 0u) << i;
  }
  // The night adds its own landmarks and the summarization removes what exceeds the budget.
  const IngestResult& night = r[4];
  EXPECT_GT(night.update.landmarks_added, 0u);
  EXPECT_EQ(night.update.landmarks_total, 11110u + night.update.landmarks_added);
  ASSERT_TRUE(night.summary.has_value());
  EXPECT_TRUE(night.summary->applied);
  EXPECT_EQ(night.summary->landmarks_before, night.update.landmarks_total);
  EXPECT_EQ(night.summary->version_before, 5);
  EXPECT_EQ(night.summary->result.kept.size(), kBudget);
  EXPECT_EQ(night.summary->result.removed.size(), night.update.landmarks_total - kBudget);
  EXPECT_EQ(night.landmarks_total, kBudget);
  EXPECT_EQ(night.version, 6);
  const map::Map m = map::MapStore::Open(*dir_ / "grown.db", map::OpenMode::kReadOnly).Load();
  EXPECT_EQ(m.landmarks().size(), kBudget);
  EXPECT_EQ(m.version(), 6);
  EXPECT_EQ(m.sessions().size(), 5u);
}

TEST_F(QuickScenario, TheCommandPrintsTheSameFigures) {
  const fs::path map = *dir_ / "cli.db";
  const std::vector<fs::path> sorties = Sorties();
  for (size_t i = 0; i < sorties.size(); ++i) {
    const auto out = RunCommand(ShellQuote(testing::PerennialBin().string()) + " ingest --quiet --map " +
                                ShellQuote(map.string()) + " --sortie " + ShellQuote(sorties[i].string()) +
                                " --budget " + std::to_string(kBudget) + " --time-limit 30");
    ASSERT_EQ(out.exit_code, 0) << out.err;
    EXPECT_TRUE(out.err.empty()) << "--quiet printed: " << out.err;
    const json printed = json::parse(out.out);
    EXPECT_EQ(printed.at("map"), map.string());
    EXPECT_EQ(testing::ReportFigures(printed), testing::ReportFigures(IngestJson((*results_)[i], "grown.db")))
        << sorties[i];
  }
  const json night = testing::ReportFigures(IngestJson(results_->back(), ""));
  EXPECT_EQ(night.at("kind"), "rich");
  EXPECT_EQ(night.at("landmarks_total"), kBudget);
  EXPECT_EQ(night.at("session_version"), 5);
  EXPECT_EQ(night.at("version"), 6);
  EXPECT_EQ(night.at("summarization").at("kept"), kBudget);
  EXPECT_EQ(night.at("summarization").at("version_before"), 5);
  EXPECT_EQ(night.at("summarization").at("version"), 6);
}

// Another writer commits while the night is being ingested, once before its rich session is
// committed and once before the summarization's removal is: each is refused as stale and
// prepared again on the map as it is then.
TEST_F(QuickScenario, StepsThatAnotherWriterMadeStaleArePreparedAgain) {
  const fs::path path = SmallMap("stale.db");
  map::MapStore store = map::MapStore::Open(path, map::OpenMode::kOpenExisting);
  const map::MapVersion before = store.version();
  const size_t landmarks = store.Load().landmarks().size();
  IngestOptions o = Options(landmarks);
  o.update.frames = io::ParseFrameSlice("0:40");
  std::vector<std::string> interrupt = {"commit session", "remove landmarks"};
  std::string last_phase;
  o.update.progress = [&](std::string_view phase, uint64_t, uint64_t) {
    // A step begins before its transaction does.
    const auto it = std::find(interrupt.begin(), interrupt.end(), phase);
    if (phase != last_phase && it != interrupt.end()) {
      interrupt.erase(it);
      CommitFromAnotherWriter(path);
    }
    last_phase = phase;
  };
  const IngestResult r = Ingest(store, Sorties().back(), o);
  EXPECT_TRUE(interrupt.empty());
  ASSERT_EQ(r.update.decision.kind, mapping::UpdateKind::kRich);
  EXPECT_EQ(r.update_attempts, 2);
  EXPECT_EQ(r.update.base_version, before + 1);
  EXPECT_EQ(r.update.version, before + 2);
  ASSERT_TRUE(r.summary.has_value());
  EXPECT_EQ(r.summary->attempts, 2);
  EXPECT_EQ(r.summary->version_before, before + 3);
  EXPECT_EQ(r.version, before + 4);
  EXPECT_EQ(r.landmarks_total, landmarks);
  const map::Map m = store.Load();
  map::CheckInvariants(m);
  EXPECT_EQ(m.landmarks().size(), landmarks);
  EXPECT_EQ(m.version(), before + 4);
  EXPECT_EQ(m.sessions().size(), 4u);  // midday, the night and the other writer's two
}

void ExpectSameMap(const fs::path& got, const fs::path& want, const std::string& what) {
  const std::string difference = map::FirstDifference(map::ReadStoredContent(got), map::ReadStoredContent(want));
  EXPECT_TRUE(difference.empty()) << what << ": " << difference;
}

// An ingest under a commit id that died after committing its session (here: the same ingest
// without the budget, which stops there) is finished by the next run: it finds its session
// committed, only summarizes, and the map ends as an uninterrupted ingest leaves it; a third run
// finds both steps committed and writes nothing. Without the id the same ingest adds the night
// again: the id is what keeps it out.
TEST_F(QuickScenario, AnIngestRunAgainDoesWhatIsLeftAndNothingTwice) {
  const fs::path resumed = SmallMap("resumed.db");
  const fs::path straight = *dir_ / "straight.db";
  fs::copy_file(resumed, straight);
  const size_t landmarks = map::MapStore::Open(straight, map::OpenMode::kReadOnly).Load().landmarks().size();
  const fs::path night = Sorties().back();
  IngestOptions o = Options(landmarks);
  o.update.frames = io::ParseFrameSlice("0:40");
  o.commit_id = SortieCommitId(night, "0:40");
  const IngestResult uninterrupted = IngestFile(straight, night, o);
  ASSERT_EQ(uninterrupted.update.decision.kind, mapping::UpdateKind::kRich);
  ASSERT_TRUE(uninterrupted.summary.has_value() && uninterrupted.summary->applied)
      << "the night should add landmarks that the budget removes again";
  EXPECT_FALSE(uninterrupted.session_resumed);
  EXPECT_FALSE(uninterrupted.summary_resumed);

  IngestOptions died = o;
  died.budget.reset();
  const IngestResult session_only = IngestFile(resumed, night, died);
  ASSERT_EQ(session_only.update.version, uninterrupted.update.version);

  const IngestResult finished = IngestFile(resumed, night, o);
  EXPECT_TRUE(finished.session_resumed);
  EXPECT_FALSE(finished.summary_resumed);
  EXPECT_EQ(finished.update.decision.kind, mapping::UpdateKind::kRich);
  EXPECT_EQ(finished.update.version, uninterrupted.update.version);
  ASSERT_TRUE(finished.summary.has_value());
  EXPECT_EQ(finished.version, uninterrupted.version);
  EXPECT_EQ(finished.landmarks_total, landmarks);
  ExpectSameMap(resumed, straight, "the ingest finished by a second run");

  const IngestResult again = IngestFile(resumed, night, o);
  EXPECT_TRUE(again.session_resumed);
  EXPECT_TRUE(again.summary_resumed);
  EXPECT_FALSE(again.summary.has_value());
  EXPECT_EQ(again.version, uninterrupted.version);
  EXPECT_EQ(again.landmarks_total, landmarks);
  ExpectSameMap(resumed, straight, "a third run of a finished ingest");

  IngestOptions anonymous = o;
  anonymous.commit_id.clear();
  const IngestResult twice = IngestFile(resumed, night, anonymous);
  EXPECT_FALSE(twice.session_resumed);
  EXPECT_EQ(twice.update.version, uninterrupted.version + 1);
}

// The commit id names the content and the frames, not the file's name.
TEST_F(QuickScenario, TheSortieCommitIdNamesTheContentAndTheFrames) {
  const fs::path night = Sorties().back();
  const fs::path copy = *dir_ / "renamed.mcap";
  fs::copy_file(night, copy, fs::copy_options::overwrite_existing);
  EXPECT_EQ(SortieCommitId(copy), SortieCommitId(night));
  EXPECT_NE(SortieCommitId(night, "0:40"), SortieCommitId(night));
  EXPECT_NE(SortieCommitId(Sorties().front()), SortieCommitId(night));
  EXPECT_EQ(SortieCommitId(night).rfind("ingest/" + std::to_string(fs::file_size(night)) + "-", 0), 0u)
      << SortieCommitId(night);
  EXPECT_THROW(SortieCommitId(*dir_ / "missing.mcap"), NotFoundError);
}

TEST_F(QuickScenario, AMapThatKeepsMovingIsAnError) {
  const fs::path path = SmallMap("moving.db");
  map::MapStore store = map::MapStore::Open(path, map::OpenMode::kOpenExisting);
  const map::MapVersion before = store.version();
  IngestOptions o = Options(std::nullopt);
  o.update.frames = io::ParseFrameSlice("0:40");
  o.max_attempts = 2;
  std::string last_phase;
  o.update.progress = [&](std::string_view phase, uint64_t, uint64_t) {
    if (phase == "commit session" && phase != last_phase) CommitFromAnotherWriter(path);
    last_phase = phase;
  };
  try {
    Ingest(store, Sorties().back(), o);
    ADD_FAILURE() << "a rich session stale at every attempt was taken";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("2 sessions"), std::string::npos) << e.what();
  }
  // Only the other writer's sessions were committed.
  EXPECT_EQ(store.version(), before + 2);
}

TEST(IngestOptions, BadOptionsAreRefused) {
  std::string why;
  IngestOptions o;
  EXPECT_TRUE(o.Check(&why)) << why;
  o.budget = 0;
  EXPECT_FALSE(o.Check(&why));
  EXPECT_NE(why.find("budget"), std::string::npos) << why;
  o.budget = 100;
  EXPECT_TRUE(o.Check(&why)) << why;
  o.summarization.time_limit_s = 0.0;
  EXPECT_FALSE(o.Check(&why));
  EXPECT_NE(why.find("time_limit_s"), std::string::npos) << why;
  // Without a budget the summarization's options do not matter.
  o.budget.reset();
  EXPECT_TRUE(o.Check(&why)) << why;
  o.update.threshold_m = 0.0;
  EXPECT_FALSE(o.Check(&why));
  EXPECT_NE(why.find("threshold_m"), std::string::npos) << why;
  o = IngestOptions{};
  o.max_attempts = 0;
  EXPECT_FALSE(o.Check(&why));
  EXPECT_THROW(IngestFile("/nonexistent/map.db", "/nonexistent/sortie.mcap", o), InputError);
  // The summarization runs with the budget and the update's progress.
  o = IngestOptions{};
  o.budget = 1234;
  o.update.progress = [](std::string_view, uint64_t, uint64_t) {};
  const summarization::SummarizerOptions s = o.Summarization();
  EXPECT_EQ(s.problem.budget, 1234u);
  EXPECT_TRUE(static_cast<bool>(s.progress));
}

}  // namespace
}  // namespace perennial::ingest
