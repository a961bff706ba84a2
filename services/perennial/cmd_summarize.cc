// perennial summarize: the offline landmark-budget summarization of a map store.
#include <cmath>
#include <filesystem>
#include <memory>
#include <string>

#include "commands.h"
#include "perennial/common/error.h"
#include "perennial/common/progress.h"
#include "perennial/map/map_store.h"
#include "perennial/summarization/summarizer.h"

namespace perennial::cli {
namespace {

struct SummarizeArgs {
  std::string map;
  int64_t budget = 0;
  std::string solver = "cbc";
  double time_limit_s = 60.0;
  int64_t min_per_vertex = 30;
  double slack_cost = 10.0;
  double mip_gap = 1e-4;
  bool dry_run = false;
  bool quiet = false;
  bool verbose = false;
};


void RunSummarize(const SummarizeArgs& a) {
  if (a.budget <= 0) {
    throw InputError("--budget must be a positive number of landmarks (got " +
                     std::to_string(a.budget) + ")");
  }
  if (a.min_per_vertex <= 0 || a.min_per_vertex > 1000000) {
    throw InputError("--min-per-vertex must be in 1..1000000 (got " + std::to_string(a.min_per_vertex) + ")");
  }
  if (!std::filesystem::exists(a.map)) throw InputError("--map: no map store at " + a.map);
  summarization::SummarizerOptions o;
  o.problem.budget = static_cast<uint64_t>(a.budget);
  o.problem.min_landmarks_per_vertex = static_cast<uint32_t>(a.min_per_vertex);
  o.problem.slack_cost = a.slack_cost;
  o.solver = summarization::ParseSolver(a.solver);
  o.time_limit_s = a.time_limit_s;
  o.mip_gap = a.mip_gap;
  o.verbose = a.verbose;
  o.show_progress = !a.quiet;
  std::string why;
  if (!o.Check(&why)) throw InputError(why);

  map::MapStore store = map::MapStore::Open(a.map, a.dry_run ? map::OpenMode::kReadOnly
                                                             : map::OpenMode::kOpenExisting);
  const map::MapVersion version_before = store.version();
  map::Map m = [&] {
    Progress p("load " + a.map, 0, !a.quiet);
    map::Map loaded = store.Load();
    p.Finish();
    return loaded;
  }();
  const summarization::SummarizationResult r = summarization::Summarize(m, o);
  map::MapVersion version_after = version_before;
  if (!a.dry_run && !r.removed.empty()) {
    Progress p("remove landmarks", r.removed.size(), !a.quiet);
    map::WriteOptions w;
    w.progress = [&p](const map::WriteProgress& wp) {
      if (std::string(wp.phase) == "remove") p.Update(wp.done);
    };
    version_after = summarization::ApplySummary(r, &store, w);
    p.Finish();
  }
  nlohmann::json report = SummaryJson(r, m.landmarks().size(), version_before, version_after);
  report["map"] = a.map;
  report["min_per_vertex"] = o.problem.min_landmarks_per_vertex;
  report["applied"] = !a.dry_run && !r.removed.empty();
  PrintJson(report);
}

}  // namespace

nlohmann::json SummaryJson(const summarization::SummarizationResult& r, size_t landmarks_before,
                           int64_t version_before, int64_t version_after) {
  return {{"landmarks_before", landmarks_before},
          {"budget", r.budget},
          {"kept", r.kept.size()},
          {"removed", r.removed.size()},
          {"objective", FiniteOrNull(r.objective)},
          {"score", FiniteOrNull(r.score)},
          {"bound", FiniteOrNull(r.bound)},
          {"gap", FiniteOrNull(r.gap)},
          {"relaxation_objective", FiniteOrNull(r.relaxation_objective)},
          {"seconds", r.seconds},
          {"build_seconds", r.build_seconds},
          {"solve_seconds", r.solve_seconds},
          {"solver", std::string(summarization::SolverName(r.solver))},
          {"status", std::string(summarization::StatusName(r.status))},
          {"message", r.message},
          {"total_slack", r.total_slack},
          {"vertices_short", r.vertices_short},
          {"vertices_constrained", r.vertices_constrained},
          {"version_before", version_before},
          {"version", version_after}};
}

void RegisterSummarizeCommands(CLI::App& app) {
  auto a = std::make_shared<SummarizeArgs>();
  CLI::App* cmd = app.add_subcommand(
      "summarize",
      "Keep exactly --budget landmarks of a map (the offline summarization ILP) and commit the "
      "removal as a new map version; prints the report as JSON");
  cmd->add_option("--map", a->map, "map store file (SQLite)")->required();
  cmd->add_option("--budget", a->budget, "landmarks to keep (n_desired, > 0)")->required();
  cmd->add_option("--solver", a->solver, "cbc (exact MILP) or ipopt (relaxation + rounding)")
      ->capture_default_str();
  cmd->add_option("--time-limit", a->time_limit_s, "solver time limit in seconds")
      ->capture_default_str();
  cmd->add_option("--min-per-vertex", a->min_per_vertex,
                  "b: landmarks that should stay visible from every vertex")
      ->capture_default_str();
  cmd->add_option("--slack-cost", a->slack_cost, "λ: cost of one missing landmark at one vertex")
      ->capture_default_str();
  cmd->add_option("--mip-gap", a->mip_gap, "CBC stops at this relative gap")->capture_default_str();
  cmd->add_flag("--dry-run", a->dry_run, "report only; do not change the map");
  cmd->add_flag("--quiet", a->quiet, "no progress on stderr");
  cmd->add_flag("--verbose", a->verbose, "show the solver's log");
  cmd->callback([a] { RunSummarize(*a); });
}

}  // namespace perennial::cli
