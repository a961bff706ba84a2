// perennial summarize: the offline landmark-budget summarization of a map store.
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
  ProgressPrinter progress(!a.quiet);
  o.progress = progress.Callback();
  std::string why;
  if (!o.Check(&why)) throw InputError(why);

  map::MapStore store = map::MapStore::Open(a.map, a.dry_run ? map::OpenMode::kReadOnly
                                                             : map::OpenMode::kOpenExisting);
  summarization::StoreSummaryOptions store_options;
  store_options.apply = !a.dry_run;
  const summarization::StoreSummary summary = summarization::SummarizeStore(store, o, store_options);
  progress.Finish();
  nlohmann::json report = summarization::SummaryJson(summary);
  report["map"] = a.map;
  report["min_per_vertex"] = o.problem.min_landmarks_per_vertex;
  report["applied"] = summary.applied;
  PrintJson(report);
}

}  // namespace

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
