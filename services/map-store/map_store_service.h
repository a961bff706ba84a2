#pragma once
// The map store (cloud side): the single writer of the SQLite map (map::MapStore).
//
//   in   commit requests (chunked Protobuf commits from ingest and the summarizer), map requests
//        of replicas
//   out  the map version (latched: a late joiner gets the newest), commit results, map chunks
//        (a Protobuf snapshot, or a delta from the version the replica holds)
//
// A commit is applied in one transaction against the version it was computed on (map::ApplyCommit:
// an observation session commutes, a stale rich session or removal is refused as stale and its
// sender redoes it). A commit is applied once: its commit id is recorded in the map file with the
// change, and a commit sent again (its sender had no answer: this store, or one before it on the
// same file, died after receiving it) whose id is recorded is answered as accepted with the
// version it made, without applying it again. The last `history` versions are kept in memory, so that a replica one or a
// few versions behind gets a delta instead of the whole map. A commit that does not decode is
// rejected with a result saying why; nothing stored is touched.
#include <deque>
#include <map>
#include <memory>
#include <optional>
#include <string>

#include "perennial/dds/topics.h"
#include "perennial/map/map_store.h"
#include "perennial/msg/chunking.h"
#include "perennial/service/node.h"

namespace perennial::services {

struct MapStoreOptions {
  std::string map;     // the SQLite file; created empty when it does not exist
  std::string map_id;  // default: the file's stem
  uint64_t chunk_bytes = 60000;
  int history = 4;
};

class MapStoreService : public service::Node {
 public:
  MapStoreService(const dds::Participant& participant, const std::string& name);
  ~MapStoreService() override;

  std::string EffectiveOptions() const override;
  nlohmann::json Detail() const override;
  // Resumes the transfers that back-pressure held up.
  void Tick(int64_t now_ns) override;

 protected:
  void OnConfigure(YamlFields& fields) override;
  void OnActivate() override;
  size_t OnSpin() override;

 private:
  struct Io;
  void PublishVersion(const std::string& change);
  void Serve(const msg::MapRequest& request);
  size_t SendQueued();
  void OnCommitChunk(const msg::CommitRequest& request);
  void Reply(const std::string& commit_id, bool accepted, bool stale, const std::string& reason,
             std::optional<map::MapVersion> version = std::nullopt);

  MapStoreOptions options_;
  std::unique_ptr<Io> io_;
  std::optional<map::MapStore> store_;
  std::deque<std::shared_ptr<const map::Map>> history_;  // newest last
  std::map<std::string, msg::ChunkAssembler> commits_in_progress_;
  uint64_t commits_applied_ = 0;
  uint64_t commits_already_applied_ = 0;  // sent again, answered without applying
  uint64_t commits_stale_ = 0;
  uint64_t commits_refused_ = 0;
  uint64_t snapshots_sent_ = 0;
  uint64_t deltas_sent_ = 0;
  uint64_t bytes_sent_ = 0;
  uint64_t chunk_writes_deferred_ = 0;
  // Snapshots and deltas on their way to replicas, oldest first.
  struct Outgoing {
    msg::MapChunk header;
    std::string payload;
    std::optional<msg::ChunkSplitter> splitter;  // over payload
    uint32_t next;                               // the next chunk to write
  };
  std::deque<std::unique_ptr<Outgoing>> outgoing_;
};

}  // namespace perennial::services
