#pragma once
// The commit ids the map file records (WriteOptions::commit_id): one row of `meta` per applied
// commit, key "applied_commit:<id>", value the version it made, written in the transaction of
// the change itself. Implemented in commit.cc; called by the store's mutations (map_store.cc).
#include <optional>
#include <string>

#include "perennial/map/types.h"
#include "sqlite_db.h"

namespace perennial::map::internal {

// Inside a mutation's transaction, before it writes, with the stored version: throws
// CommitAlreadyAppliedError when `commit_id` is recorded already, else records it as making
// version stored_version + 1 (rolled back with the transaction if the mutation fails). Nothing
// for an empty id; outside a transaction (a mutation that writes nothing) it only checks.
void RecordCommitId(Db* db, const std::string& commit_id, MapVersion stored_version);

// The version recorded for `commit_id`, or nothing (also for an empty id).
std::optional<MapVersion> FindCommitId(Db* db, const std::string& commit_id);

}  // namespace perennial::map::internal
