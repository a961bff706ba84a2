#include "perennial/service/map_replica.h"

#include "perennial/common/error.h"
#include "perennial/map/delta.h"
#include "perennial/map/snapshot.h"

namespace perennial::service {

MapReplica::MapReplica(const dds::Participant& participant, std::string requester)
    : requester_(std::move(requester)),
      version_topic_(participant, dds::topics::kMapVersion),
      request_topic_(participant, dds::topics::kMapRequest),
      chunk_topic_(participant, dds::topics::kMapChunk),
      version_reader_(participant, version_topic_),
      request_writer_(participant, request_topic_),
      chunk_reader_(participant, chunk_topic_) {}

void MapReplica::Request() {
  msg::MapRequest request;
  request.requester = requester_;
  request.map_id = map_id_;
  request.have_version = (map_ && !want_snapshot_) ? static_cast<uint64_t>(map_->version()) : 0;
  request_writer_.Write(request);
  requested_ = true;
  requested_at_ns_.reset();
}

bool MapReplica::Spin() {
  for (const msg::MapVersion& v : version_reader_.Take()) {
    if (!map_id_.empty() && v.map_id != map_id_) continue;  // another map's store
    map_id_ = v.map_id;
    announced_ = std::max(announced_, v.version);
  }
  const uint64_t held = map_ ? static_cast<uint64_t>(map_->version()) : 0;
  if (!map_id_.empty() && (!map_ || announced_ > held) && !requested_) Request();

  bool installed = false;
  for (const msg::MapChunk& c : chunk_reader_.Take()) {
    if (c.requester != requester_ || c.map_id != map_id_) continue;  // an answer to someone else
    bytes_received_ += c.data.data.size();
    if (!transfer_ || transfer_->version != c.version || transfer_->base_version != c.base_version ||
        transfer_->delta != c.delta) {
      transfer_.emplace(Transfer{c.version, c.base_version, c.delta,
                                 msg::ChunkAssembler("map " + map_id_ + " version " + std::to_string(c.version))});
    }
    try {
      transfer_->chunks.Add(c.data);
      if (!transfer_->chunks.complete()) continue;
      const std::vector<uint8_t> bytes = transfer_->chunks.Take();
      const std::string_view view(reinterpret_cast<const char*>(bytes.data()), bytes.size());
      map::MapVersion version = 0;
      map::MapData data;
      if (transfer_->delta) {
        if (!map_) throw InputError("a delta without a snapshot to apply it to");
        data = map::ApplyDelta(map_->data(), map_->version(), map::DecodeDelta(view), &version);
        ++deltas_;
      } else {
        data = map::DecodeSnapshot(view, &version);
        ++snapshots_;
      }
      transfer_.reset();
      if (!map_ || version > map_->version()) {
        map_ = std::make_shared<const map::Map>(std::move(data), version);
        installed = true;
      }
      want_snapshot_ = false;
      requested_ = false;
      if (announced_ > static_cast<uint64_t>(map_->version())) Request();
    } catch (const InputError&) {
      transfer_.reset();
      want_snapshot_ = true;  // start again from a whole map
      requested_ = false;
      throw;
    }
  }
  return installed;
}

void MapReplica::Tick(int64_t now_ns) {
  if (!requested_) {
    if (!map_id_.empty() && want_snapshot_) Request();
    return;
  }
  if (!requested_at_ns_) requested_at_ns_ = now_ns;
  if (now_ns - *requested_at_ns_ > kRetryNs) {
    transfer_.reset();
    Request();
  }
}

}  // namespace perennial::service
