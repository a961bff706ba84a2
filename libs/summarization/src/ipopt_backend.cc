// The continuous relaxation with Ipopt (interior point), then rounding and repair.
#include <coin/IpIpoptApplication.hpp>
#include <coin/IpTNLP.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>

#include "backends.h"
#include "perennial/common/error.h"

namespace perennial::summarization::internal {
namespace {

using Ipopt::Index;
using Ipopt::Number;

// min qᵀx + λ·1ᵀζ  s.t.  Σx = n,  A x + ζ ≥ r,  0 ≤ x ≤ 1,  0 ≤ ζ ≤ r   (an LP).
class RelaxationNlp : public Ipopt::TNLP {
 public:
  RelaxationNlp(const SummarizationProblem& p, double time_limit_s)
      : p_(p), deadline_(std::chrono::steady_clock::now() +
                         std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                             std::chrono::duration<double>(time_limit_s))) {}

  bool get_nlp_info(Index& n, Index& m, Index& nnz_jac_g, Index& nnz_h_lag,
                    IndexStyleEnum& index_style) override {
    n = static_cast<Index>(p_.num_columns() + p_.num_rows());
    m = static_cast<Index>(p_.num_rows() + 1);
    nnz_jac_g = static_cast<Index>(p_.num_columns() + p_.num_nonzeros() + p_.num_rows());
    nnz_h_lag = 0;
    index_style = C_STYLE;
    return true;
  }

  bool get_bounds_info(Index n, Number* x_l, Number* x_u, Index m, Number* g_l,
                       Number* g_u) override {
    const uint32_t cols = p_.num_columns();
    for (Index k = 0; k < n; ++k) {
      x_l[k] = 0.0;
      x_u[k] = k < static_cast<Index>(cols) ? 1.0 : p_.rhs[k - cols];
    }
    g_l[0] = g_u[0] = static_cast<double>(p_.budget);
    for (Index j = 1; j < m; ++j) {
      g_l[j] = p_.rhs[j - 1];
      g_u[j] = 2e19;  // above Ipopt's nlp_upper_bound_inf: no upper bound
    }
    return true;
  }

  bool get_starting_point(Index n, bool init_x, Number* x, bool, Number*, Number*, Index, bool,
                          Number*) override {
    if (!init_x) return true;
    const uint32_t cols = p_.num_columns();
    const double fill = static_cast<double>(p_.budget) / cols;
    for (Index k = 0; k < n; ++k) x[k] = k < static_cast<Index>(cols) ? fill : 0.5 * p_.rhs[k - cols];
    return true;
  }

  bool eval_f(Index n, const Number* x, bool, Number& obj_value) override {
    const uint32_t cols = p_.num_columns();
    double f = 0.0;
    for (Index k = 0; k < n; ++k) f += (k < static_cast<Index>(cols) ? p_.cost[k] : p_.slack_cost) * x[k];
    obj_value = f;
    return true;
  }

  bool eval_grad_f(Index n, const Number*, bool, Number* grad_f) override {
    const uint32_t cols = p_.num_columns();
    for (Index k = 0; k < n; ++k) grad_f[k] = k < static_cast<Index>(cols) ? p_.cost[k] : p_.slack_cost;
    return true;
  }

  bool eval_g(Index, const Number* x, bool, Index, Number* g) override {
    const uint32_t cols = p_.num_columns();
    double total = 0.0;
    for (uint32_t i = 0; i < cols; ++i) total += x[i];
    g[0] = total;
    for (uint32_t j = 0; j < p_.num_rows(); ++j) {
      double s = x[cols + j];
      for (const uint32_t i : p_.Row(j)) s += x[i];
      g[j + 1] = s;
    }
    return true;
  }

  bool eval_jac_g(Index, const Number*, bool, Index, Index, Index* i_row, Index* j_col,
                  Number* values) override {
    const uint32_t cols = p_.num_columns();
    if (values != nullptr) {
      std::fill(values, values + cols + p_.num_nonzeros() + p_.num_rows(), 1.0);
      return true;
    }
    Index k = 0;
    for (uint32_t i = 0; i < cols; ++i, ++k) {
      i_row[k] = 0;
      j_col[k] = static_cast<Index>(i);
    }
    for (uint32_t j = 0; j < p_.num_rows(); ++j) {
      for (const uint32_t i : p_.Row(j)) {
        i_row[k] = static_cast<Index>(j + 1);
        j_col[k++] = static_cast<Index>(i);
      }
      i_row[k] = static_cast<Index>(j + 1);
      j_col[k++] = static_cast<Index>(cols + j);
    }
    return true;
  }

  bool eval_h(Index, const Number*, bool, Number, Index, const Number*, bool, Index, Index*,
              Index*, Number*) override {
    return true;  // linear: the Hessian of the Lagrangian is zero
  }

