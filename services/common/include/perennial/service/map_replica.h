#pragma once
// A service's replica of the map held by the map store: it follows the latched map version and
// asks the store for what it lacks (a Protobuf snapshot first, then deltas from the version it
// holds), reassembles the chunks, checks them and installs the new Map. Services on another host
// than the map store (landmark selectors, ingest, the summarizer) hold the map this way.
//
// Owned by a Node, which watches readers() and calls Spin() from OnSpin and Tick() from its Tick.
// A damaged or inconsistent reply (bad chunk, a delta from another base) is rejected by the node
// (Spin throws InputError after resetting the transfer) and the next Tick asks again, for a
// snapshot.
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>

#include "perennial/dds/topics.h"
#include "perennial/map/map.h"
#include "perennial/msg/chunking.h"

namespace perennial::service {

class MapReplica {
 public:
  // `requester` is the node's instance name (the store answers to it).
  MapReplica(const dds::Participant& participant, std::string requester);

  // Takes the map versions and chunks that arrived; returns true when a new map was installed.
  // Throws InputError for a chunk or payload that does not check (the transfer starts again).
  bool Spin();
  // Re-asks when an answer is overdue (retry_ns after the request).
  void Tick(int64_t now_ns);

  // nullptr until the first snapshot arrived.
  std::shared_ptr<const map::Map> map() const { return map_; }
  // The newest version the store announced (0: none yet).
  uint64_t announced_version() const { return announced_; }
  const std::string& map_id() const { return map_id_; }
  uint64_t bytes_received() const { return bytes_received_; }
  uint64_t snapshots() const { return snapshots_; }
  uint64_t deltas() const { return deltas_; }

  const dds::ReaderBase& version_reader() const { return version_reader_; }
  const dds::ReaderBase& chunk_reader() const { return chunk_reader_; }

  static constexpr int64_t kRetryNs = 5'000'000'000;

 private:
  void Request();

  std::string requester_;
  dds::Topic<msg::MapVersion> version_topic_;
  dds::Topic<msg::MapRequest> request_topic_;
  dds::Topic<msg::MapChunk> chunk_topic_;
  dds::Reader<msg::MapVersion> version_reader_;
  dds::Writer<msg::MapRequest> request_writer_;
  dds::Reader<msg::MapChunk> chunk_reader_;
  std::shared_ptr<const map::Map> map_;
  std::string map_id_;
  uint64_t announced_ = 0;
  bool requested_ = false;
  bool want_snapshot_ = false;
  std::optional<int64_t> requested_at_ns_;
  // The transfer in progress: (version, base version, delta) and its chunks.
  struct Transfer {
    uint64_t version = 0;
    uint64_t base_version = 0;
    bool delta = false;
    msg::ChunkAssembler chunks;
  };
  std::optional<Transfer> transfer_;
  uint64_t bytes_received_ = 0;
  uint64_t snapshots_ = 0;
  uint64_t deltas_ = 0;
};

}  // namespace perennial::service
