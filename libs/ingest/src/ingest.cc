#include "perennial/ingest/ingest.h"

#include <cmath>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <optional>
#include <vector>

#include "perennial/common/error.h"

namespace perennial::ingest {
namespace {

nlohmann::json FiniteOrNull(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); }

void RequireValid(const IngestOptions& options) {
  std::string why;
  if (!options.Check(&why)) throw InputError("ingest options: " + why);
}

std::string SummaryCommitId(const IngestOptions& options) {
  return options.commit_id.empty() ? std::string() : options.commit_id + "/summary";
}

size_t LandmarksOf(const map::MapStore& store) {
  map::LoadOptions load;
  load.check_invariants = false;
  return store.Load(load).landmarks().size();
}

// The update under options.commit_id, or the one an earlier run committed under it.
mapping::UpdateOptions UpdateOf(const IngestOptions& options) {
  mapping::UpdateOptions update = options.update;
  update.commit_id = options.commit_id;
  return update;
}

bool Resume(const map::MapStore& store, const IngestOptions& options, IngestResult* result) {
  const std::optional<mapping::AppliedUpdate> applied = mapping::FindAppliedUpdate(store, options.commit_id);
  if (!applied) return false;
  result->session_resumed = true;
  result->update.committed = true;
  result->update.decision.kind = applied->kind;
  result->update.decision.reason = "committed by an earlier ingest of this sortie (" + options.commit_id + ")";
  result->update.version = applied->version;
  result->update.base_version = applied->version - 1;
  result->update_attempts = 0;
  return true;
}

// The summarization after the update, and the figures of the map it leaves.
void Finish(map::MapStore& store, const IngestOptions& options, IngestResult* result) {
  result->version = result->update.version;
  result->landmarks_total = result->session_resumed ? LandmarksOf(store) : result->update.landmarks_total;
  if (!NeedsSummary(result->update, options)) return;
  if (const std::optional<map::MapVersion> made = store.AppliedCommit(SummaryCommitId(options))) {
    result->summary_resumed = true;
    result->version = *made;
    result->landmarks_total = LandmarksOf(store);
    return;
  }
  summarization::StoreSummaryOptions store_options;
  store_options.max_attempts = options.max_attempts;
  store_options.commit_id = SummaryCommitId(options);
  result->summary = summarization::SummarizeStore(store, options.Summarization(), store_options);
  result->version = result->summary->version;
  result->landmarks_total = result->summary->result.kept.size();
}

}  // namespace

summarization::SummarizerOptions IngestOptions::Summarization() const {
  summarization::SummarizerOptions o = summarization;
  o.problem.budget = budget.value_or(0);
  o.progress = update.progress;
  return o;
}

bool IngestOptions::Check(std::string* why) const {
  auto fail = [why](const std::string& text) {
    if (why != nullptr) *why = text;
    return false;
  };
  std::string inner;
  if (!update.Check(&inner)) return fail("update: " + inner);
  if (budget && *budget == 0) return fail("budget must be > 0 landmarks when set");
  if (budget && !Summarization().Check(&inner)) return fail("summarization: " + inner);
  if (max_attempts < 1) return fail("max_attempts must be >= 1");
  return true;
}

bool NeedsSummary(const mapping::UpdateResult& update, const IngestOptions& options) {
  return options.budget.has_value() && update.committed && update.decision.kind != mapping::UpdateKind::kObservation;
}

IngestResult Ingest(map::MapStore& store, const std::filesystem::path& sortie, const IngestOptions& options) {
  RequireValid(options);
  IngestResult result;
  if (Resume(store, options, &result)) {
    Finish(store, options, &result);
    if (options.after_commits) options.after_commits();
    return result;
  }
  const mapping::UpdateOptions update = UpdateOf(options);
  for (result.update_attempts = 1;; ++result.update_attempts) {
    result.update = mapping::UpdateMap(store, sortie, update);
    if (!result.update.stale) break;
    if (result.update_attempts >= options.max_attempts) {
      throw Error(sortie.string() + ": the map moved on before each of " + std::to_string(result.update_attempts) +
                  " sessions prepared from it could be committed; the last: " + result.update.stale_reason);
    }
  }
  Finish(store, options, &result);
  if (options.after_commits) options.after_commits();
  return result;
}

