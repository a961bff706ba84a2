#pragma once
// The ingest (cloud side): returned vehicles' sorties, uploaded in chunks, become map updates.
//
//   in   sortie chunks (partitions `partitions`, default every vehicle), map versions and map
//        chunks (its replica of the map), commit results, summarization results
//   out  upload statuses (latched per upload, in the vehicle's partition), commit requests,
//        summarization requests, map requests
//
// An upload's chunks go to the spool (upload_spool.h) as they arrive, so a restarted ingest keeps
// them; its status lists the chunks still missing and is published when the first chunk comes,
// every status_period_s while chunks keep coming, on every change of state, and for every spooled
// upload when the ingest starts (a vehicle that reconnects learns what to resend). A whole and
// checked sortie is ingested, one at a time in upload order: mapping::PrepareUpdate on the replica
// (it blocks the service while it runs, seconds to minutes; ingests scale by instances, which must
// then split the vehicles by partitions), the commit sent to the map store, a rich session that
// the store refuses as stale prepared again on the map the replica then holds (up to
// max_attempts), and after a committed rich session with a budget, a SummarizeRequest to the
// summarizer. The status then becomes committed with the report `perennial ingest` prints
// (ingest::IngestJson; "summarization" is the summarizer's report), or failed with the reason.
//
// A commit unanswered is sent again (service::CommitSender: when a map store started since, and
// every commit_resend_s) until commit_timeout_s after it was first sent; the store applies it
// once, so a store that died while the commit was in flight loses nothing and commits nothing
// twice. A commit the ingest had sent when it died may have gone through: a restarted ingest that finds
// the session in the map does not commit it again (the upload fails with that reason, since its
// report was lost).
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "perennial/dds/topics.h"
#include "perennial/ingest/ingest.h"
#include "perennial/service/commit_sender.h"
#include "perennial/service/map_replica.h"
#include "perennial/service/node.h"
#include "upload_spool.h"

namespace perennial::services {

struct IngestServiceOptions {
  std::string spool;  // default: $STATE_DIRECTORY/spool-<name>, else <tmp>/perennial-spool-<name>
  std::vector<std::string> partitions = {"vehicle/*"};
  ingest::IngestOptions ingest;
  uint64_t commit_chunk_bytes = 60000;
  double commit_timeout_s = 300.0;     // for the store's answer to a commit
  double commit_resend_s = 30.0;       // a commit unanswered this long is sent again
  double summarize_timeout_s = 900.0;  // for the summarizer's answer
  double status_period_s = 1.0;        // statuses of uploads that are receiving chunks
  bool keep_sorties = false;           // keep a committed sortie's file in the spool
};

class IngestService : public service::Node {
 public:
  IngestService(const dds::Participant& participant, const std::string& name);
  ~IngestService() override;

  std::string EffectiveOptions() const override;
  nlohmann::json Detail() const override;
  void Tick(int64_t now_ns) override;

 protected:
  void OnConfigure(YamlFields& fields) override;
  void OnActivate() override;
  size_t OnSpin() override;

 private:
  struct Io;
  // The upload being ingested.
  struct Job {
    enum class Phase { kWaitMap, kCommitting, kWaitReplica, kSummarizing };
    std::string upload_id;
    Phase phase = Phase::kWaitMap;
    uint64_t wait_version = 0;  // kWaitMap, kWaitReplica: the replica must reach it
    int attempts = 0;
    std::optional<mapping::PreparedUpdate> prepared;
    SentSession session;           // of the commit sent
    mapping::UpdateResult update;  // once committed
    std::string request_id;        // kSummarizing
    bool request_sent = false;
    std::optional<int64_t> deadline_ns;
  };

  void OnChunk(const msg::SortieChunk& chunk);
  void Publish(const std::string& upload_id);
  // Advances the job; returns whether it did something.
  bool Step();
  void Prepare();
  void OnCommitResult(const msg::CommitResult& result);
  void OnSummarizeResult(const msg::SummarizeResult& result);
  void Finish(const nlohmann::json& summary, map::MapVersion version, size_t landmarks_total,
              const std::string& summary_error = "");
  void Fail(const std::string& why);
  void CheckCommitted();

  IngestServiceOptions options_;
  std::unique_ptr<Io> io_;
  std::unique_ptr<UploadSpool> spool_;
  std::unique_ptr<service::MapReplica> replica_;
  std::unique_ptr<service::CommitSender> commits_;
  std::deque<std::string> queue_;  // whole uploads waiting, in arrival order
  std::optional<Job> job_;
  std::map<std::string, bool> dirty_;  // uploads whose status changed since it was published
  bool committed_checked_ = false;     // the spool's committed uploads checked against the map
  static constexpr size_t kMaxHeldChunks = 2048;
  std::deque<msg::SortieChunk> held_;  // chunks that came before that check
  int64_t now_ns_ = 0;
  int64_t next_status_ns_ = 0;
  uint64_t next_request_ = 0;
  uint64_t uploads_committed_ = 0;
  uint64_t uploads_failed_ = 0;
  uint64_t stale_redone_ = 0;
  uint64_t chunks_received_ = 0;
};

}  // namespace perennial::services
