#include "map_store_service.h"

#include <cstdio>
#include <filesystem>
#include <sstream>

#include "perennial/common/error.h"
#include "perennial/map/commit.h"
#include "perennial/map/delta.h"
#include "perennial/map/snapshot.h"

namespace perennial::services {

namespace fs = std::filesystem;

struct MapStoreService::Io {
  explicit Io(const dds::Participant& p)
      : version_topic(p, dds::topics::kMapVersion),
        request_topic(p, dds::topics::kMapRequest),
        chunk_topic(p, dds::topics::kMapChunk),
        commit_topic(p, dds::topics::kMapCommit),
        result_topic(p, dds::topics::kMapCommitResult),
        version(p, version_topic),
        requests(p, request_topic),
        chunks(p, chunk_topic),
        commits(p, commit_topic),
        results(p, result_topic) {}
  dds::Topic<msg::MapVersion> version_topic;
  dds::Topic<msg::MapRequest> request_topic;
  dds::Topic<msg::MapChunk> chunk_topic;
  dds::Topic<msg::CommitRequest> commit_topic;
  dds::Topic<msg::CommitResult> result_topic;
  dds::Writer<msg::MapVersion> version;
  dds::Reader<msg::MapRequest> requests;
  dds::Writer<msg::MapChunk> chunks;
  dds::Reader<msg::CommitRequest> commits;
  dds::Writer<msg::CommitResult> results;
};

MapStoreService::MapStoreService(const dds::Participant& participant, const std::string& name)
    : Node("map-store", name, participant) {}

MapStoreService::~MapStoreService() = default;

void MapStoreService::OnConfigure(YamlFields& f) {
  MapStoreOptions o;
  f.GetString("map", &o.map);
  f.GetString("map_id", &o.map_id);
  f.GetUint64("chunk_bytes", 1024, 1 << 20, &o.chunk_bytes);
  f.GetInt("history", 1, 1000, &o.history);
  if (o.map.empty()) f.Fail("map", "must name the map file");
  if (o.map_id.empty()) o.map_id = fs::path(o.map).stem().string();
  options_ = o;
  store_.emplace(map::MapStore::Open(o.map, fs::exists(o.map) ? map::OpenMode::kOpenExisting : map::OpenMode::kCreate));
  history_.clear();
  history_.push_back(std::make_shared<const map::Map>(store_->Load()));
  io_ = std::make_unique<Io>(participant());
  Watch(io_->requests);
  Watch(io_->commits);
}

void MapStoreService::OnActivate() { PublishVersion("opened"); }

std::string MapStoreService::EffectiveOptions() const {
  std::ostringstream s;
  s << "map: " << options_.map << "\nmap_id: " << options_.map_id << "\nchunk_bytes: " << options_.chunk_bytes
    << "\nhistory: " << options_.history;
  return s.str();
}

nlohmann::json MapStoreService::Detail() const {
  const map::Map& map = *history_.back();
  return {{"map_id", options_.map_id},
          {"map_version", map.version()},
          {"landmarks", map.landmarks().size()},
          {"sessions", map.sessions().size()},
          {"commits_applied", commits_applied_},
          {"commits_already_applied", commits_already_applied_},
          {"commits_stale", commits_stale_},
          {"commits_refused", commits_refused_},
          {"snapshots_sent", snapshots_sent_},
          {"deltas_sent", deltas_sent_},
          {"bytes_sent", bytes_sent_},
          {"transfers_queued", outgoing_.size()},
          {"chunk_writes_deferred", chunk_writes_deferred_}};
}

void MapStoreService::PublishVersion(const std::string& change) {
  const map::Map& map = *history_.back();
  msg::MapVersion v;
  v.map_id = options_.map_id;
  v.version = static_cast<uint64_t>(map.version());
  v.session_count = static_cast<uint32_t>(map.sessions().size());
  v.vertex_count = map.vertices().size();
  v.landmark_count = map.landmarks().size();
  v.change = change;
  io_->version.Write(v);
  CountOut();
}

void MapStoreService::Serve(const msg::MapRequest& request) {
  if (request.map_id != options_.map_id) throw InputError("a request for map '" + request.map_id + "'");
  const std::shared_ptr<const map::Map>& current = history_.back();
  std::shared_ptr<const map::Map> base;
  for (const auto& m : history_) {
    if (request.have_version > 0 && static_cast<uint64_t>(m->version()) == request.have_version) base = m;
  }
  if (base == current) return;  // already current: nothing to send
  std::string payload;
  msg::MapChunk header;
  header.requester = request.requester;
  header.map_id = options_.map_id;
  header.version = static_cast<uint64_t>(current->version());
  if (base) {
    payload = map::EncodeDelta(map::Diff(*base, *current));
    header.delta = true;
    header.base_version = static_cast<uint64_t>(base->version());
    ++deltas_sent_;
  } else {
    payload = map::EncodeSnapshot(*current);
    ++snapshots_sent_;
  }
  // A newer request of the same replica supersedes what is still queued for it.
  std::erase_if(outgoing_, [&](const std::unique_ptr<Outgoing>& o) { return o->header.requester == request.requester; });
  auto out = std::make_unique<Outgoing>(Outgoing{header, std::move(payload), std::nullopt, 0});
  out->splitter.emplace(std::span<const uint8_t>(reinterpret_cast<const uint8_t*>(out->payload.data()), out->payload.size()),
                        options_.chunk_bytes);
  outgoing_.push_back(std::move(out));
  SendQueued();
}

// Chunks leave in order, as fast as the slowest matched replica acknowledges them. A reliable
// writer blocks on a reader that does not acknowledge (a replica that is behind, or one that died
// and is still matched until its participant's lease runs out); after the queue's blocking time
// the write gives up, and the transfer resumes there on the next spin or tick instead of being
// dropped (the replica would otherwise wait its retry time for an answer that never comes).
size_t MapStoreService::SendQueued() {
  size_t sent = 0;
  while (!outgoing_.empty()) {
    Outgoing& o = *outgoing_.front();
    while (o.next < o.splitter->count()) {
      msg::MapChunk chunk = o.header;
      chunk.data = o.splitter->chunk(o.next);
      if (!io_->chunks.TryWrite(chunk)) {
        ++chunk_writes_deferred_;
        return sent;
      }
      ++o.next;
      ++sent;
      CountOut();
    }
    bytes_sent_ += o.payload.size();
    outgoing_.pop_front();
  }
  return sent;
}

void MapStoreService::Tick(int64_t now_ns) {
  Node::Tick(now_ns);
  SendQueued();
}

void MapStoreService::Reply(const std::string& commit_id, bool accepted, bool stale, const std::string& reason,
                            std::optional<map::MapVersion> version) {
  msg::CommitResult r;
  r.commit_id = commit_id;
  r.accepted = accepted;
  r.stale = stale;
  r.map_version = static_cast<uint64_t>(version.value_or(history_.back()->version()));
  r.reason = reason;
  io_->results.Write(r);
  CountOut();
}

void MapStoreService::OnCommitChunk(const msg::CommitRequest& request) {
  if (request.map_id != options_.map_id) {
    Reply(request.commit_id, false, false, "this store holds map '" + options_.map_id + "'");
    throw InputError("a commit for map '" + request.map_id + "'");
  }
  auto it = commits_in_progress_.find(request.commit_id);
  if (it == commits_in_progress_.end()) {
    it = commits_in_progress_.emplace(request.commit_id, msg::ChunkAssembler("commit " + request.commit_id)).first;
  }
  try {
    it->second.Add(request.payload);
  } catch (const InputError& e) {
    Reply(request.commit_id, false, false, e.what());
    throw;
  }
  if (!it->second.complete()) return;
  const std::vector<uint8_t> bytes = it->second.Take();
  commits_in_progress_.erase(it);
  map::Commit commit;
  try {
    commit = map::DecodeCommit(std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
  } catch (const InputError& e) {
    ++commits_refused_;
    Reply(request.commit_id, false, false, e.what());
    throw;
  }
  map::WriteOptions write;
  write.commit_id = request.commit_id;
  const map::CommitOutcome outcome = map::ApplyCommit(*store_, commit, write);
  if (outcome.already_applied) {
    // Its sender had no answer: the store that applied it died before answering (or this one's
    // answer is late). The map is not touched.
    ++commits_already_applied_;
    std::fprintf(stderr, "%s: commit %s of %s was applied already, as version %lld: answered again\n",
                 name().c_str(), request.commit_id.c_str(), request.sender.c_str(),
                 static_cast<long long>(outcome.version));
    Reply(request.commit_id, true, false, "", outcome.version);
    return;
  }
  if (!outcome.applied) {
    if (outcome.stale) ++commits_stale_; else ++commits_refused_;
    Reply(request.commit_id, false, outcome.stale, outcome.reason);
    return;
  }
  ++commits_applied_;
  history_.push_back(std::make_shared<const map::Map>(store_->Load()));
  while (static_cast<int>(history_.size()) > options_.history) history_.pop_front();
  // An applied commit is accepted; that it was computed on an older version (an observation
  // session commutes) is not a refusal.
  Reply(request.commit_id, true, false, "");
  PublishVersion(request.sender + ": " + request.commit_id);
}

size_t MapStoreService::OnSpin() {
  size_t n = TakeEach(io_->commits, "commit", [&](const msg::CommitRequest& r) { OnCommitChunk(r); });
  n += TakeEach(io_->requests, "map request", [&](const msg::MapRequest& r) { Serve(r); });
  return n + SendQueued();
}

}  // namespace perennial::services
