// Summaries committed to a real map store: one new version, exactly the budget left, invariants
// intact, and a summarize killed inside its transaction leaves the previous version; the removal
// as a commit, refused as stale once another writer moved the map on and summarized again.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "perennial/common/error.h"
#include "perennial/map/commit.h"
#include "perennial/map/invariants.h"
#include "perennial/map/map_store.h"
#include "perennial/map/synthetic.h"
#include "perennial/summarization/summarizer.h"
#include "perennial/testing/data.h"

namespace perennial::summarization {
namespace {

namespace fs = std::filesystem;
using map::MapStore;
using map::OpenMode;

class SummarizationStoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = perennial::testing::TempDir("summarization_store");
    path_ = dir_ / "map.db";
    map::SyntheticMapOptions o;
    o.num_rich_sessions = 2;
    o.num_observation_sessions = 1;
    o.num_vertices = 600;
    o.num_landmarks = 12000;
    MapStore store = MapStore::Open(path_, OpenMode::kCreate);
    map::WriteSyntheticMap(o, &store);
  }
  void TearDown() override {
    if (!HasFailure()) fs::remove_all(dir_);
  }

  static SummarizerOptions Options(uint64_t budget) {
    SummarizerOptions o;
    o.problem.budget = budget;
    o.time_limit_s = 30.0;
    return o;
  }

  fs::path dir_;
  fs::path path_;
};

TEST_F(SummarizationStoreTest, AppliedSummaryIsOneNewVersionWithExactlyTheBudget) {
  MapStore store = MapStore::Open(path_, OpenMode::kOpenExisting);
  const map::MapVersion before = store.version();
  const map::Map m = store.Load();
  ASSERT_EQ(m.landmarks().size(), 12000u);
  const SummarizationResult r = Summarize(m, Options(5000));
  ASSERT_EQ(r.kept.size(), 5000u);
  ASSERT_EQ(r.removed.size(), 7000u);
  EXPECT_EQ(r.map_version, before);

  const map::MapVersion after = ApplySummary(r, &store);
  EXPECT_EQ(after, before + 1);
  EXPECT_EQ(store.version(), after);
  const std::vector<map::VersionRecord> versions = store.Versions();
  ASSERT_FALSE(versions.empty());
  const std::string& description = versions.back().description;
  EXPECT_NE(description.find("cbc"), std::string::npos) << description;
  EXPECT_NE(description.find("budget 5000"), std::string::npos) << description;
  EXPECT_NE(description.find("objective"), std::string::npos) << description;

  const map::Map summarized = MapStore::Open(path_, OpenMode::kReadOnly).Load({.check_invariants = false});
  map::CheckInvariants(summarized);
  EXPECT_EQ(summarized.landmarks().size(), 5000u);
  for (const map::LandmarkId id : r.removed) ASSERT_EQ(summarized.FindLandmark(id), nullptr);
  for (const map::LandmarkId id : r.kept) ASSERT_NE(summarized.FindLandmark(id), nullptr);
  // Vertices and sessions stay; only landmarks and their observations and marks go.
  EXPECT_EQ(summarized.vertices().size(), m.vertices().size());
  EXPECT_EQ(summarized.sessions().size(), m.sessions().size());
  EXPECT_LT(summarized.observations().size(), m.observations().size());

  // The same summary again is stale: the store has moved on.
  EXPECT_THROW(ApplySummary(r, &store), InputError);
  // Summarizing the summarized map to the same budget removes nothing.
  const SummarizationResult again = Summarize(summarized, Options(5000));
  EXPECT_EQ(again.status, SummaryStatus::kUnderBudget);
  EXPECT_EQ(ApplySummary(again, &store), after);
}

TEST_F(SummarizationStoreTest, IpoptSummaryAppliesToo) {
  MapStore store = MapStore::Open(path_, OpenMode::kOpenExisting);
  SummarizerOptions o = Options(4000);
  o.solver = SummarizerSolver::kIpopt;
  const SummarizationResult r = Summarize(store.Load(), o);
  ASSERT_EQ(r.kept.size(), 4000u);
  ApplySummary(r, &store);
  const map::Map summarized = store.Load();  // checks the invariants
  EXPECT_EQ(summarized.landmarks().size(), 4000u);
  EXPECT_NE(store.Versions().back().description.find("ipopt"), std::string::npos);
}

