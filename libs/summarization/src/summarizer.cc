#include "perennial/summarization/summarizer.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <set>

#include "backends.h"
#include "perennial/common/error.h"
#include "perennial/common/progress.h"

namespace perennial::summarization {
namespace {

using Clock = std::chrono::steady_clock;

double SecondsSince(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

void RequireValid(const SummarizerOptions& options) {
  std::string why;
  if (!options.Check(&why)) throw InputError("summarizer options: " + why);
}

}  // namespace

std::string_view SolverName(SummarizerSolver solver) {
  switch (solver) {
    case SummarizerSolver::kCbc:
      return "cbc";
    case SummarizerSolver::kIpopt:
      return "ipopt";
  }
  return "unknown";
}

SummarizerSolver ParseSolver(std::string_view name) {
  if (name == "cbc") return SummarizerSolver::kCbc;
  if (name == "ipopt") return SummarizerSolver::kIpopt;
  throw InputError("unknown summarization solver '" + std::string(name) +
                   "' (expected cbc or ipopt)");
}

std::string_view StatusName(SummaryStatus status) {
  switch (status) {
    case SummaryStatus::kUnderBudget:
      return "under_budget";
    case SummaryStatus::kOptimal:
      return "optimal";
    case SummaryStatus::kTimeLimit:
      return "time_limit";
    case SummaryStatus::kHeuristicFallback:
      return "heuristic_fallback";
    case SummaryStatus::kRounded:
      return "rounded";
  }
  return "unknown";
}

bool SummarizerOptions::Check(std::string* why) const {
  if (!problem.Check(why)) return false;
  const auto fail = [why](const std::string& message) {
    if (why != nullptr) *why = message;
    return false;
  };
  if (!(time_limit_s > 0.0) || !std::isfinite(time_limit_s)) {
    return fail("time_limit_s must be a finite number of seconds > 0");
  }
  if (!(mip_gap >= 0.0) || mip_gap >= 1.0) return fail("mip_gap must be in [0, 1)");
  return true;
}

SummarizationResult Summarize(const SummarizationProblem& problem,
                              const std::vector<map::LandmarkId>& landmark_ids,
                              map::MapVersion map_version, const SummarizerOptions& options) {
  RequireValid(options);
  Check(landmark_ids.size() == problem.num_columns(),
        "Summarize: " + std::to_string(landmark_ids.size()) + " ids for " +
            std::to_string(problem.num_columns()) + " landmarks");
  const Clock::time_point start = Clock::now();
  SummarizationResult r;
  r.map_version = map_version;
  r.budget = problem.budget;
  r.solver = options.solver;
  r.vertices_constrained = problem.num_rows();
  r.relaxation_objective = std::numeric_limits<double>::quiet_NaN();

  std::vector<uint8_t> keep;
  if (problem.num_columns() <= problem.budget) {
    keep.assign(problem.num_columns(), 1);
    r.status = SummaryStatus::kUnderBudget;
    r.message = "the map holds " + std::to_string(problem.num_columns()) +
                " landmarks, within the budget of " + std::to_string(problem.budget) +
                ": nothing to remove";
  } else {
    ReportProgress(options.progress, "summarize (" + std::string(SolverName(options.solver)) + ")", 0, 0);
    internal::BackendResult b;
    if (options.solver == SummarizerSolver::kCbc) {
      std::vector<uint8_t> start_selection;
      std::vector<double> by_cost(problem.num_columns());
      for (uint32_t i = 0; i < problem.num_columns(); ++i) by_cost[i] = -problem.cost[i];
      RepairStats stats;
      start_selection = RoundAndRepair(problem, by_cost, &stats);
      const double start_objective = Evaluate(problem, start_selection).objective;
      const double zero_bound = LagrangianBound(problem, {});
      if (options.certify_start && start_objective - zero_bound <= options.mip_gap * std::abs(zero_bound)) {
        // The bound proves the heuristic's selection optimal within mip_gap, which is all that
        // CBC would prove.
        b.keep = std::move(start_selection);
        b.status = SummaryStatus::kOptimal;
        b.repair_swaps = stats.coverage_swaps + stats.score_swaps;
        b.message = "the rounding heuristic's selection is within mip_gap of the Lagrangian bound; CBC not needed";
      } else {
        if (options.block_columns > 0 && problem.num_columns() > 3 * uint64_t{options.block_columns}) {
          // The blocks start from the heuristic's selection whatever cbc_warm_start says: their
          // budgets are its counts.
          b = internal::SolveInBlocks(problem, options, start_selection);
        } else {
          b = internal::SolveWithCbc(problem, options,
                                     options.cbc_warm_start ? std::span<const uint8_t>(start_selection)
                                                            : std::span<const uint8_t>());
        }
        if (b.status == SummaryStatus::kHeuristicFallback) {
          // CBC was given no warm start and found nothing (not even by rounding its root LP).
          if (b.keep.empty()) b.keep = std::move(start_selection);
          if (b.repair_swaps == 0) b.repair_swaps = stats.coverage_swaps + stats.score_swaps;
        }
      }
    } else {
      b = internal::SolveWithIpopt(problem, options);
    }
    keep = std::move(b.keep);
    r.status = b.status;
    r.message = std::move(b.message);
    r.relaxation_objective = b.relaxation_objective;
    r.repair_swaps = b.repair_swaps;
    r.bound = LagrangianBound(problem, {});
    if (std::isfinite(b.bound)) r.bound = std::max(r.bound, b.bound);
  }

  const Evaluation e = Evaluate(problem, keep);
  if (r.status != SummaryStatus::kUnderBudget) {
    Check(e.kept == problem.budget, "Summarize: " + std::to_string(e.kept) +
                                        " landmarks kept for a budget of " +
                                        std::to_string(problem.budget));
  }
  r.objective = e.objective;
  r.score = e.score;
  r.total_slack = e.total_slack;
  r.vertices_short = e.rows_short;
  if (r.status == SummaryStatus::kUnderBudget) r.bound = r.objective;
  // Solver bounds carry their tolerances: never report a negative gap.
  r.bound = std::min(r.bound, r.objective);
  r.gap = (r.objective - r.bound) / std::max(std::abs(r.bound), 1e-9);
  r.kept.reserve(e.kept);
  r.removed.reserve(problem.num_columns() - e.kept);
  for (uint32_t i = 0; i < problem.num_columns(); ++i) {
    (keep[i] != 0 ? r.kept : r.removed).push_back(landmark_ids[i]);
  }
  std::sort(r.kept.begin(), r.kept.end());
  std::sort(r.removed.begin(), r.removed.end());
  r.solve_seconds = SecondsSince(start);
  r.seconds = r.solve_seconds;
  return r;
}

SummarizationResult Summarize(const map::Map& map, const SummarizerOptions& options) {
  RequireValid(options);
  const Clock::time_point start = Clock::now();
  const SummarizationProblem problem = BuildProblem(map, options.problem);
  std::vector<map::LandmarkId> ids;
  ids.reserve(map.landmarks().size());
  for (const map::Landmark& l : map.landmarks()) ids.push_back(l.id);
  const double build_s = SecondsSince(start);
  SummarizationResult r = Summarize(problem, ids, map.version(), options);
  r.build_seconds = build_s;
  r.seconds = SecondsSince(start);
  return r;
}

std::string SummaryDescription(const SummarizationResult& r) {
  char text[256];
  std::snprintf(text, sizeof(text),
                "summarize %s budget %llu objective %.6g bound %.6g gap %.4g%% slack %llu (%s)",
                std::string(SolverName(r.solver)).c_str(),
                static_cast<unsigned long long>(r.budget), r.objective, r.bound, 100.0 * r.gap,
                static_cast<unsigned long long>(r.total_slack),
                std::string(StatusName(r.status)).c_str());
  return text;
}

map::Commit RemovalCommit(const SummarizationResult& result) {
  return {result.map_version, map::Removal{result.removed, SummaryDescription(result)}};
}

nlohmann::json SummaryJson(const SummarizationResult& r, size_t landmarks_before, map::MapVersion version_before,
                           map::MapVersion version_after) {
  const auto finite_or_null = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); };
  return {{"landmarks_before", landmarks_before},
          {"budget", r.budget},
          {"kept", r.kept.size()},
          {"removed", r.removed.size()},
          {"objective", finite_or_null(r.objective)},
          {"score", finite_or_null(r.score)},
          {"bound", finite_or_null(r.bound)},
          {"gap", finite_or_null(r.gap)},
          {"relaxation_objective", finite_or_null(r.relaxation_objective)},
          {"seconds", r.seconds},
          {"build_seconds", r.build_seconds},
          {"solve_seconds", r.solve_seconds},
          {"solver", std::string(SolverName(r.solver))},
          {"status", std::string(StatusName(r.status))},
          {"message", r.message},
          {"total_slack", r.total_slack},
          {"vertices_short", r.vertices_short},
          {"vertices_constrained", r.vertices_constrained},
          {"version_before", version_before},
          {"version", version_after}};
}

