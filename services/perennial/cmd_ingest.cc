// perennial ingest --map MAP --sortie FILE [...]: the map update of a returned sortie (offline
// localization, rich or observation session), then the summarization back to the budget after a
// rich session when --budget is given (the ingest library does both; this parses and prints).
#include <csignal>
#include <filesystem>
#include <memory>
#include <string>

#include "commands.h"
#include "perennial/common/error.h"
#include "perennial/common/progress.h"
#include "perennial/ingest/ingest.h"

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
  int keypoints = features::ExtractorOptions{}.keypoints_per_rig;
  bool no_adjustment = false;
  bool quiet = false;
  bool stop_after_commit = false;
};

void RunIngest(const IngestArgs& a) {
  if (a.budget < 0) throw InputError("--budget must be a positive number of landmarks (got " + std::to_string(a.budget) + ")");
  // Parse the solver name before any work so a typo costs nothing.
  if (a.budget > 0) (void)summarization::ParseSolver(a.solver);
  if (!(a.time_limit_s > 0.0)) throw InputError("--time-limit must be > 0 seconds");
  ProgressPrinter progress(!a.quiet);
  ingest::IngestOptions options;
  mapping::UpdateOptions& update = options.update;
  update.threshold_m = a.threshold_m;
  update.min_localized_fraction = a.min_localized;
  update.frames = io::ParseFrameSlice(a.frames);
  update.session_name = a.name;
  update.extractor.keypoints_per_rig = a.keypoints;
  update.adjustment.enabled = !a.no_adjustment;
  update.progress = progress.Callback();
  if (a.budget > 0) {
    options.budget = static_cast<uint64_t>(a.budget);
    options.summarization.solver = summarization::ParseSolver(a.solver);
    options.summarization.time_limit_s = a.time_limit_s;
  }
  // A run after one that died finishes its work and applies nothing twice (ingest.h).
  options.commit_id = ingest::SortieCommitId(a.sortie, a.frames);
  // The crash test's kill point: stopped here, the process is killed with its commits in the map's
  // write-ahead log, which closing the map would have checkpointed and removed.
  if (a.stop_after_commit) options.after_commits = [] { ::raise(SIGSTOP); };
  std::string why;
  if (!options.Check(&why)) throw InputError(why);
  const ingest::IngestResult result = ingest::IngestFile(a.map, a.sortie, options);
  progress.Finish();
  PrintJson(ingest::IngestJson(result, a.map));
}

}  // namespace

void RegisterIngestCommands(CLI::App& app) {
  auto a = std::make_shared<IngestArgs>();
  CLI::App* cmd = app.add_subcommand(
      "ingest",
      "Add a returned sortie to a map: localize it offline with all candidates, add it as an observation "
      "session when the map covers it (translation RMS <= --threshold) or as a rich session with new landmarks "
      "otherwise, then summarize to --budget after a rich session. A missing map is created from the sortie's "
      "ground truth. Resumable: run again after a crash, it does what is left, and a sortie the map holds already is "
      "not added twice. Prints the outcome as JSON");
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
  cmd->add_option("--keypoints", a->keypoints, "keypoints per rig when features are extracted from images, split evenly over its cameras")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd->add_flag("--no-adjustment", a->no_adjustment, "skip the bundle adjustment of a rich session");
  cmd->add_flag("--quiet", a->quiet, "no progress on stderr");
  cmd->add_flag("--stop-after-commit", a->stop_after_commit,
                "for crash tests: stop the process (SIGSTOP) once its commits are made, before the map is closed")
      ->group("");  // hidden from --help
  cmd->callback([a] { RunIngest(*a); });
}

}  // namespace perennial::cli