// A summarize killed inside its RemoveLandmarks transaction leaves the previous version intact.
TEST_F(SummarizationStoreTest, KilledSummarizeLeavesPreviousVersion) {
  map::MapVersion before = 0;
  {
    const MapStore store = MapStore::Open(path_, OpenMode::kReadOnly);
    before = store.version();
  }
  int ready[2];
  int hold[2];
  ASSERT_EQ(pipe(ready), 0);
  ASSERT_EQ(pipe(hold), 0);
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    close(ready[0]);
    close(hold[1]);
    try {
      MapStore store = MapStore::Open(path_, OpenMode::kOpenExisting);
      const SummarizationResult r = Summarize(store.Load(), Options(3000));
      map::WriteOptions w;
      w.progress_every = 100;
      w.progress = [&](const map::WriteProgress& p) {
        if (std::string(p.phase) == "remove" && p.done >= p.total / 2) {
          const char c = 'x';
          if (write(ready[1], &c, 1) != 1) _exit(3);
          char ignored;
          // Wait here to be killed (the parent never writes): the kill lands mid-transaction.
          while (read(hold[0], &ignored, 1) != 0) {
          }
          _exit(4);
        }
      };
      ApplySummary(r, &store, w);
    } catch (...) {
      _exit(5);
    }
    _exit(6);  // the transaction must not complete
  }
  close(ready[1]);
  close(hold[0]);
  char c = 0;
  const ssize_t got = read(ready[0], &c, 1);
  ASSERT_EQ(got, 1) << "the summarizer died before reaching the middle of its removal";
  ASSERT_EQ(kill(child, SIGKILL), 0);
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  EXPECT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL);
  close(ready[0]);
  close(hold[1]);

  {
    const MapStore store = MapStore::Open(path_, OpenMode::kReadOnly);
    EXPECT_EQ(store.version(), before);
    store.CheckIntegrity();
    const map::Map m = store.Load();  // checks the invariants
    EXPECT_EQ(m.landmarks().size(), 12000u);
  }
  // The store is writable again and the summary can be committed now.
  MapStore store = MapStore::Open(path_, OpenMode::kOpenExisting);
  const SummarizationResult r = Summarize(store.Load(), Options(3000));
  EXPECT_EQ(ApplySummary(r, &store), before + 1);
  EXPECT_EQ(store.Load().landmarks().size(), 3000u);
}

// Another writer's commit: an observation session that marks the map's first landmark.
void CommitFromAnotherWriter(const fs::path& path) {
  MapStore other = MapStore::Open(path, OpenMode::kOpenExisting);
  const map::Map m = other.Load({.check_invariants = false});
  map::ObservationSessionInput input;
  input.session.name = "another writer";
  input.marks.push_back({m.landmarks().front().id, 1});
  other.AddObservationSession(input);
}

TEST_F(SummarizationStoreTest, TheRemovalIsACommitOnTheVersionItWasComputedOn) {
  MapStore store = MapStore::Open(path_, OpenMode::kOpenExisting);
  const SummarizationResult r = Summarize(store.Load(), Options(5000));
  const map::Commit commit = RemovalCommit(r);
  EXPECT_EQ(commit.base_version, r.map_version);
  const auto* removal = std::get_if<map::Removal>(&commit.change);
  ASSERT_NE(removal, nullptr);
  EXPECT_EQ(removal->landmarks, r.removed);
  EXPECT_EQ(removal->description, SummaryDescription(r));
  // Once another writer has moved the map on, it is refused as stale and nothing is removed.
  CommitFromAnotherWriter(path_);
  const map::CommitOutcome outcome = map::ApplyCommit(store, commit);
  EXPECT_FALSE(outcome.applied);
  EXPECT_TRUE(outcome.stale);
  EXPECT_EQ(store.Load().landmarks().size(), 12000u);
}

