#pragma once
// Commits: the changes that writers (ingest, the summarizer) compute on a snapshot of the map and
// send to the map store, the map's single writer, each with the version it was computed on. The
// bytes are a Protobuf payload: the Commit message of libs/map/proto/perennial/map/pb/commit.proto
// inside the envelope of payload.proto.
//
// Applying a commit to a map that has moved on since its base version depends on the change:
//  - an observation session only adds marks, which commute with every other change: it is applied
//    anyway, unless one of its landmarks has been removed since;
//  - a rich session (its vertices were posed, its landmarks triangulated and its re-observations
//    matched against the base version) and a removal (the summarizer chose it on the base version
//    for the budget) are refused as stale: the writer prepares them again on the current map.
//
// A commit may reach the store more than once (its sender sends it again when the answer does
// not come: the store died before applying it, or after applying it but before answering). Under
// its commit id (WriteOptions::commit_id) it is applied once: the file records the ids of the
// commits it applied, in the transaction of each change, and a commit whose id is recorded is
// answered as applied already, with the version it made, whatever the map's version now.
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "perennial/map/map_store.h"
#include "perennial/map/types.h"

namespace perennial::map {

// Landmarks to remove, as MapStore::RemoveLandmarks takes them.
struct Removal {
  std::vector<LandmarkId> landmarks;
  std::string description;  // the version's description, e.g. "summarization to 150000"
};

struct Commit {
  MapVersion base_version = 0;  // the version the change was computed on
  std::variant<RichSessionInput, ObservationSessionInput, Removal> change;
};

// Faithful: every field and list in its order. Throws InputError beyond protobuf's 2 GiB limit.
std::string EncodeCommit(const Commit& commit);

// Strict: throws InputError starting with "map commit:" for what the store would refuse without
// looking at the map, so a bad commit is refused where it is received: bytes that are not a commit
// payload, truncated or damaged ones (see DecodeSnapshot), no change, a negative base version,
// columns of unequal length, a new-landmark index beyond 32 bits, a condition given twice, what
// CheckRichSessionInput / CheckObservationSessionInput refuse (non-finite numbers, descriptor bytes
// that do not split into descriptor_count descriptors, unknown vertex or landmark indices, ...),
// and a removal of an invalid id or of one id twice.
Commit DecodeCommit(std::string_view bytes);

// What became of a commit: an expected outcome, not an error.
struct CommitOutcome {
  bool applied = false;
  // Applied before, under the same commit id (WriteOptions::commit_id): nothing was written now;
  // version is the one it made then, session is not known. Set together with applied.
  bool already_applied = false;
  // The store's version was not the commit's base version. An applied observation session can be
  // stale too (its marks commute).
  bool stale = false;
  MapVersion version = 0;  // the store's version afterwards: the new one when applied
  SessionId session;       // the session added, when a session was applied
  std::string reason;      // why it was refused; empty when applied
};

// A mutation found its WriteOptions::commit_id recorded: the commit was applied before, making
// `version`.
class CommitAlreadyAppliedError : public Error {
 public:
  CommitAlreadyAppliedError(const std::string& commit_id, MapVersion version);
  const std::string& commit_id() const { return commit_id_; }
  MapVersion version() const { return version_; }

 private:
  std::string commit_id_;
  MapVersion version_;
};

// Applies `commit` to `store` in one transaction of the store when the store's version is the
// commit's base version (checked inside that transaction). With options.commit_id, a commit
// applied before under that id is not applied again: the outcome is applied and
// already_applied, with the version it made (checked first, so a commit the map has moved past
// since it applied it is not stale). Otherwise:
//  - an observation session is applied all the same, unless a landmark it marks no longer exists:
//    then it is refused (stale) and nothing is written;
//  - a rich session or a removal is refused (stale) without writing;
//  - a base version the store has not reached is refused (not stale: the writer read another map).
// `options` are passed to the store (its expected_version is ApplyCommit's). Throws what the store
// throws for a commit it would refuse at its own base version (InputError: malformed input, an
// id the map lacks although it is at the base version; the store opened read-only), and for
// errors of the file.
CommitOutcome ApplyCommit(MapStore& store, const Commit& commit, const WriteOptions& options = {});

}  // namespace perennial::map
