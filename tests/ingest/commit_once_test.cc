// A commit is sent until answered and applied once:
//  - map::ApplyCommit under a commit id the map file recorded (the store applied it, then died
//    before answering) writes nothing and answers the version it made, also after the map moved
//    on and after the file was reopened; a commit whose change failed leaves no record; a rich
//    session computed on an old version under a new id is still refused as stale;
//  - service::CommitSender sends an unanswered commit again, whole and under its id, every
//    resend period and when a reader (a store that started) matched since, and stops once
//    answered.
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "perennial/dds/domain.h"
#include "perennial/dds/topic.h"
#include "perennial/dds/topics.h"
#include "perennial/map/commit.h"
#include "perennial/map/map_store.h"
#include "perennial/map/synthetic.h"
#include "perennial/service/commit_sender.h"
#include "perennial/testing/data.h"

namespace perennial {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

map::SyntheticMapOptions Small() {
  map::SyntheticMapOptions o;
  o.num_rich_sessions = 2;
  o.num_observation_sessions = 1;
  o.num_vertices = 60;
  o.num_landmarks = 600;
  return o;
}

map::WriteOptions Id(const std::string& id) {
  map::WriteOptions w;
  w.commit_id = id;
  return w;
}

class AppliedCommits : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = testing::TempDir("commit_once");
    path_ = dir_ / "map.db";
    store_.emplace(map::MapStore::Open(path_, map::OpenMode::kCreate));
  }
  size_t Sessions() const { return store_->Load().sessions().size(); }

  fs::path dir_;
  fs::path path_;
  std::optional<map::MapStore> store_;
  map::SyntheticMapGenerator gen_{Small()};
};

TEST_F(AppliedCommits, ACommitAppliedUnderItsIdIsAnsweredAsAppliedWithItsVersionAndNotAppliedAgain) {
  const map::Commit rich{0, gen_.RichSession(0)};
  const map::CommitOutcome first = map::ApplyCommit(*store_, rich, Id("ingest/1/0"));
  ASSERT_TRUE(first.applied) << first.reason;
  EXPECT_FALSE(first.already_applied);
  EXPECT_EQ(first.version, 1);
  const map::CommitOutcome again = map::ApplyCommit(*store_, rich, Id("ingest/1/0"));
  EXPECT_TRUE(again.applied);
  EXPECT_TRUE(again.already_applied);
  EXPECT_FALSE(again.stale);  // the map is past its base version, but it is not stale: it is in
  EXPECT_EQ(again.version, 1);
  EXPECT_EQ(store_->version(), 1);
  EXPECT_EQ(store_->Versions().size(), 2u);
  EXPECT_EQ(Sessions(), 1u);
}

TEST_F(AppliedCommits, AResendIsRecognisedAfterTheMapMovedOnAndAfterTheFileWasReopened) {
  map::SyntheticMapGenerator gen(Small());
  const map::RichSessionIds ids0 = store_->AddRichSession(gen.RichSession(0));
  gen.Committed(0, ids0);
  const map::RichSessionIds ids1 = store_->AddRichSession(gen.RichSession(1));
  gen.Committed(1, ids1);
  ASSERT_EQ(store_->version(), 2);
  const map::Commit marks{2, gen.ObservationSession(0)};
  ASSERT_TRUE(map::ApplyCommit(*store_, marks, Id("ingest/1/1")).applied);
  ASSERT_EQ(store_->version(), 3);
  // Another writer moves the map on.
  map::ObservationSessionInput other = gen.ObservationSession(0);
  other.session.name = "another writer";
  ASSERT_TRUE(map::ApplyCommit(*store_, map::Commit{3, other}, Id("other/1/0")).applied);
  ASSERT_EQ(Sessions(), 4u);

  // The store dies; the one after it opens the file and gets the resend.
  store_.reset();
  store_.emplace(map::MapStore::Open(path_, map::OpenMode::kOpenExisting));
  const map::CommitOutcome resent = map::ApplyCommit(*store_, marks, Id("ingest/1/1"));
  EXPECT_TRUE(resent.applied);
  EXPECT_TRUE(resent.already_applied);
  EXPECT_EQ(resent.version, 3);
  EXPECT_EQ(store_->version(), 4);
  EXPECT_EQ(Sessions(), 4u);
  // Without an id nothing is recognised: the marks commute and would be applied twice.
  const map::CommitOutcome anonymous = map::ApplyCommit(*store_, marks);
  EXPECT_TRUE(anonymous.applied);
  EXPECT_FALSE(anonymous.already_applied);
  EXPECT_EQ(Sessions(), 5u);
}

