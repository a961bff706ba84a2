#pragma once
// Offline map summarization: choose which landmarks a map keeps under a landmark budget by
// solving the integer program of problem.h, with one of two back-ends, and commit the removal as
// one new map version.
//
//  - kCbc: the exact MILP with COIN-OR CBC (branch and cut), under a wall-clock time limit that
//    covers its root LP too. It starts from the rounding heuristic's selection (CBC's first
//    incumbent), so it returns at least that. The root LP is solved first, by Clp's dual simplex
//    or, when coverage binds at many vertices, its barrier, and Clp stops it at the limit: then
//    the heuristic's selection is returned (kHeuristicFallback, the message says so) with the
//    Lagrangian bound of the interrupted LP's duals. The LP's optimum, rounded and repaired, takes
//    the heuristic's place when it is better (the usual case when coverage binds). When the LP
//    bound proves that selection within mip_gap, it is returned as optimal without branch and
//    cut. Otherwise branch and cut starts from the LP's optimal basis, with that selection as its
//    incumbent, in the time that remains; CBC checks its limit between steps
//    (heuristic passes, rounds of cuts, its own setup), so this part can end some seconds late
//    (measured in bench/summarization). When CBC stops at the limit with an incumbent, that
//    incumbent is returned with its gap. When the heuristic is already certified within mip_gap
//    by the zero-multiplier Lagrangian bound, CBC is not called at all (certify_start). Instances
//    of more than 3·block_columns landmarks are solved by CBC on spatial blocks instead (see
//    SummarizerOptions::block_columns).
//  - kIpopt: the continuous relaxation (0 ≤ x ≤ 1, ζ ≥ 0) with Ipopt's interior-point method, then
//    RoundAndRepair from the fractional x. The bound is the Lagrangian bound of the relaxation's
//    row multipliers, so the reported gap is a certified upper bound on the distance to the
//    integer optimum.
//
// Every objective, slack and gap in the result is recomputed from the returned selection
// (Evaluate), not taken from the solver, so both back-ends are measured the same way.
#include <cstddef>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "perennial/common/progress.h"
#include "perennial/map/commit.h"
#include "perennial/map/map.h"
#include "perennial/map/map_store.h"
#include "perennial/map/types.h"
#include "perennial/summarization/problem.h"

namespace perennial::summarization {

enum class SummarizerSolver { kCbc, kIpopt };

// "cbc" / "ipopt".
std::string_view SolverName(SummarizerSolver solver);
// Inverse of SolverName; throws InputError naming `name` otherwise.
SummarizerSolver ParseSolver(std::string_view name);

enum class SummaryStatus {
  kUnderBudget,        // the map holds at most `budget` landmarks: nothing removed, no solve
  kOptimal,            // CBC proved optimality (within mip_gap)
  kTimeLimit,          // stopped at the time limit with an incumbent (CBC) or an iterate (Ipopt)
  kHeuristicFallback,  // CBC had no incumbent of its own (e.g. the root LP hit the time limit):
                       // the rounding heuristic's selection (from -q, or from the root LP)
  kRounded,            // Ipopt solved the relaxation; its solution was rounded and repaired
};

// "under_budget", "optimal", "time_limit", "heuristic_fallback", "rounded".
std::string_view StatusName(SummaryStatus status);

struct SummarizerOptions {
  ProblemOptions problem;  // budget, b, weights of q, λ
  SummarizerSolver solver = SummarizerSolver::kCbc;
  // Wall-clock limit of the solver call in seconds, > 0 (CBC: its root LP and branch and cut, see
  // above; Ipopt: checked after every interior-point iteration, the last iterate is then rounded).
  double time_limit_s = 60.0;
  // CBC stops once (objective - bound) / |objective| <= mip_gap (0: prove optimality).
  double mip_gap = 1e-4;
  // Pass the rounding heuristic's selection (from -q) to CBC as its starting incumbent.
  bool cbc_warm_start = true;
  // Before calling CBC, compare the rounding heuristic's selection with the zero-multiplier
  // Lagrangian bound (the n best costs); when they agree within mip_gap the selection is
  // certified optimal and CBC is not run (the common case when coverage does not bind).
  bool certify_start = true;
  // CBC on spatial blocks of about this many landmarks when the instance holds more than
  // 3·block_columns of them (0: always the monolithic MILP). The monolithic root LP is the wall
  // at fleet scale (Clp's barrier at b = 300: 26-27 s on 350k landmarks, where a pass over 7
  // blocks of 50k takes 14-16 s, and 71 s on 1M, against 32 s for 20 blocks; at 120k, 2.4
  // blocks, one pass costs what the LP does; bench/summarization/README.md). Each block's MILP, with the rest of
  // the selection fixed and the block's kept count as its budget, is solved to its root LP and
  // rounded, one block after the other, in passes whose cuts move by half a block, under the same
  // time limit (decomposition.cc). The bound is the Lagrangian bound of the blocks' LP duals, a
  // valid bound of the whole problem (at most its LP bound), so the gap is certified as for the
  // monolithic MILP; status kOptimal when it is within mip_gap, kTimeLimit otherwise. The
  // selection is exact (Σx = n, the slack it needs) whatever the limit.
  uint32_t block_columns = 50000;
  // Extra CBC command-line parameters (name, value), e.g. {"preprocess", "off"}, applied after
  // the defaults to branch and cut (the root LP is solved before it, with CBC's Clp settings);
  // for experiments and benchmarks.
  std::vector<std::pair<std::string, std::string>> cbc_parameters;
  // Let the solvers print their logs (stdout); otherwise they are silent.
  bool verbose = false;
  // One step, "summarize (<solver>)" of unknown size, when the map is over budget (none when
  // empty).
  ProgressCallback progress;

