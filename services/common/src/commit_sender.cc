#include "perennial/service/commit_sender.h"

#include <chrono>

#include "perennial/common/error.h"
#include "perennial/dds/error.h"
#include "perennial/msg/chunking.h"

namespace perennial::service {

struct CommitSender::Io {
  explicit Io(const dds::Participant& p)
      : commit_topic(p, dds::topics::kMapCommit),
        result_topic(p, dds::topics::kMapCommitResult),
        commits(p, commit_topic),
        results(p, result_topic) {}
  dds::Topic<msg::CommitRequest> commit_topic;
  dds::Topic<msg::CommitResult> result_topic;
  dds::Writer<msg::CommitRequest> commits;
  dds::Reader<msg::CommitResult> results;
};

struct CommitSender::InFlight {
  msg::CommitRequest header;  // every field but the payload
  std::string bytes;
  msg::ChunkSplitter splitter;
  uint32_t next_chunk = 0;
  std::optional<int64_t> resend_at_ns;  // once every chunk was written
};

namespace {

msg::CommitKind KindOf(const map::Commit& commit) {
  if (std::holds_alternative<map::RichSessionInput>(commit.change)) return msg::CommitKind::kRichSession;
  if (std::holds_alternative<map::ObservationSessionInput>(commit.change)) return msg::CommitKind::kObservationSession;
  return msg::CommitKind::kRemoval;
}

std::span<const uint8_t> Bytes(const std::string& s) { return {reinterpret_cast<const uint8_t*>(s.data()), s.size()}; }

// Every reader that ever matched the writer: it grows when a store (re)starts, also while a dead
// store's reader is still matched (until its lease runs out).
uint32_t ReadersEverMatched(const dds::WriterBase& writer) {
  dds_publication_matched_status_t status;
  dds::DdsCheck(dds_get_publication_matched_status(writer.handle(), &status), "dds_get_publication_matched_status");
  return status.total_count;
}

}  // namespace

CommitSender::CommitSender(const dds::Participant& participant, std::string sender, uint64_t chunk_bytes,
                           double resend_s)
    : sender_(std::move(sender)),
      chunk_bytes_(chunk_bytes),
      resend_ns_(static_cast<int64_t>(resend_s * 1e9)),
      io_(std::make_unique<Io>(participant)) {
  if (chunk_bytes_ == 0) throw InputError("commit chunk_bytes must be > 0");
  if (!(resend_s > 0.0) || resend_ns_ <= 0) throw InputError("commit resend_s must be > 0");
  const auto now = std::chrono::system_clock::now().time_since_epoch();
  id_prefix_ = sender_ + "/" + std::to_string(std::chrono::duration_cast<std::chrono::nanoseconds>(now).count()) + "/";
}

CommitSender::~CommitSender() = default;

const dds::ReaderBase& CommitSender::result_reader() const { return io_->results; }

std::string CommitSender::Send(const std::string& map_id, const map::Commit& commit) {
  Check(!in_flight_, "CommitSender: a commit is already in flight");
  std::string bytes = map::EncodeCommit(commit);
  const std::string id = id_prefix_ + std::to_string(next_++);
  msg::CommitRequest header;
  header.commit_id = id;
  header.sender = sender_;
  header.map_id = map_id;
  header.base_version = static_cast<uint64_t>(commit.base_version);
  header.kind = KindOf(commit);
  // The splitter reads the bytes where InFlight keeps them.
  in_flight_ = std::make_unique<InFlight>(
      InFlight{std::move(header), std::move(bytes), msg::ChunkSplitter({}, chunk_bytes_), 0, std::nullopt});
  in_flight_->splitter = msg::ChunkSplitter(Bytes(in_flight_->bytes), chunk_bytes_);
  ++commits_sent_;
  bytes_sent_ += in_flight_->bytes.size();
  readers_matched_ = ReadersEverMatched(io_->commits);  // the readers the chunks go to now
  WriteChunks();
  return id;
}

void CommitSender::WriteChunks() {
  // Chunks written while no store's reader matched would be lost.
  if (!in_flight_ || io_->commits.MatchedReaders() == 0) return;
  InFlight& f = *in_flight_;
  while (f.next_chunk < f.splitter.count()) {
    msg::CommitRequest chunk = f.header;
    chunk.payload = f.splitter.chunk(f.next_chunk);
    if (!io_->commits.TryWrite(chunk)) break;  // the store is behind: the rest on a later Spin
    ++f.next_chunk;
  }
}

void CommitSender::Resend() {
  in_flight_->next_chunk = 0;
  in_flight_->resend_at_ns.reset();
  ++resends_;
}

std::optional<msg::CommitResult> CommitSender::Spin() {
  // A reader that matched since the chunks went out (a store that started) has not seen them: a
  // queue topic is volatile. Those already written went to the readers matched then, which may
  // have died with them.
  const uint32_t matched = ReadersEverMatched(io_->commits);
  if (matched != readers_matched_) {
    readers_matched_ = matched;
    if (in_flight_ && in_flight_->next_chunk > 0) Resend();
  }
  WriteChunks();
  std::optional<msg::CommitResult> mine;
  for (msg::CommitResult& r : io_->results.Take()) {
    if (in_flight_ && r.commit_id == in_flight_->header.commit_id) mine = std::move(r);
  }
  if (mine) in_flight_.reset();
  return mine;
}

void CommitSender::Tick(int64_t now_ns) {
  if (!in_flight_ || in_flight_->next_chunk < in_flight_->splitter.count()) return;
  if (!in_flight_->resend_at_ns) {
    in_flight_->resend_at_ns = now_ns + resend_ns_;
  } else if (now_ns >= *in_flight_->resend_at_ns) {
    Resend();
    WriteChunks();
  }
}

void CommitSender::Abandon() { in_flight_.reset(); }

}  // namespace perennial::service