nlohmann::json SummaryJson(const StoreSummary& summary) {
  return SummaryJson(summary.result, summary.landmarks_before, summary.version_before, summary.version);
}

bool StoreSummaryOptions::Check(std::string* why) const {
  if (max_attempts >= 1) return true;
  if (why != nullptr) *why = "max_attempts must be >= 1";
  return false;
}

StoreSummary SummarizeStore(map::MapStore& store, const SummarizerOptions& options,
                            const StoreSummaryOptions& store_options) {
  RequireValid(options);
  std::string why;
  if (!store_options.Check(&why)) throw InputError("store summary options: " + why);
  StoreSummary summary;
  for (summary.attempts = 1;; ++summary.attempts) {
    ReportProgress(options.progress, "load " + store.path().filename().string(), 0, 0);
    const map::Map map = store.Load();
    summary.result = Summarize(map, options);
    summary.landmarks_before = map.landmarks().size();
    summary.version_before = summary.version = map.version();
    if (!store_options.apply || summary.result.removed.empty()) return summary;
    const uint64_t total = summary.result.removed.size();
    ReportProgress(options.progress, "remove landmarks", 0, total);
    map::WriteOptions write;
    write.progress = [&](const map::WriteProgress& w) {
      if (std::string_view(w.phase) == "remove") ReportProgress(options.progress, "remove landmarks", w.done, total);
    };
    write.commit_id = store_options.commit_id;
    const map::CommitOutcome outcome = map::ApplyCommit(store, RemovalCommit(summary.result), write);
    if (outcome.applied) {
      ReportProgress(options.progress, "remove landmarks", total, total);
      summary.version = outcome.version;
      summary.applied = true;
      return summary;
    }
    if (!outcome.stale) throw InputError("summarization of " + store.path().string() + ": " + outcome.reason);
    if (summary.attempts >= store_options.max_attempts) {
      throw Error("summarization of " + store.path().string() + ": the map moved on before each of " +
                  std::to_string(summary.attempts) + " removals could be committed; the last: " + outcome.reason);
    }
  }
}

map::MapVersion ApplySummary(const SummarizationResult& result, map::MapStore* store,
                             const map::WriteOptions& write_options) {
  Check(store != nullptr, "ApplySummary: no store");
  if (store->version() != result.map_version) {
    throw InputError("ApplySummary: the summary was computed on map version " +
                     std::to_string(result.map_version) + " but " + store->path().string() +
                     " is at version " + std::to_string(store->version()));
  }
  if (result.removed.empty()) return store->version();
  const std::set<map::LandmarkId> removed(result.removed.begin(), result.removed.end());
  return store->RemoveLandmarks(removed, SummaryDescription(result), write_options);
}

}  // namespace perennial::summarization