  bool Check(std::string* why) const;
};

struct SummarizationResult {
  map::MapVersion map_version = 0;  // version of the map that was summarized
  uint64_t budget = 0;
  // Ids of the landmarks to keep / remove, sorted; together every landmark of the map.
  std::vector<map::LandmarkId> kept;
  std::vector<map::LandmarkId> removed;
  SummarizerSolver solver = SummarizerSolver::kCbc;
  SummaryStatus status = SummaryStatus::kUnderBudget;
  std::string message;  // one line on how the result was reached (fallbacks, limits)
  // qᵀx + λ·1ᵀζ of the selection, its qᵀx part, and the best known lower bound on the optimum
  // (the solver's bound or the Lagrangian bound, whichever is higher). Under budget, bound ==
  // objective.
  double objective = 0.0;
  double score = 0.0;
  double bound = 0.0;
  // (objective - bound) / max(|bound|, 1e-9) >= 0: the relative distance to the optimum at most.
  double gap = 0.0;
  // Ipopt only: the objective of the relaxation's solution (NaN for the other back-end).
  double relaxation_objective = 0.0;
  // Σζ: landmark shortfall absorbed by slack over all vertices, and how many vertices are short.
  uint64_t total_slack = 0;
  uint32_t vertices_short = 0;
  uint32_t vertices_constrained = 0;  // rows of the problem (vertices that observe something)
  uint64_t repair_swaps = 0;          // swaps made by the rounding heuristic
  double build_seconds = 0.0;         // building the sparse instance
  double solve_seconds = 0.0;         // the solver call(s) and the repair
  double seconds = 0.0;               // everything
};

// Summarizes `map` under `options`. Throws InputError if `options` is invalid. A map holding at
// most `budget` landmarks is returned unchanged (status kUnderBudget); otherwise exactly
// `budget` landmarks are kept.
SummarizationResult Summarize(const map::Map& map, const SummarizerOptions& options);

// The same on a prepared instance (benchmarks, tests): `landmark_ids` maps columns to ids and
// `map_version` is copied into the result.
SummarizationResult Summarize(const SummarizationProblem& problem,
                              const std::vector<map::LandmarkId>& landmark_ids,
                              map::MapVersion map_version, const SummarizerOptions& options);

// Commits the removal of `result` to `store` as one transaction (one new version) with a
// description naming the solver, budget and objective; returns the new version, or the current
// one when nothing is removed. Throws InputError if the store is not at result.map_version (the
// result was computed on another version of the map) and whatever RemoveLandmarks throws.
map::MapVersion ApplySummary(const SummarizationResult& result, map::MapStore* store,
                             const map::WriteOptions& write_options = {});

// The description ApplySummary commits, e.g. "summarize cbc budget 150000 objective -2.1e5 gap
// 0.01%".
std::string SummaryDescription(const SummarizationResult& result);

// The removal of `result` as a commit for a map store that other writers share: based on
// result.map_version, described by SummaryDescription; map::ApplyCommit refuses it as stale once
// the map has moved on (summarize the current map again then). An under-budget result gives a
// removal of nothing, which commits nothing.
map::Commit RemovalCommit(const SummarizationResult& result);

// A store's map summarized, and its removal committed.
struct StoreSummary {
  SummarizationResult result;  // of the attempt that committed (or of the only one)
  size_t landmarks_before = 0;  // landmarks of the map summarized
  map::MapVersion version_before = 0;  // its version (result.map_version)
  // The store's version after the removal; version_before when nothing was removed or applied.
  map::MapVersion version = 0;
  bool applied = false;  // a removal was committed
  int attempts = 1;      // summarizations of the map, 1 + the stale removals prepared again
};

struct StoreSummaryOptions {
  // Commit the removal; false: a dry run (the store may then be read-only).
  bool apply = true;
  // How often the map is summarized when another writer's commit makes the removal stale before
  // it is committed (each attempt on the map as it is then), >= 1.
  int max_attempts = 3;
  // When not empty, the removal is committed under this id (map::WriteOptions::commit_id): a
  // writer that died learns from the map whether it was (MapStore::AppliedCommit).
  std::string commit_id;

  bool Check(std::string* why) const;
};

// Loads the map in `store`, summarizes it under `options` and commits the removal as one new
// version (map::ApplyCommit of RemovalCommit, so a map that another writer moved in between is
// summarized again: the removal was chosen for the map it saw). Reports the steps "load <file>",
// the summarizer's, and "remove landmarks" (in landmarks) to options.progress. Throws InputError
// for options that do not Check, Error when the removal was still stale after max_attempts, and
// what the store throws.
StoreSummary SummarizeStore(map::MapStore& store, const SummarizerOptions& options,
                            const StoreSummaryOptions& store_options = {});

// The report `perennial summarize` and `perennial ingest` print: the figures of `result` (NaN as
// null), the map's landmarks before, and its versions before and after the removal.
nlohmann::json SummaryJson(const SummarizationResult& result, size_t landmarks_before,
                           map::MapVersion version_before, map::MapVersion version_after);
// The same for a store's summary.
nlohmann::json SummaryJson(const StoreSummary& summary);

}  // namespace perennial::summarization