TEST_F(SummarizationStoreTest, SummarizeStoreCommitsTheRemovalAndReportsItsSteps) {
  MapStore store = MapStore::Open(path_, OpenMode::kOpenExisting);
  const map::MapVersion before = store.version();
  std::vector<std::string> steps;
  uint64_t removed_reported = 0;
  SummarizerOptions o = Options(5000);
  o.progress = [&](std::string_view phase, uint64_t done, uint64_t total) {
    if (steps.empty() || steps.back() != phase) steps.emplace_back(phase);
    if (phase == "remove landmarks") {
      EXPECT_EQ(total, 7000u);
      removed_reported = done;
    }
  };
  const StoreSummary s = SummarizeStore(store, o);
  EXPECT_TRUE(s.applied);
  EXPECT_EQ(s.attempts, 1);
  EXPECT_EQ(s.landmarks_before, 12000u);
  EXPECT_EQ(s.version_before, before);
  EXPECT_EQ(s.result.map_version, before);
  EXPECT_EQ(s.version, before + 1);
  EXPECT_EQ(s.result.kept.size(), 5000u);
  EXPECT_EQ(store.Load().landmarks().size(), 5000u);
  EXPECT_EQ(steps, (std::vector<std::string>{"load map.db", "summarize (cbc)", "remove landmarks"}));
  EXPECT_EQ(removed_reported, 7000u);
  const nlohmann::json j = SummaryJson(s);
  EXPECT_EQ(j.at("landmarks_before"), 12000);
  EXPECT_EQ(j.at("kept"), 5000);
  EXPECT_EQ(j.at("removed"), 7000);
  EXPECT_EQ(j.at("version_before"), before);
  EXPECT_EQ(j.at("version"), before + 1);
  EXPECT_EQ(j.at("status"), "optimal");
  // Within the budget now: nothing to remove, no new version.
  const StoreSummary again = SummarizeStore(store, o);
  EXPECT_EQ(again.result.status, SummaryStatus::kUnderBudget);
  EXPECT_FALSE(again.applied);
  EXPECT_EQ(again.version, before + 1);
  EXPECT_EQ(store.version(), before + 1);
}

TEST_F(SummarizationStoreTest, ADryRunOnAReadOnlyStoreChangesNothing) {
  MapStore store = MapStore::Open(path_, OpenMode::kReadOnly);
  const map::MapVersion before = store.version();
  StoreSummaryOptions dry;
  dry.apply = false;
  const StoreSummary s = SummarizeStore(store, Options(5000), dry);
  EXPECT_FALSE(s.applied);
  EXPECT_EQ(s.result.removed.size(), 7000u);
  EXPECT_EQ(s.version, before);
  EXPECT_EQ(store.version(), before);
  EXPECT_EQ(store.Load().landmarks().size(), 12000u);
}

// Another writer commits between the load and the removal: the removal, chosen for the map that
// was loaded, is refused as stale and the map as it is then is summarized again.
TEST_F(SummarizationStoreTest, AStaleRemovalIsSummarizedAgainOnTheCurrentMap) {
  MapStore store = MapStore::Open(path_, OpenMode::kOpenExisting);
  const map::MapVersion before = store.version();
  int interruptions = 1;
  std::string last_phase;
  SummarizerOptions o = Options(5000);
  o.progress = [&](std::string_view phase, uint64_t, uint64_t) {
    // The step begins before the removal's transaction does.
    if (phase == "remove landmarks" && last_phase != phase && interruptions-- > 0) CommitFromAnotherWriter(path_);
    last_phase = phase;
  };
  const StoreSummary s = SummarizeStore(store, o);
  EXPECT_TRUE(s.applied);
  EXPECT_EQ(s.attempts, 2);
  EXPECT_EQ(s.version_before, before + 1);
  EXPECT_EQ(s.result.map_version, before + 1);
  EXPECT_EQ(s.version, before + 2);
  const map::Map m = store.Load();
  EXPECT_EQ(m.landmarks().size(), 5000u);
  EXPECT_EQ(m.sessions().size(), 4u);

  // A map that moves on before every attempt: an error after max_attempts, nothing removed.
  MapStore fresh = MapStore::Open(path_, OpenMode::kOpenExisting);
  interruptions = 100;
  o.problem.budget = 3000;
  StoreSummaryOptions twice;
  twice.max_attempts = 2;
  EXPECT_THROW(SummarizeStore(fresh, o, twice), Error);
  EXPECT_EQ(fresh.Load().landmarks().size(), 5000u);
  EXPECT_EQ(fresh.version(), before + 4);
  twice.max_attempts = 0;
  EXPECT_THROW(SummarizeStore(fresh, o, twice), InputError);
}

}  // namespace
}  // namespace perennial::summarization
