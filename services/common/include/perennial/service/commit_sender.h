#pragma once
// A writer's side of the map store's commits (ingest, the summarizer): a map::Commit encoded
// (map::EncodeCommit) and sent as chunked CommitRequests under a commit id of its own, paced by
// the queue topic's back-pressure, and the store's CommitResult for it. One commit at a time.
//
// A commit whose answer does not come is sent again, whole and under the same commit id: when a
// reader of the commit topic matched since it was sent (a map store that started, or restarted
// after it died with the commit received but not applied, or applied but not answered), and
// every resend_s after its last chunk was written while no answer came. The store recognises a
// commit it applied already by its id (map::ApplyCommit, WriteOptions::commit_id) and answers it
// as accepted without applying it again, so a commit is applied once however often it is sent.
//
// Owned by a Node, which watches result_reader(), calls Spin() from OnSpin and Tick() from its
// Tick. Nothing here waits: a chunk that back-pressure holds back is written by a later Spin.
#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "perennial/dds/topics.h"
#include "perennial/map/commit.h"

namespace perennial::service {

class CommitSender {
 public:
  // `sender` is the node's instance name; commit ids are "<sender>/<start time>/<n>", so that a
  // restarted sender never reuses the id of a commit the store may still be assembling.
  // chunk_bytes > 0, resend_s > 0.
  CommitSender(const dds::Participant& participant, std::string sender, uint64_t chunk_bytes,
               double resend_s = kDefaultResendS);
  ~CommitSender();
  CommitSender(const CommitSender&) = delete;
  CommitSender& operator=(const CommitSender&) = delete;

  // Starts sending `commit` to the store of `map_id`; returns its commit id. Throws
  // InvariantError while another commit is in flight, InputError when it does not encode.
  std::string Send(const std::string& map_id, const map::Commit& commit);
  // Writes the chunks back-pressure held back and takes the results: the result of the commit in
  // flight once it came (the sender is then idle again), nullopt before. Results of other
  // commits are ignored.
  std::optional<msg::CommitResult> Spin();
  // Sends the commit in flight again when its answer is resend_s overdue.
  void Tick(int64_t now_ns);
  // Forgets the commit in flight (its result is ignored if it still comes).
  void Abandon();

  bool busy() const { return in_flight_ != nullptr; }
  const dds::ReaderBase& result_reader() const;
  uint64_t commits_sent() const { return commits_sent_; }
  uint64_t bytes_sent() const { return bytes_sent_; }
  // How often a commit was sent again (its chunks from the first on).
  uint64_t resends() const { return resends_; }

  static constexpr double kDefaultResendS = 30.0;

 private:
  void WriteChunks();
  void Resend();

  struct Io;
  struct InFlight;
  std::string sender_;
  uint64_t chunk_bytes_;
  int64_t resend_ns_;
  std::string id_prefix_;
  uint64_t next_ = 0;
  std::unique_ptr<Io> io_;
  std::unique_ptr<InFlight> in_flight_;  // null when idle
  uint64_t commits_sent_ = 0;
  uint64_t bytes_sent_ = 0;
  uint64_t resends_ = 0;
  uint32_t readers_matched_ = 0;  // the commit writer's readers matched so far (total_count)
};

}  // namespace perennial::service