  void finalize_solution(Ipopt::SolverReturn status, Index n, const Number* x, const Number*,
                         const Number*, Index m, const Number*, const Number* lambda,
                         Number obj_value, const Ipopt::IpoptData*,
                         Ipopt::IpoptCalculatedQuantities*) override {
    status_ = status;
    x_.assign(x, x + n);
    lambda_.assign(lambda, lambda + m);
    objective_ = obj_value;
  }

  bool intermediate_callback(Ipopt::AlgorithmMode, Index, Number, Number, Number, Number, Number,
                             Number, Number, Number, Index, const Ipopt::IpoptData*,
                             Ipopt::IpoptCalculatedQuantities*) override {
    timed_out_ = std::chrono::steady_clock::now() > deadline_;
    return !timed_out_;
  }

  Ipopt::SolverReturn status() const { return status_; }
  bool timed_out() const { return timed_out_; }
  const std::vector<double>& x() const { return x_; }
  const std::vector<double>& lambda() const { return lambda_; }
  double objective() const { return objective_; }

 private:
  const SummarizationProblem& p_;
  std::chrono::steady_clock::time_point deadline_;
  Ipopt::SolverReturn status_ = Ipopt::INTERNAL_ERROR;
  bool timed_out_ = false;
  std::vector<double> x_;
  std::vector<double> lambda_;
  double objective_ = std::numeric_limits<double>::quiet_NaN();
};

}  // namespace

BackendResult SolveWithIpopt(const SummarizationProblem& problem, const SummarizerOptions& options) {
  if (uint64_t{problem.num_columns()} + problem.num_nonzeros() + problem.num_rows() >
      static_cast<uint64_t>(std::numeric_limits<Index>::max())) {
    throw InputError("summarization instance too large for Ipopt");
  }
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app = IpoptApplicationFactory();
  // No options file: an ipopt.opt in the working directory must not change the solve.
  std::istringstream no_options;
  app->Options()->SetIntegerValue("print_level", options.verbose ? 5 : 0);
  app->Options()->SetStringValue("sb", "yes");
  app->Options()->SetStringValue("hessian_constant", "yes");
  app->Options()->SetStringValue("jac_c_constant", "yes");
  app->Options()->SetStringValue("jac_d_constant", "yes");
  // Ipopt's recommended setting for linear and convex quadratic programs.
  app->Options()->SetStringValue("mehrotra_algorithm", "yes");
  app->Options()->SetNumericValue("tol", 1e-7);
  app->Options()->SetIntegerValue("max_iter", 3000);
  if (app->Initialize(no_options) != Ipopt::Solve_Succeeded) {
    throw InvariantError("Ipopt failed to initialize");
  }
  Ipopt::SmartPtr<RelaxationNlp> nlp = new RelaxationNlp(problem, options.time_limit_s);
  const Ipopt::ApplicationReturnStatus status = app->OptimizeTNLP(nlp);

  BackendResult r;
  const uint32_t cols = problem.num_columns();
  std::vector<double> priority;
  std::vector<double> multipliers;
  if (nlp->x().size() == cols + problem.num_rows()) {
    priority.assign(nlp->x().begin(), nlp->x().begin() + cols);
    // Ipopt's Lagrangian is f + λᵀg, so an active lower bound g_j ≥ r_j has λ_j ≤ 0: π_j = -λ_j.
    multipliers.resize(problem.num_rows());
    for (uint32_t j = 0; j < problem.num_rows(); ++j) multipliers[j] = -nlp->lambda()[j + 1];
    r.relaxation_objective = nlp->objective();
    r.bound = LagrangianBound(problem, multipliers);
  }
  if (priority.empty()) {
    // Ipopt returned no iterate at all: round from the costs instead.
    priority.resize(cols);
    for (uint32_t i = 0; i < cols; ++i) priority[i] = -problem.cost[i];
    r.status = SummaryStatus::kHeuristicFallback;
    r.message = "Ipopt returned no solution (status " + std::to_string(static_cast<int>(status)) +
                "); rounded from the landmark costs";
  } else if (nlp->timed_out() || nlp->status() == Ipopt::CPUTIME_EXCEEDED) {
    r.status = SummaryStatus::kTimeLimit;
    r.message = "Ipopt stopped at the time limit; its last iterate was rounded and repaired";
  } else if (nlp->status() == Ipopt::SUCCESS || nlp->status() == Ipopt::STOP_AT_ACCEPTABLE_POINT) {
    r.status = SummaryStatus::kRounded;
    r.message = "Ipopt solved the relaxation; rounded and repaired";
  } else {
    r.status = SummaryStatus::kRounded;
    r.message = "Ipopt ended with status " + std::to_string(static_cast<int>(nlp->status())) +
                "; its last iterate was rounded and repaired";
  }
  RepairStats stats;
  r.keep = RoundAndRepair(problem, priority, &stats);
  r.repair_swaps = stats.coverage_swaps + stats.score_swaps;
  return r;
}

}  // namespace perennial::summarization::internal