TEST_F(AppliedCommits, AStaleRichSessionUnderANewIdIsStillRefusedAndAFailedCommitLeavesNoRecord) {
  map::SyntheticMapGenerator gen(Small());
  const map::RichSessionIds ids0 = store_->AddRichSession(gen.RichSession(0));
  gen.Committed(0, ids0);
  store_->AddObservationSession(map::ObservationSessionInput{{"between", 0, 0, {}, ""}, {{ids0.landmarks.front(), 1}}});
  ASSERT_EQ(store_->version(), 2);
  // Prepared on version 1, sent after version 2: stale, and nothing recorded.
  const map::Commit rich{1, gen.RichSession(1)};
  const map::CommitOutcome stale = map::ApplyCommit(*store_, rich, Id("ingest/2/0"));
  EXPECT_FALSE(stale.applied);
  EXPECT_TRUE(stale.stale);
  EXPECT_FALSE(stale.already_applied);
  const map::CommitOutcome still = map::ApplyCommit(*store_, rich, Id("ingest/2/0"));
  EXPECT_TRUE(still.stale) << "a refused commit is not recorded as applied";
  EXPECT_EQ(store_->version(), 2);

  // A commit the store refuses as bad (a mark of a landmark the map never held, at its own base
  // version) throws, writes nothing, and is refused again when sent again.
  const map::Commit bad{2, map::ObservationSessionInput{{"bad", 0, 0, {}, ""}, {{map::LandmarkId(999999), 1}}}};
  EXPECT_THROW(map::ApplyCommit(*store_, bad, Id("ingest/2/1")), map::MissingLandmarkError);
  EXPECT_THROW(map::ApplyCommit(*store_, bad, Id("ingest/2/1")), map::MissingLandmarkError);
  EXPECT_EQ(store_->version(), 2);
}

TEST_F(AppliedCommits, ARemovalSentAgainIsAnsweredAsAppliedAndRemovesNothingMore) {
  const map::RichSessionIds ids0 = store_->AddRichSession(gen_.RichSession(0));
  const size_t before = store_->Load().landmarks().size();
  const map::Removal removal{{ids0.landmarks.begin(), ids0.landmarks.begin() + 10}, "summarization to a budget"};
  ASSERT_TRUE(map::ApplyCommit(*store_, map::Commit{1, removal}, Id("summarizer/1/0")).applied);
  const map::CommitOutcome again = map::ApplyCommit(*store_, map::Commit{1, removal}, Id("summarizer/1/0"));
  EXPECT_TRUE(again.applied);
  EXPECT_TRUE(again.already_applied);
  EXPECT_FALSE(again.stale);
  EXPECT_EQ(again.version, 2);
  EXPECT_EQ(store_->version(), 2);
  EXPECT_EQ(store_->Load().landmarks().size(), before - 10);
}

