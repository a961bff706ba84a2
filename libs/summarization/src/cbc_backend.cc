// The exact MILP with COIN-OR CBC through its C interface.
#include <coin/Cbc_C_Interface.h>

#include <climits>
#include <limits>
#include <cmath>
#include <memory>

#include "backends.h"
#include "perennial/common/error.h"

namespace perennial::summarization::internal {
namespace {

struct CbcDeleter {
  void operator()(Cbc_Model* m) const { Cbc_deleteModel(m); }
};

}  // namespace

BackendResult SolveWithCbc(const SummarizationProblem& problem, const SummarizerOptions& options,
                           std::span<const uint8_t> warm_start) {
  const uint32_t n = problem.num_columns();
  const uint32_t m = problem.num_rows();
  // Columns: x_0..x_{N-1}, then ζ_0..ζ_{M-1}. Rows: the budget, then one coverage row per vertex.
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
  std::vector<double> row_ub(rows, std::numeric_limits<double>::max());
  row_lb[0] = row_ub[0] = static_cast<double>(problem.budget);
  for (uint32_t j = 0; j < m; ++j) row_lb[j + 1] = problem.rhs[j];

  std::unique_ptr<Cbc_Model, CbcDeleter> model(Cbc_newModel());
  Cbc_loadProblem(model.get(), cols, rows, start.data(), index.data(), value.data(), col_lb.data(),
                  col_ub.data(), obj.data(), row_lb.data(), row_ub.data());
  for (int c = 0; c < cols; ++c) Cbc_setInteger(model.get(), c);
  Cbc_setObjSense(model.get(), 1.0);
  Cbc_setLogLevel(model.get(), options.verbose ? 1 : 0);
  // CBC counts CPU time unless told otherwise; the limit is a promise about the wall clock.
  Cbc_setParameter(model.get(), "timeMode", "elapsed");
  Cbc_setMaximumSeconds(model.get(), options.time_limit_s);
  Cbc_setAllowableFractionGap(model.get(), options.mip_gap);
  // CGL preprocessing finds nothing to tighten in an all-ones 0/1 matrix but costs several times
  // the root LP (measured: 5.0 s vs 2.2 s CPU on 100k landmarks).
  Cbc_setParameter(model.get(), "preprocess", "off");
  for (const auto& [name, setting] : options.cbc_parameters) {
    Cbc_setParameter(model.get(), name.c_str(), setting.c_str());
  }
  if (!warm_start.empty()) {
    Check(warm_start.size() == n, "SolveWithCbc: warm start of the wrong size");
    std::vector<int> idx;
    std::vector<double> val;
    std::vector<uint32_t> cover(m, 0);
    for (uint32_t i = 0; i < n; ++i) {
      if (warm_start[i] == 0) continue;
      idx.push_back(static_cast<int>(i));
      val.push_back(1.0);
      for (const uint32_t j : problem.Column(i)) ++cover[j];
    }
    for (uint32_t j = 0; j < m; ++j) {
      if (cover[j] >= problem.rhs[j]) continue;
      idx.push_back(static_cast<int>(n + j));
      val.push_back(problem.rhs[j] - cover[j]);
    }
    Cbc_setMIPStartI(model.get(), static_cast<int>(idx.size()), idx.data(), val.data());
  }

  Cbc_solve(model.get());

  BackendResult r;
  const double* solution = Cbc_bestSolution(model.get());
  const double bound = Cbc_getBestPossibleObjValue(model.get());
  // CBC reports ±1e50-ish sentinels when it has no bound (e.g. stopped before the root LP).
  if (std::isfinite(bound) && std::abs(bound) < 1e40) r.bound = bound;
  if (solution == nullptr) {
    r.status = SummaryStatus::kHeuristicFallback;
    r.keep.assign(warm_start.begin(), warm_start.end());
    r.message = "CBC found no incumbent within " + std::to_string(options.time_limit_s) +
                " s; returning the rounding heuristic's selection";
    return r;
  }
  r.keep.assign(n, 0);
  uint64_t kept = 0;
  for (uint32_t i = 0; i < n; ++i) {
    r.keep[i] = solution[i] > 0.5 ? 1 : 0;
    kept += r.keep[i];
  }
  Check(kept == problem.budget, "CBC returned a selection of " + std::to_string(kept) +
                                    " landmarks for a budget of " + std::to_string(problem.budget));
  if (Cbc_isProvenOptimal(model.get()) != 0) {
    r.status = SummaryStatus::kOptimal;
    r.message = "CBC: optimal within mip_gap " + std::to_string(options.mip_gap) + " after " +
                std::to_string(Cbc_getNodeCount(model.get())) + " nodes";
  } else if (Cbc_isSecondsLimitReached(model.get()) != 0) {
    r.status = SummaryStatus::kTimeLimit;
    r.message = "CBC: stopped at the time limit of " + std::to_string(options.time_limit_s) +
                " s with an incumbent";
  } else {
    r.status = SummaryStatus::kTimeLimit;
    r.message = "CBC: stopped (status " + std::to_string(Cbc_status(model.get())) + ", secondary " +
                std::to_string(Cbc_secondaryStatus(model.get())) + ") with an incumbent";
  }
  return r;
}

}  // namespace perennial::summarization::internal
