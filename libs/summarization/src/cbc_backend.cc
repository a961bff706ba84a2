// The exact MILP with COIN-OR CBC through its C++ API, in two steps under one wall-clock limit:
// the root LP with Clp, which stops it at the deadline, then branch and cut (CbcMain1, the cbc
// command line) from that LP's optimal basis with the time that remains. CBC's own limit binds
// only its search: through Cbc_solve, its root LP ran for more than 13 minutes past a 60 s limit
// (350k landmarks, b = 300).
#include <coin/CbcModel.hpp>
#include <coin/CbcSolver.hpp>
#include <coin/ClpSimplex.hpp>
#include <coin/ClpSolve.hpp>
#include <coin/CoinError.hpp>
#include <coin/OsiClpSolverInterface.hpp>

#include <algorithm>
#include <chrono>
#include <climits>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numeric>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "backends.h"
#include "perennial/common/error.h"

namespace perennial::summarization::internal {
namespace {

using Clock = std::chrono::steady_clock;

double SecondsSince(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

std::string Seconds(double s) {
  char text[32];
  std::snprintf(text, sizeof(text), "%.3g s", s);
  return text;
}

// The instance as a Clp LP with all columns integer. Columns: x_0..x_{N-1}, then ζ_0..ζ_{M-1}.
// Rows: the budget, then one coverage row per vertex.
void LoadProblem(const SummarizationProblem& problem, OsiClpSolverInterface* solver) {
  const uint32_t n = problem.num_columns();
  const uint32_t m = problem.num_rows();
  const uint64_t nonzeros = uint64_t{n} + problem.num_nonzeros() + m;
  if (nonzeros > static_cast<uint64_t>(INT_MAX) || uint64_t{n} + m > static_cast<uint64_t>(INT_MAX)) {
    throw InputError("summarization instance too large for CBC: " + std::to_string(nonzeros) +
                     " non-zeros");
  }
  const int cols = static_cast<int>(n + m);
  const int rows = static_cast<int>(m + 1);
  std::vector<int> start(static_cast<size_t>(cols) + 1);
  std::vector<int> index;
  index.reserve(nonzeros);
  for (uint32_t i = 0; i < n; ++i) {
    start[i] = static_cast<int>(index.size());
    index.push_back(0);
    for (const uint32_t j : problem.Column(i)) index.push_back(static_cast<int>(j + 1));
  }
  for (uint32_t j = 0; j < m; ++j) {
    start[n + j] = static_cast<int>(index.size());
    index.push_back(static_cast<int>(j + 1));
  }
  start[cols] = static_cast<int>(index.size());
  const std::vector<double> value(index.size(), 1.0);
  std::vector<double> col_lb(cols, 0.0);
  std::vector<double> col_ub(cols, 1.0);
  std::vector<double> obj(problem.cost);
  obj.resize(cols, problem.slack_cost);
  // ζ_j never needs to exceed r_j (it would only add cost), so that is its upper bound.
  for (uint32_t j = 0; j < m; ++j) col_ub[n + j] = problem.rhs[j];
  std::vector<double> row_lb(rows);
  std::vector<double> row_ub(rows, solver->getInfinity());
  row_lb[0] = row_ub[0] = static_cast<double>(problem.budget);
  for (uint32_t j = 0; j < m; ++j) row_lb[j + 1] = problem.rhs[j];
  solver->loadProblem(cols, rows, start.data(), index.data(), value.data(), col_lb.data(),
                      col_ub.data(), obj.data(), row_lb.data(), row_ub.data());
  std::vector<int> all(cols);
  std::iota(all.begin(), all.end(), 0);
  solver->setInteger(all.data(), cols);
  solver->setObjSense(1.0);
}

// The row duals of the coverage rows of a (possibly interrupted) LP, clamped to [0, λ] (where
// LagrangianBound clamps them too); empty when Clp has none or they are not finite.
std::vector<double> CoverageDuals(const SummarizationProblem& problem,
                                  const OsiClpSolverInterface& solver) {
  const double* row_price = solver.getRowPrice();
  if (row_price == nullptr) return {};
  // Row 0 is the budget, which LagrangianBound solves exactly.
  std::vector<double> pi(row_price + 1, row_price + 1 + problem.num_rows());
  for (double& v : pi) {
    if (!std::isfinite(v)) return {};
    v = std::clamp(v, 0.0, problem.slack_cost);
  }
  return pi;
}

// The lower bound that the row duals of a (possibly interrupted) LP certify: LagrangianBound holds
// for any multipliers, so even the duals of an LP stopped halfway give a valid bound.
double DualBound(const SummarizationProblem& problem, std::span<const double> duals) {
  if (duals.size() != problem.num_rows()) return std::numeric_limits<double>::quiet_NaN();
  return LagrangianBound(problem, duals);
}

// The warm start as a full solution of the MILP: the kept x_i and the slack ζ_j they need.
std::vector<double> StartSolution(const SummarizationProblem& problem,
                                  std::span<const uint8_t> warm_start) {
  const uint32_t n = problem.num_columns();
  const uint32_t m = problem.num_rows();
  Check(warm_start.size() == n, "SolveWithCbc: warm start of the wrong size");
  std::vector<double> x(size_t{n} + m, 0.0);
  std::vector<uint32_t> cover(m, 0);
  for (uint32_t i = 0; i < n; ++i) {
    if (warm_start[i] == 0) continue;
    x[i] = 1.0;
    for (const uint32_t j : problem.Column(i)) ++cover[j];
  }
  for (uint32_t j = 0; j < m; ++j) {
    if (cover[j] < problem.rhs[j]) x[n + j] = problem.rhs[j] - cover[j];
  }
  return x;
}

// Whether the root LP goes to Clp's barrier rather than its dual simplex. The dual simplex needs a
// few pivots for every coverage row that binds at the LP optimum, and those are about the rows
// that the n best-scored landmarks leave short; the barrier's 15-35 iterations (factorizing
// A·D·Aᵀ) hardly depend on them. Measured on 350k landmarks, 10k rows (Clp 1.17, one core):
//   b = 150:   3 % of the rows short, dual   7 s /   750 pivots, barrier 27 s
//   b = 200:  34 %,                   dual  48 s / 10.6k pivots, barrier 47 s
//   b = 300:  77 %,                   dual > 13 min,             barrier 30-46 s
// and at b <= 100 (none short) the dual takes 5 s, the barrier 21-25 s.
constexpr double kBarrierShortRowFraction = 0.25;

bool PreferBarrier(const SummarizationProblem& problem) {
  const uint32_t n = problem.num_columns();
  std::vector<uint32_t> order(n);
  std::iota(order.begin(), order.end(), 0u);
  const auto budget = static_cast<ptrdiff_t>(std::min<uint64_t>(problem.budget, n));
  std::nth_element(order.begin(), order.begin() + budget, order.end(),
                   [&](uint32_t a, uint32_t b) { return problem.cost[a] < problem.cost[b]; });
  std::vector<uint8_t> best(n, 0);
  for (ptrdiff_t k = 0; k < budget; ++k) best[order[k]] = 1;
  const Evaluation e = Evaluate(problem, best);
  return e.rows_short > kBarrierShortRowFraction * problem.num_rows();
}

// What is returned when CBC gets no incumbent of its own: the warm start (Summarize puts the
// rounding heuristic's selection in its place, also when CBC was given none), with `bound`.
BackendResult Fallback(std::span<const uint8_t> warm_start, double bound, std::string message,
                       std::vector<double> duals,
                       std::string_view returned = "the rounding heuristic's selection") {
  BackendResult r;
  r.row_duals = std::move(duals);
  r.status = SummaryStatus::kHeuristicFallback;
  r.keep.assign(warm_start.begin(), warm_start.end());
  r.bound = bound;
  r.message = std::move(message) + "; returning " + std::string(returned);
  return r;
}

}  // namespace

BackendResult SolveWithCbc(const SummarizationProblem& problem, const SummarizerOptions& options,
                           std::span<const uint8_t> warm_start, bool branch_and_cut) {
  const Clock::time_point start = Clock::now();
  const double limit = options.time_limit_s;
  const uint32_t n = problem.num_columns();
  // CbcMain0 gives the model and its solver the settings of the cbc command line, Clp's among
  // them; the root LP below is solved with those, in the solver that branch and cut then starts
  // from. (The instance is loaded into the model's own copy of the solver, not copied into it.)
  CbcModel model{OsiClpSolverInterface()};
  CbcSolverUsefulData data;
  CbcMain0(model, data);
  data.noPrinting_ = !options.verbose;
  auto* solver = dynamic_cast<OsiClpSolverInterface*>(model.solver());
  Check(solver != nullptr, "SolveWithCbc: CBC does not hold a Clp solver");
  LoadProblem(problem, solver);
  const int log_level = options.verbose ? 1 : 0;
  solver->messageHandler()->setLogLevel(log_level);
  ClpSimplex* clp = solver->getModelPtr();
  clp->setLogLevel(log_level);

  // The root LP. Clp checks the wall clock between iterations (the barrier's take about 1 s each
  // on 350k landmarks) and stops with status 3 as for an iteration limit; CbcMain1 would solve
  // the same LP first without looking at its time limit.
  const bool barrier = PreferBarrier(problem);
  ClpSolve root_lp_options;
  root_lp_options.setSolveType(barrier ? ClpSolve::useBarrier : ClpSolve::useDual);
  solver->setSolveOptions(root_lp_options);
  clp->setMaximumWallSeconds(std::max(0.0, limit - SecondsSince(start)));  // from now on
  const Clock::time_point lp_start = Clock::now();
  solver->initialSolve();
  // CbcMain1 solves the root LP again, and must do it with OsiClp's default (the dual simplex)
  // from the optimal basis found here: 0 pivots, where a barrier would start over.
  solver->setSolveOptions(ClpSolve());
  const double lp_seconds = SecondsSince(lp_start);
  const int lp_iterations = solver->getIterationCount();
  const std::string lp_method = barrier ? "barrier" : "dual simplex";
  std::vector<double> duals = CoverageDuals(problem, *solver);
  if (!solver->isProvenOptimal()) {
    const double bound = DualBound(problem, duals);
    // Clp's secondary status 9: status 3 (a limit) reached through the time limit.
    BackendResult r =
        clp->status() == 3 && clp->secondaryStatus() == 9
            ? Fallback(warm_start, bound,
                       "CBC: the root LP hit the time limit of " + Seconds(limit) + " after " +
                           std::to_string(lp_iterations) + " iterations of the " + lp_method,
                       std::move(duals))
            : Fallback(warm_start, bound,
                       "CBC: the root LP ended without an optimum (Clp status " +
                           std::to_string(clp->status()) + ", secondary " +
                           std::to_string(clp->secondaryStatus()) + ") after " + Seconds(lp_seconds),
                       std::move(duals));
    r.lp_seconds = lp_seconds;
    return r;
  }
  // The bound of the LP optimum, recomputed exactly from its duals (Clp's objective carries its
  // primal tolerances).
  double lp_bound = DualBound(problem, duals);
  if (!std::isfinite(lp_bound)) lp_bound = solver->getObjValue();
  const std::string lp_part = "root LP " + Seconds(lp_seconds) + " (" + lp_method + ", " +
                              std::to_string(lp_iterations) + " iterations)";
  // The LP optimum rounded and repaired (RoundAndRepair from the fractional x) becomes the
  // incumbent when it beats the warm start: where coverage binds, the LP is nearly integral and
  // its rounding is far better than the rounding from -q (350k landmarks, b = 300: 3,229,054 in
  // 0.5 s against 6,464,079 for the warm start, the LP bound at 3,228,815; from the warm start,
  // 36 s of branch and cut had reached 3,229,420).
  std::vector<uint8_t> incumbent(warm_start.begin(), warm_start.end());
  double incumbent_objective = warm_start.empty() ? std::numeric_limits<double>::infinity()
                                                  : Evaluate(problem, warm_start).objective;
  std::string incumbent_name = "the rounding heuristic's selection";
  uint64_t lp_rounding_swaps = 0;
  if (const double* lp_x = solver->getColSolution(); lp_x != nullptr) {
    RepairStats stats;
    std::vector<uint8_t> rounded = RoundAndRepair(problem, std::span<const double>(lp_x, n), &stats);
    const double rounded_objective = Evaluate(problem, rounded).objective;
    if (rounded_objective < incumbent_objective) {
      incumbent = std::move(rounded);
      incumbent_objective = rounded_objective;
      incumbent_name = "the root LP's solution, rounded and repaired";
      lp_rounding_swaps = stats.coverage_swaps + stats.score_swaps;
    }
  }
  const auto fallback = [&](std::string message) {
    BackendResult r = Fallback(incumbent, lp_bound, std::move(message), std::move(duals), incumbent_name);
    r.repair_swaps = lp_rounding_swaps;
    r.lp_seconds = lp_seconds;
    return r;
  };
  // The incumbent with the root LP's bound and duals, and no branch and cut.
  const auto root_result = [&](SummaryStatus status, std::string message) {
    BackendResult r;
    r.keep = incumbent;
    r.bound = lp_bound;
    r.row_duals = std::move(duals);
    r.repair_swaps = lp_rounding_swaps;
    r.lp_seconds = lp_seconds;
    r.status = status;
    r.message = std::move(message);
    return r;
  };
  if (!incumbent.empty()) {
    // When the LP bound already proves the incumbent within mip_gap, CBC would only prune its
    // root by the incumbent's cutoff, after 7 s CPU of setting up its heuristics and cut
    // generators (each copies the 5M-non-zero matrix; 350k landmarks, b = 30).
    if (incumbent_objective - lp_bound <= options.mip_gap * std::abs(lp_bound)) {
      return root_result(SummaryStatus::kOptimal, "CBC: the root LP bound proves " + incumbent_name +
                                                      " optimal within mip_gap " + std::to_string(options.mip_gap) +
                                                      "; no branch and cut needed; " + lp_part);
    }
  }
  if (!branch_and_cut) {
    return root_result(SummaryStatus::kTimeLimit,
                       "CBC: root LP only (no branch and cut asked); returning " + incumbent_name + "; " + lp_part);
  }
  if (SecondsSince(start) >= limit) {
    return fallback("CBC: the root LP took the whole time limit of " + Seconds(limit) +
                    "; no time left for branch and cut");
  }

  // Branch and cut from the LP's optimal basis. CBC looks at its limit between steps only, and one
  // step can be a long LP: a feasibility pump pass ran 25 s past the limit (b = 300, the call
  // ended 12-19 s late). So Clp keeps stopping every LP at the deadline. CBC takes an LP stopped
  // there for an infeasible one and prunes, and its last LP, which cleans up the incumbent, then
  // leaves a vector that is no selection (105 fractional values, 149,964 kept of 150,000); so
  // when CBC ends past the deadline, its proof and bound are not used, and an incumbent that is
  // not a selection is rounded and repaired. (The deadline set above stays in force: it is an
  // instant, and CBC's copies of the solver carry it.)
  model.setLogLevel(log_level);
  model.setAllowableFractionGap(options.mip_gap);
  // The warm start goes in as the incumbent, not as a MIP start: CbcMain1 completes a MIP start
  // by a "reduced search" (10-20 s here) although every column is given. It is feasible by
  // construction, so CBC is told not to check it (the check ran for more than 19 min of CPU at
  // b = 300 before it was stopped).
  if (!incumbent.empty()) {
    const std::vector<double> x = StartSolution(problem, incumbent);
    model.setBestSolution(x.data(), static_cast<int>(x.size()), incumbent_objective, false);
  }
  // CBC counts CPU time unless told otherwise; the limit is a promise about the wall clock.
  // CGL preprocessing finds nothing to tighten in an all-ones 0/1 matrix but costs several times
  // the root LP (measured: 5.0 s vs 2.2 s CPU on 100k landmarks).
  std::vector<std::string> args = {"perennial", "-timeMode", "elapsed", "-preprocess", "off"};
  for (const auto& [name, setting] : options.cbc_parameters) {
    args.push_back("-" + name);
    args.push_back(setting);
  }
  args.emplace_back("-solve");
  args.emplace_back("-quit");
  std::vector<const char*> argv;
  for (const std::string& a : args) argv.push_back(a.c_str());
  model.setMaximumSeconds(std::max(0.0, limit - SecondsSince(start)));
  try {
    CbcMain1(static_cast<int>(argv.size()), argv.data(), model, nullptr, data);
  } catch (const CoinError& e) {
    throw Error("CBC failed in " + e.className() + "::" + e.methodName() + ": " + e.message());
  }

  const double seconds = SecondsSince(start);
  const bool past_deadline = seconds > limit;
  // CBC reports ±1e50-ish sentinels when it has no bound of its own; lp_bound is one anyway.
  const double cbc_bound = model.getBestPossibleObjValue();
  const double bound = !past_deadline && std::isfinite(cbc_bound) && std::abs(cbc_bound) < 1e40
                           ? std::max(lp_bound, cbc_bound)
                           : lp_bound;
  const double* solution = model.bestSolution();
  if (solution == nullptr) {
    lp_bound = bound;
    return fallback("CBC found no incumbent within the time limit of " + Seconds(limit));
  }
  BackendResult r;
  r.bound = bound;
  r.lp_seconds = lp_seconds;
  r.keep.assign(n, 0);
  uint64_t kept = 0;
  for (uint32_t i = 0; i < n; ++i) {
    r.keep[i] = solution[i] > 0.5 ? 1 : 0;
    kept += r.keep[i];
  }
  std::string repair;
  if (kept != problem.budget) {
    RepairStats stats;
    r.keep = RoundAndRepair(problem, std::span<const double>(solution, n), &stats);
    r.repair_swaps = stats.coverage_swaps + stats.score_swaps;
    repair = "; its incumbent held " + std::to_string(kept) +
             " landmarks and was rounded and repaired";
  }
  if (incumbent_objective < Evaluate(problem, r.keep).objective) {
    lp_bound = bound;
    return fallback("CBC's incumbent" + repair + " is worse than its start");
  }
  r.row_duals = std::move(duals);
  if (past_deadline) {
    r.status = SummaryStatus::kTimeLimit;
    r.message = "CBC: stopped by the time limit of " + Seconds(limit) + " (after " +
                Seconds(seconds) + ", its LPs cut short: the root LP's bound)" + repair + "; " +
                lp_part;
    return r;
  }
  if (model.isProvenOptimal()) {
    r.status = SummaryStatus::kOptimal;
    r.message = "CBC: optimal within mip_gap " + std::to_string(options.mip_gap) + " after " +
                std::to_string(model.getNodeCount()) + " nodes" + repair + "; " + lp_part;
  } else if (model.isSecondsLimitReached()) {
    r.status = SummaryStatus::kTimeLimit;
    r.message = "CBC: stopped at the time limit of " + Seconds(limit) + " (after " +
                Seconds(seconds) + ") with an incumbent" + repair + "; " + lp_part;
  } else {
    r.status = SummaryStatus::kTimeLimit;
    r.message = "CBC: stopped (status " + std::to_string(model.status()) + ", secondary " +
                std::to_string(model.secondaryStatus()) + ") with an incumbent" + repair + "; " +
                lp_part;
  }
  return r;
}

}  // namespace perennial::summarization::internal
