#pragma once
// The summarizer (cloud side): brings the map back to a landmark budget when an ingest asks,
// after a rich session.
//
//   in   summarization requests, map versions and map chunks (its replica of the map), commit
//        results
//   out  summarization results, commit requests (removals), map requests
//
// Requests are handled one at a time, in arrival order. A request waits until the replica holds
// at least the version it names (the ingest's session), then the ILP is solved on the replica's
// map (summarization::Summarize; it blocks the service while it runs, up to the request's time
// limit) and the removal sent to the map store as a commit on that version
// (summarization::RemovalCommit). A removal the store refuses as stale (another writer came
// between) is solved again on the map the replica then holds, up to max_attempts. The result
// carries the report `perennial summarize` prints (summarization::SummaryJson) and the map version
// after the removal; a map within the budget is answered at once, without a commit. A removal
// unanswered is sent again (service::CommitSender: when a map store started since, and every
// commit_resend_s) until commit_timeout_s; the store applies it once.
#include <cstdint>
#include <deque>
#include <memory>
#include <optional>
#include <string>

#include "perennial/dds/topics.h"
#include "perennial/service/commit_sender.h"
#include "perennial/service/map_replica.h"
#include "perennial/service/node.h"
#include "perennial/summarization/summarizer.h"

namespace perennial::services {

struct SummarizerServiceOptions {
  // The ILP's settings; budget, solver and time limit come with each request.
  summarization::SummarizerOptions summarizer;
  int max_attempts = 3;
  uint64_t commit_chunk_bytes = 60000;
  double commit_timeout_s = 300.0;
  double commit_resend_s = 30.0;  // a removal unanswered this long is sent again
};

class SummarizerService : public service::Node {
 public:
  SummarizerService(const dds::Participant& participant, const std::string& name);
  ~SummarizerService() override;

  std::string EffectiveOptions() const override;
  nlohmann::json Detail() const override;
  void Tick(int64_t now_ns) override;

 protected:
  void OnConfigure(YamlFields& fields) override;
  size_t OnSpin() override;

 private:
  struct Io;
  struct Job {
    msg::SummarizeRequest request;
    uint64_t wait_version = 0;  // the replica must reach it before solving
    int attempts = 0;
    bool committing = false;
    summarization::SummarizationResult result;
    size_t landmarks_before = 0;
    std::optional<int64_t> deadline_ns;
  };

  bool Step();
  void Solve();
  void OnCommitResult(const msg::CommitResult& result);
  void Answer(bool ok, uint64_t map_version, const std::string& result_json, const std::string& error);

  SummarizerServiceOptions options_;
  std::unique_ptr<Io> io_;
  std::unique_ptr<service::MapReplica> replica_;
  std::unique_ptr<service::CommitSender> commits_;
  std::deque<msg::SummarizeRequest> queue_;
  std::optional<Job> job_;
  int64_t now_ns_ = 0;
  uint64_t summaries_ = 0;
  uint64_t failures_ = 0;
  uint64_t stale_redone_ = 0;
};

}  // namespace perennial::services