IngestResult IngestFile(const std::filesystem::path& map, const std::filesystem::path& sortie,
                        const IngestOptions& options) {
  RequireValid(options);
  if (std::filesystem::exists(map)) {
    map::MapStore store = map::MapStore::Open(map, map::OpenMode::kOpenExisting);
    return Ingest(store, sortie, options);
  }
  IngestResult result;
  result.update = mapping::UpdateMapFile(map, sortie, UpdateOf(options));
  map::MapStore store = map::MapStore::Open(map, map::OpenMode::kOpenExisting);
  Finish(store, options, &result);
  if (options.after_commits) options.after_commits();
  return result;
}

nlohmann::json IngestJson(const IngestResult& result, std::string_view map) {
  nlohmann::json j = IngestJson(result.update,
                                result.summary ? summarization::SummaryJson(*result.summary) : nlohmann::json(),
                                result.version, result.landmarks_total, map);
  j["resumed"] = {{"session", result.session_resumed}, {"summarization", result.summary_resumed}};
  return j;
}

std::string SortieCommitId(const std::filesystem::path& sortie, std::string_view frames) {
  std::ifstream in(sortie, std::ios::binary);
  if (!in) throw NotFoundError("cannot open " + sortie.string() + ": " + std::strerror(errno));
  // FNV-1a, 64 bits: an identity of the content for the commit ids, not a defence against
  // anyone (a vehicle's uploads are authenticated by the mesh, not by this).
  uint64_t hash = 0xcbf29ce484222325ull;
  uint64_t bytes = 0;
  std::vector<char> buffer(1 << 20);
  while (in) {
    in.read(buffer.data(), static_cast<std::streamsize>(buffer.size()));
    const std::streamsize n = in.gcount();
    for (std::streamsize i = 0; i < n; ++i) {
      hash ^= static_cast<unsigned char>(buffer[static_cast<size_t>(i)]);
      hash *= 0x100000001b3ull;
    }
    bytes += static_cast<uint64_t>(n);
  }
  if (in.bad()) throw InputError("sortie " + sortie.string() + ": read error after " + std::to_string(bytes) + " bytes");
  char hex[17];
  std::snprintf(hex, sizeof(hex), "%016llx", static_cast<unsigned long long>(hash));
  return "ingest/" + std::to_string(bytes) + "-" + hex + (frames.empty() ? "" : "/frames=" + std::string(frames));
}

nlohmann::json IngestJson(const mapping::UpdateResult& u, const nlohmann::json& summary_report, map::MapVersion version,
                          size_t landmarks_total, std::string_view map) {
  const mapping::AdjustmentSummary& adj = u.adjustment;
  return {{"map", std::string(map)},
          {"session_id", u.session.value()},
          {"kind", std::string(mapping::UpdateKindName(u.decision.kind))},
          {"reason", u.decision.reason},
          {"rms_prior_m", FiniteOrNull(u.decision.rms_prior_m)},
          {"rms_gt_m", FiniteOrNull(u.decision.rms_gt_m)},
          {"localized_fraction", u.decision.localized_fraction},
          {"iterations", u.decision.iterations},
          {"threshold_m", u.decision.threshold_m},
          {"vertices_added", u.vertices_added},
          {"placement", std::string(mapping::PlacementName(u.placement))},
          {"vertices_localized", u.vertices_localized},
          {"landmarks_added", u.landmarks_added},
          {"landmarks_reobserved", u.landmarks_reobserved},
          {"observations_added", u.observations_added},
          {"landmarks_total", landmarks_total},
          {"session_version", u.version},
          {"version", version},
          {"adjustment",
           {{"ran", adj.ran},
            {"message", adj.message},
            {"iterations", adj.iterations},
            {"residuals_existing", adj.residuals_existing},
            {"residuals_new", adj.residuals_new},
            {"residuals_odometry", adj.residuals_odometry},
            {"initial_rms_px", adj.initial_rms_px},
            {"final_rms_px", adj.final_rms_px},
            {"max_vertex_shift_m", adj.max_vertex_shift_m},
            {"dropped_observations", adj.dropped_observations},
            {"dropped_landmarks", adj.dropped_landmarks}}},
          {"vertices_rms_gt_before_m", FiniteOrNull(u.vertices_rms_gt_before_m)},
          {"vertices_rms_gt_m", FiniteOrNull(u.vertices_rms_gt_m)},
          {"tracks", u.build.tracks},
          {"tracks_of_existing_landmarks", u.build.rejected_existing},
          {"seconds",
           {{"localize", u.localize_seconds},
            {"build", u.build_seconds},
            {"adjust", adj.seconds},
            {"commit", u.commit_seconds},
            {"total", u.seconds}}},
          {"summarization", summary_report}};
}

}  // namespace perennial::ingest
