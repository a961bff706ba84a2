#pragma once
// The ingest of a returned sortie into a map store that other writers may share: the map update
// (mapping::PrepareUpdate on the store's current map, mapping::CommitUpdate), prepared again on
// the map as it is then when another writer's commit made it stale; then, after a rich session
// (the first one too) and when a landmark budget is given, the summarization of the map back to
// it and the removal's commit (summarization::SummarizeStore, likewise prepared again when
// stale). Each commit is one transaction and one new map version, so an ingest that fails
// midway leaves the map at a version it went through.
//
// Resumable: with a commit id (IngestOptions::commit_id; `perennial ingest` takes the sortie's
// SortieCommitId), the session and the removal are committed under ids derived from it, and an
// ingest run again after one that died (a kill, a crash, a full disk) does what is left: nothing
// when both are in the map, the summarization alone when the session is. So a sortie is ingested
// once into a map however often the command runs, and the map ends as an uninterrupted ingest
// leaves it.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>

#include "perennial/map/map_store.h"
#include "perennial/mapping/map_update.h"
#include "perennial/summarization/summarizer.h"

namespace perennial::ingest {

struct IngestOptions {
  // The map update; its progress reports the summarization's steps too.
  mapping::UpdateOptions update;
  // The landmark budget, > 0, to summarize the map back to after a rich session (even one that
  // leaves it within the budget: the report then says so); unset: never summarize.
  std::optional<uint64_t> budget;
  // The summarization's options; its problem.budget and progress are set from budget and
  // update.progress.
  summarization::SummarizerOptions summarization;
  // How often a step that another writer's commit made stale (a rich session, a removal) is
  // prepared again, >= 1 attempts in all.
  int max_attempts = 3;
  // When not empty, the commits are made under "<commit_id>/<kind>" (the session,
  // mapping::UpdateOptions::commit_id) and "<commit_id>/summary" (the removal), and the steps the
  // map holds committed under them already are not done again (see above).
  std::string commit_id;
  // Called once the ingest's commits are made, with the map still open (its write-ahead log not
  // yet checkpointed): a crash test's deterministic kill point (`perennial ingest
  // --stop-after-commit`). Unset: nothing.
  std::function<void()> after_commits;

  // The options the summarization runs with.
  summarization::SummarizerOptions Summarization() const;
  bool Check(std::string* why) const;
};

struct IngestResult {
  mapping::UpdateResult update;  // the committed attempt
  int update_attempts = 1;       // 1 + the stale sessions prepared again
  // After a rich session with a budget.
  std::optional<summarization::StoreSummary> summary;
  map::MapVersion version = 0;  // the map's version after the ingest
  size_t landmarks_total = 0;   // its landmarks then
  // The session was committed by an earlier run under options.commit_id: `update` holds only
  // committed, decision.kind and version (the figures of its preparation went with that run).
  bool session_resumed = false;
  // Likewise the removal: `summary` is empty and `version` is the one the removal made.
  bool summary_resumed = false;
};

// The commit id of an ingest of the sortie file at `sortie`, or of the frames `frames` of it (a
// START:END[:STEP] slice as given, io::ParseFrameSlice; empty: all): "ingest/<bytes>-<FNV-1a 64
// of its content, hex>[/frames=<frames>]", the same for a copy of the file under another name.
// Throws NotFoundError when the file cannot be opened, InputError when it cannot be read.
std::string SortieCommitId(const std::filesystem::path& sortie, std::string_view frames = {});

// Whether an update is followed by a summarization under `options`: a committed rich or first
// session and a budget.
bool NeedsSummary(const mapping::UpdateResult& update, const IngestOptions& options);

// Ingests the sortie at `sortie` into `store` (opened for writing). Throws InputError for options
// that do not Check, Error when a step was still stale after max_attempts, and what
// mapping::PrepareUpdate, mapping::CommitUpdate and summarization::SummarizeStore throw; the store
// is then at the version of the last step that committed.
IngestResult Ingest(map::MapStore& store, const std::filesystem::path& sortie, const IngestOptions& options);

// The same on a map file: an existing one is opened for writing; a missing one is created with
// the first session once that session is built (mapping::UpdateMapFile).
IngestResult IngestFile(const std::filesystem::path& map, const std::filesystem::path& sortie,
                        const IngestOptions& options);

// The report of an ingest as `perennial ingest` prints it: the update's decision and figures,
// "landmarks_total" and "version" after the summarization, "session_version" the session's,
// "summarization" the summary's report (summarization::SummaryJson) or null; `map` is its "map".
nlohmann::json IngestJson(const IngestResult& result, std::string_view map);

// The same from its parts, for an ingest whose summarization ran elsewhere (the summarizer
// service): `summary_report` is its report (summarization::SummaryJson) or null, `version` and
// `landmarks_total` are the map's after the ingest.
nlohmann::json IngestJson(const mapping::UpdateResult& update, const nlohmann::json& summary_report,
                          map::MapVersion version, size_t landmarks_total, std::string_view map);

}  // namespace perennial::ingest
