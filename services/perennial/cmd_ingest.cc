// perennial ingest --map MAP --sortie FILE [...]: the map update of a returned sortie (offline
// localization, rich or observation session), then the summarization back to the budget after a
// rich session when --budget is given.
#include <cmath>
#include <filesystem>
#include <memory>
#include <string>

#include "commands.h"
#include "perennial/common/error.h"
#include "perennial/common/progress.h"
#include "perennial/map/map_store.h"
#include "perennial/mapping/map_update.h"
#include "perennial/summarization/summarizer.h"

namespace perennial::cli {
namespace {

struct IngestArgs {
  std::string map;
  std::string sortie;
  double threshold_m = mapping::UpdateOptions{}.threshold_m;
  double min_localized = mapping::UpdateOptions{}.min_localized_fraction;
  int64_t budget = 0;
  std::string solver = "cbc";
  double time_limit_s = 60.0;
  std::string frames;
  std::string name;
  int keypoints = features::ExtractorOptions{}.max_keypoints;
  bool no_adjustment = false;
  bool quiet = false;
};


nlohmann::json Summarize(const IngestArgs& a, map::MapStore& store) {
  summarization::SummarizerOptions o;
  o.problem.budget = static_cast<uint64_t>(a.budget);
  o.solver = summarization::ParseSolver(a.solver);
  o.time_limit_s = a.time_limit_s;
  o.show_progress = !a.quiet;
  std::string why;
  if (!o.Check(&why)) throw InputError("summarization: " + why);
  const map::MapVersion before = store.version();
  const map::Map m = store.Load();
  const summarization::SummarizationResult r = summarization::Summarize(m, o);
  const map::MapVersion after = r.removed.empty() ? before : summarization::ApplySummary(r, &store);
  return SummaryJson(r, m.landmarks().size(), before, after);
}

void RunIngest(const IngestArgs& a) {
  if (a.budget < 0) throw InputError("--budget must be a positive number of landmarks (got " + std::to_string(a.budget) + ")");
  // Parse the solver name before any work so a typo costs nothing.
  if (a.budget > 0) (void)summarization::ParseSolver(a.solver);
  if (!(a.time_limit_s > 0.0)) throw InputError("--time-limit must be > 0 seconds");
  mapping::UpdateOptions options;
  options.threshold_m = a.threshold_m;
  options.min_localized_fraction = a.min_localized;
  options.frames = io::ParseFrameSlice(a.frames);
  options.session_name = a.name;
  options.extractor.max_keypoints = a.keypoints;
  options.adjustment.enabled = !a.no_adjustment;
  options.show_progress = !a.quiet;
  std::string why;
  if (!options.Check(&why)) throw InputError(why);

  const mapping::UpdateResult u = mapping::UpdateMapFile(a.map, a.sortie, options);
  nlohmann::json summary;  // null unless summarized
  map::MapVersion version = u.version;
  size_t landmarks_total = u.landmarks_total;
  if (a.budget > 0 && u.decision.kind != mapping::UpdateKind::kObservation) {
    map::MapStore store = map::MapStore::Open(a.map, map::OpenMode::kOpenExisting);
    summary = Summarize(a, store);
    version = summary["version"].get<map::MapVersion>();
    landmarks_total = summary["kept"].get<size_t>();
  }
  const mapping::AdjustmentSummary& adj = u.adjustment;
  PrintJson({{"map", a.map},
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
             {"summarization", summary}});
}

}  // namespace

void RegisterIngestCommands(CLI::App& app) {
  auto a = std::make_shared<IngestArgs>();
  CLI::App* cmd = app.add_subcommand(
      "ingest",
      "Add a returned sortie to a map: localize it offline with all candidates, add it as an observation "
      "session when the map covers it (translation RMS <= --threshold) or as a rich session with new landmarks "
      "otherwise, then summarize to --budget after a rich session. A missing map is created from the sortie's "
      "ground truth. Prints the outcome as JSON");
  cmd->add_option("--map", a->map, "map store file (SQLite); created when missing")->required();
  cmd->add_option("--sortie", a->sortie, "recording (MCAP) with /rig and /features or camera images")->required();
  cmd->add_option("--threshold", a->threshold_m, "coverage threshold on the translation RMS (m)")->capture_default_str();
  cmd->add_option("--min-localized", a->min_localized,
                  "a sortie localized in fewer than this fraction of its frames is not covered")
      ->capture_default_str();
  cmd->add_option("--budget", a->budget, "landmark budget: summarize after a rich session (0: do not)");
  cmd->add_option("--solver", a->solver, "summarization solver: cbc or ipopt")->capture_default_str();
  cmd->add_option("--time-limit", a->time_limit_s, "summarization time limit (s)")->capture_default_str();
  cmd->add_option("--frames", a->frames, "START:END[:STEP] slice of the frame indices (Python's meaning)");
  cmd->add_option("--name", a->name, "session name (default: the sortie file's stem)");
  cmd->add_option("--keypoints", a->keypoints, "keypoints per image when features are extracted from images")
      ->capture_default_str();
  cmd->add_flag("--no-adjustment", a->no_adjustment, "skip the bundle adjustment of a rich session");
  cmd->add_flag("--quiet", a->quiet, "no progress on stderr");
  cmd->callback([a] { RunIngest(*a); });
}

}  // namespace perennial::cli