// The commit writer's side, against readers of the commit topic that play stores.
class Resend : public ::testing::Test {
 protected:
  void SetUp() override {
    dds::DomainOptions options;
    options.tag = "perennial-commit-once-" + std::to_string(::getpid()) + "-" +
                  std::to_string(::testing::UnitTest::GetInstance()->current_test_info()->line());
    domain_.emplace(options);
    participant_.emplace(*domain_);
    commit_topic_.emplace(*participant_, dds::topics::kMapCommit);
    result_topic_.emplace(*participant_, dds::topics::kMapCommitResult);
  }
  // A commit of a few chunks of 1 kB.
  map::Commit Marks() const {
    map::ObservationSessionInput marks;
    marks.session.name = "marks";
    for (int64_t i = 1; i <= 400; ++i) marks.marks.push_back({map::LandmarkId(i), 1});
    return map::Commit{0, marks};
  }
  // Spins `sender` (now: `now_ns`) until `reader` received `chunks` chunks of `id` in all.
  void ReceiveChunks(service::CommitSender& sender, dds::Reader<msg::CommitRequest>& reader, const std::string& id,
                     size_t chunks, int64_t now_ns, std::map<dds::Reader<msg::CommitRequest>*, size_t>& got) {
    const auto deadline = Clock::now() + std::chrono::seconds(20);
    while (got[&reader] < chunks) {
      ASSERT_LT(Clock::now(), deadline) << got[&reader] << " of " << chunks << " chunks";
      ASSERT_FALSE(sender.Spin().has_value());
      sender.Tick(now_ns);
      for (const msg::CommitRequest& c : reader.Take()) {
        ASSERT_EQ(c.commit_id, id);
        ++got[&reader];
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  }

  std::optional<dds::Domain> domain_;
  std::optional<dds::Participant> participant_;
  std::optional<dds::Topic<msg::CommitRequest>> commit_topic_;
  std::optional<dds::Topic<msg::CommitResult>> result_topic_;
};

TEST_F(Resend, AnUnansweredCommitIsSentAgainEveryPeriodAndToAStoreThatStartedUntilAnswered) {
  dds::Reader<msg::CommitRequest> first(*participant_, *commit_topic_);
  service::CommitSender sender(*participant_, "writer", 1024, /*resend_s=*/0.5);
  const std::string id = sender.Send("m", Marks());
  std::map<dds::Reader<msg::CommitRequest>*, size_t> got;
  // The whole commit once; its count from the chunks.
  size_t count = 0;
  {
    const auto deadline = Clock::now() + std::chrono::seconds(20);
    while (count == 0 || got[&first] < count) {
      ASSERT_LT(Clock::now(), deadline);
      sender.Spin();
      sender.Tick(0);
      for (const msg::CommitRequest& c : first.Take()) {
        ASSERT_EQ(c.commit_id, id);
        count = c.payload.count;
        ++got[&first];
      }
    }
  }
  ASSERT_GT(count, 1u);
  // Within the period, nothing more.
  sender.Tick(400'000'000);
  sender.Spin();
  EXPECT_TRUE(first.Take().empty());
  EXPECT_EQ(sender.resends(), 0u);
  // Past it, the whole commit again, under the same id.
  ReceiveChunks(sender, first, id, 2 * count, 600'000'000, got);
  if (HasFatalFailure()) return;
  EXPECT_EQ(sender.resends(), 1u);

  // A store starts: its reader matched after the chunks went out; it gets them all.
  dds::Reader<msg::CommitRequest> second(*participant_, *commit_topic_);
  ReceiveChunks(sender, second, id, count, 600'000'000, got);
  if (HasFatalFailure()) return;
  EXPECT_EQ(sender.resends(), 2u);

  // Answered: no more resends.
  dds::Writer<msg::CommitResult> results(*participant_, *result_topic_);
  ASSERT_TRUE(results.WaitForReaders(1, std::chrono::seconds(20)));
  msg::CommitResult r;
  r.commit_id = id;
  r.accepted = true;
  r.map_version = 1;
  results.Write(r);
  std::optional<msg::CommitResult> answer;
  const auto deadline = Clock::now() + std::chrono::seconds(20);
  while (!answer) {
    ASSERT_LT(Clock::now(), deadline);
    answer = sender.Spin();
  }
  EXPECT_FALSE(sender.busy());
  sender.Tick(10'000'000'000);
  sender.Tick(20'000'000'000);
  sender.Spin();
  EXPECT_EQ(sender.resends(), 2u);
  first.Take();
  second.Take();
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  EXPECT_TRUE(first.Take().empty());
  EXPECT_TRUE(second.Take().empty());
}

}  // namespace
}  // namespace perennial
