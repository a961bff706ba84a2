// CBC on spatial blocks (SummarizerOptions::block_columns): the instance is cut into blocks of
// landmarks that are seen together, and each block's MILP is solved with the rest of the
// selection fixed, pass after pass, under one wall-clock limit.
//
// The coverage row of a vertex couples only the landmarks that vertex sees, which lie near it, so
// an order of the landmarks along the map (SpatialColumnOrder: a breadth-first search over the
// vertices that share landmarks, the reverse Cuthill-McKee idea) cuts the instance into blocks
// that only the rows near their ends couple. A block's MILP is the monolithic one restricted to
// its columns, with everything outside fixed at the current selection: a row counts the kept
// landmarks outside the block against its r_j (a row they already satisfy drops out), and the
// block keeps a budget n_k (Σ_k n_k = n). That MILP's objective is the monolithic objective minus
// a constant, so a block solve at the block's current count never makes the selection worse, and
// Σx = n holds after every pass. The block's MILP is solved as far as its root LP, rounded and
// repaired (SolveWithCbc without branch and cut).
//
// Passes (the coupling budget): the first gives each block its count of the n best-scored
// landmarks; each later one keeps the counts and cuts the order half a block further on, so that
// the rows near the last pass's cuts are inside a block now and budget moves freely between the
// two halves of every block of the pass before; every second pass the blocks double, so budget
// travels across ever more of the map. Passes run until the gap is within mip_gap, a pass
// improves neither the objective nor the bound by a tenth of it, or the time is up; a block is
// started only when the time left covers what the blocks took per landmark so far.
//
// The bound: every block solve gives the root LP duals of its rows; each row keeps the dual of the
// solve in which the largest share of its landmarks was free (its own block, not a border), and
// LagrangianBound of those multipliers bounds the monolithic optimum, whatever they are (π ∈ [0,
// λ]). It is at most the monolithic LP bound (the Lagrangian dual of the coverage rows equals the
// LP relaxation here, the budget subproblem being integral); the benchmark reports how far below.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numeric>
#include <string>
#include <vector>

#include "backends.h"
#include "perennial/common/error.h"

namespace perennial::summarization {

std::vector<uint32_t> SpatialColumnOrder(const SummarizationProblem& problem) {
  const uint32_t n = problem.num_columns();
  const uint32_t m = problem.num_rows();
  constexpr uint32_t kUnseen = std::numeric_limits<uint32_t>::max();
  // Breadth-first search over rows (rows are adjacent when they share a column), each column
  // expanded once, so one search costs O(non-zeros). Appends the rows reached from `root` to
  // `queue` in visiting order and returns the last one.
  const auto search = [&](uint32_t root, std::vector<uint8_t>& row_seen, std::vector<uint8_t>& expanded,
                          std::vector<uint32_t>& queue) {
    size_t head = queue.size();
    row_seen[root] = 1;
    queue.push_back(root);
    while (head < queue.size()) {
      const uint32_t j = queue[head++];
      for (const uint32_t i : problem.Row(j)) {
        if (expanded[i] != 0) continue;
        expanded[i] = 1;
        for (const uint32_t k : problem.Column(i)) {
          if (row_seen[k] == 0) {
            row_seen[k] = 1;
            queue.push_back(k);
          }
        }
      }
    }
    return queue.back();
  };
  // Per connected component: a first search from its lowest row finds a row at its far end
  // (pseudo-peripheral), the second, from there, gives the order.
  std::vector<uint8_t> scout_seen(m, 0), scout_expanded(n, 0), row_seen(m, 0), expanded(n, 0);
  std::vector<uint32_t> scout_queue, order_rows;
  order_rows.reserve(m);
  for (uint32_t j = 0; j < m; ++j) {
    if (row_seen[j] != 0) continue;
    scout_queue.clear();
    const uint32_t far = search(j, scout_seen, scout_expanded, scout_queue);
    search(far, row_seen, expanded, order_rows);
  }
  std::vector<uint32_t> row_rank(m, kUnseen);
  for (uint32_t t = 0; t < m; ++t) row_rank[order_rows[t]] = t;
  // A column sits at the mean rank of the rows that see it; columns no row sees go last.
  std::vector<double> key(n, std::numeric_limits<double>::infinity());
  for (uint32_t i = 0; i < n; ++i) {
    const std::span<const uint32_t> rows = problem.Column(i);
    if (rows.empty()) continue;
    double sum = 0.0;
    for (const uint32_t j : rows) sum += row_rank[j];
    key[i] = sum / static_cast<double>(rows.size());
  }
  std::vector<uint32_t> order(n);
  std::iota(order.begin(), order.end(), 0u);
  std::sort(order.begin(), order.end(),
            [&](uint32_t a, uint32_t b) { return key[a] != key[b] ? key[a] < key[b] : a < b; });
  return order;
}

std::vector<uint32_t> SpatialBlocks(std::span<const uint32_t> order, uint32_t block_columns,
                                    double phase, uint32_t* num_blocks) {
  Check(block_columns >= 1, "SpatialBlocks: block_columns must be >= 1");
  Check(phase >= 0.0 && phase < 1.0, "SpatialBlocks: phase must be in [0, 1)");
  const auto n = static_cast<uint64_t>(order.size());
  // Cuts at offset + k·block_columns; a piece shorter than half a block joins its neighbour.
  std::vector<uint64_t> cuts{0};
  auto next = static_cast<uint64_t>(std::llround(phase * block_columns));
  if (next == 0) next = block_columns;
  for (; next < n; next += block_columns) cuts.push_back(next);
  cuts.push_back(n);
  if (cuts.size() > 2 && cuts[1] - cuts[0] < block_columns / 2) cuts.erase(cuts.begin() + 1);
  if (cuts.size() > 2 && cuts[cuts.size() - 1] - cuts[cuts.size() - 2] < block_columns / 2) {
    cuts.erase(cuts.end() - 2);
  }
  std::vector<uint32_t> block(n, 0);
  for (size_t k = 0; k + 1 < cuts.size(); ++k) {
    for (uint64_t t = cuts[k]; t < cuts[k + 1]; ++t) block[order[t]] = static_cast<uint32_t>(k);
  }
  if (num_blocks != nullptr) *num_blocks = n == 0 ? 0 : static_cast<uint32_t>(cuts.size() - 1);
  return block;
}

namespace internal {
namespace {

using Clock = std::chrono::steady_clock;

double SecondsSince(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

// One block's MILP with the selection outside it fixed.
struct BlockInstance {
  SummarizationProblem problem;
  std::vector<uint32_t> columns;     // local column -> global column
  std::vector<uint32_t> rows;        // local row -> global row
  std::vector<double> inside_share;  // share of the global row's columns that are in the block
};

class BlockBuilder {
 public:
  explicit BlockBuilder(const SummarizationProblem& p)
      : p_(p), row_stamp_(p.num_rows(), 0), local_(p.num_columns(), 0) {}

  BlockInstance Build(std::span<const uint32_t> columns, std::span<const uint32_t> column_block,
                      uint32_t k, std::span<const uint8_t> keep, uint64_t budget) {
    ++stamp_;
    BlockInstance b;
    b.columns.assign(columns.begin(), columns.end());
    for (uint32_t t = 0; t < columns.size(); ++t) local_[columns[t]] = t;
    std::vector<uint32_t> touched;
    for (const uint32_t i : columns) {
      for (const uint32_t j : p_.Column(i)) {
        if (row_stamp_[j] == stamp_) continue;
        row_stamp_[j] = stamp_;
        touched.push_back(j);
      }
    }
    std::sort(touched.begin(), touched.end());
    SummarizationProblem& s = b.problem;
    s.budget = budget;
    s.slack_cost = p_.slack_cost;
    s.cost.resize(columns.size());
    for (uint32_t t = 0; t < columns.size(); ++t) s.cost[t] = p_.cost[columns[t]];
    s.row_begin.push_back(0);
    for (const uint32_t j : touched) {
      const size_t first = s.row_columns.size();
      uint32_t outside_kept = 0;
      for (const uint32_t i : p_.Row(j)) {
        if (column_block[i] == k) {
          s.row_columns.push_back(local_[i]);
        } else {
          outside_kept += keep[i] != 0 ? 1 : 0;
        }
      }
      if (outside_kept >= p_.rhs[j]) {  // met by the fixed landmarks whatever the block keeps
        s.row_columns.resize(first);
        continue;
      }
      b.rows.push_back(j);
      b.inside_share.push_back(static_cast<double>(s.row_columns.size() - first) /
                               static_cast<double>(p_.Row(j).size()));
      s.rhs.push_back(p_.rhs[j] - outside_kept);
      s.row_vertex.push_back(p_.row_vertex[j]);
      s.row_begin.push_back(s.row_columns.size());
    }
    const uint32_t n = s.num_columns();
    s.col_begin.assign(size_t{n} + 1, 0);
    for (const uint32_t i : s.row_columns) ++s.col_begin[i + 1];
    for (uint32_t i = 0; i < n; ++i) s.col_begin[i + 1] += s.col_begin[i];
    s.col_rows.resize(s.row_columns.size());
    std::vector<uint64_t> next(s.col_begin.begin(), s.col_begin.end() - 1);
    for (uint32_t j = 0; j < s.num_rows(); ++j) {
      for (const uint32_t i : s.Row(j)) s.col_rows[next[i]++] = j;
    }
    return b;
  }

 private:
  const SummarizationProblem& p_;
  std::vector<uint32_t> row_stamp_;
  uint32_t stamp_ = 0;
  std::vector<uint32_t> local_;
};

// The n best-scored columns (ties by index): the selection of the zero-multiplier bound.
std::vector<uint32_t> BestSelection(const SummarizationProblem& p) {
  std::vector<uint32_t> index(p.num_columns());
  std::iota(index.begin(), index.end(), 0u);
  const auto n = static_cast<ptrdiff_t>(p.budget);
  std::nth_element(index.begin(), index.begin() + n, index.end(), [&](uint32_t a, uint32_t b) {
    return p.cost[a] != p.cost[b] ? p.cost[a] < p.cost[b] : a < b;
  });
  index.resize(static_cast<size_t>(n));
  return index;
}

std::string Format(const char* format, double value) {
  char text[64];
  std::snprintf(text, sizeof(text), format, value);
  return text;
}

}  // namespace

BackendResult SolveInBlocks(const SummarizationProblem& problem, const SummarizerOptions& options,
                            std::span<const uint8_t> start) {
  const Clock::time_point t0 = Clock::now();
  const double limit = options.time_limit_s;
  const uint32_t n = problem.num_columns();
  const uint32_t m = problem.num_rows();
  Check(start.size() == n, "SolveInBlocks: start of the wrong size");
  Check(options.block_columns >= 1, "SolveInBlocks: block_columns must be >= 1");

  const std::vector<uint32_t> order = SpatialColumnOrder(problem);
  const double order_seconds = SecondsSince(t0);
  std::vector<uint8_t> x(start.begin(), start.end());
  double objective = Evaluate(problem, x).objective;
  std::vector<double> pi(m, 0.0);
  std::vector<double> pi_share(m, -1.0);
  double bound = LagrangianBound(problem, {});
  BlockBuilder builder(problem);
  SummarizerOptions block_options = options;
  block_options.block_columns = 0;
  block_options.progress = nullptr;
  block_options.verbose = false;  // the passes are traced below instead

  // Passes across the cuts of the one before run while time is left and they improve something.
  constexpr int kMaxPasses = 8;
  // A block's root LP rounded and repaired lands within about 0.01 % of its LP bound where
  // coverage binds (the monolithic LP's rounding: 0.0074 %, 350k landmarks, b = 300), so branch
  // and cut in a block would mostly spend the time the other blocks need; what is lost at the
  // cuts is the later passes' business.
  constexpr bool kBranchAndCut = false;
  int passes = 0;
  uint64_t cbc_solves = 0;
  uint64_t cut_short = 0;  // block solves whose root LP ended without an optimum (its time limit)
  double cbc_seconds = 0.0;
  double lp_seconds = 0.0;
  uint64_t solved_columns = 0;  // of the blocks whose root LP reached its optimum
  double solved_seconds = 0.0;  //   and the time of their CBC calls
  uint32_t blocks_in_pass = 0;
  uint32_t first_blocks = 0;
  uint32_t last_block_size = options.block_columns;
  bool pass_cut_short = false;
  for (int pass = 0; pass < kMaxPasses && !pass_cut_short; ++pass) {
    const double phase = (pass % 2) * 0.5;
    uint32_t num_blocks = 0;
    // Blocks double every second pass (a pass costs about the same whatever the block size, the
    // root LPs being near linear in it): budget that the first blocks misallocated then moves
    // across 2^(pass/2) blocks per pass, where blocks of a fixed size let it diffuse half a block
    // per pass (on the tests' random routes: 0.05 % above the optimum after 8 passes against
    // 4.2 % at b = 12).
    const auto block_size = static_cast<uint32_t>(
        std::min<uint64_t>(n, uint64_t{options.block_columns} << std::min(pass / 2, 16)));
    const std::vector<uint32_t> column_block = SpatialBlocks(order, block_size, phase, &num_blocks);
    blocks_in_pass = num_blocks;
    last_block_size = block_size;
    if (pass == 0) first_blocks = num_blocks;
    std::vector<std::vector<uint32_t>> columns(num_blocks);
    for (uint32_t i = 0; i < n; ++i) columns[column_block[i]].push_back(i);
    const double objective_before = objective;
    const double bound_before = bound;
    // Budgets: the first pass gives each block its count of the n best-scored landmarks, the
    // allocation of the zero-multiplier bound (the start's own counts carry its repair's bias: it
    // fixes rows in index order, so the rows it meets last find fewer landmarks to give up); the
    // first pass is undone if that made the objective worse than the start's. Later passes keep
    // the counts and move budget inside their blocks only, across the last pass's cuts. (Moving
    // the budgets towards the blocks' shares of the Lagrangian selection of the stitched
    // multipliers overshot: every such pass made the objective worse and was undone, on the
    // benchmark as on the tests' random routes.)
    std::vector<uint64_t> budget(num_blocks, 0);
    const bool moves_budget = pass == 0;
    if (moves_budget) {
      for (const uint32_t i : BestSelection(problem)) ++budget[column_block[i]];
    } else {
      for (uint32_t i = 0; i < n; ++i) budget[column_block[i]] += x[i];
    }
    const std::vector<uint8_t> before = moves_budget ? x : std::vector<uint8_t>();

    for (uint32_t k = 0; k < num_blocks; ++k) {
      const std::vector<uint32_t>& cols = columns[k];
      uint64_t kept = 0;
      for (const uint32_t i : cols) kept += x[i];
      if (budget[k] == 0 || budget[k] == cols.size()) {  // nothing to choose
        for (const uint32_t i : cols) x[i] = budget[k] != 0 ? 1 : 0;
        continue;
      }
      const double remaining = limit - SecondsSince(t0);
      // A block is started only when the time left covers what the blocks took so far per
      // landmark: one cut short would only waste its time (its root LP stopped, it keeps its
      // start). Dividing the time among the blocks instead cut all 20 blocks of 1M landmarks at
      // b = 300 short within 30 s, where the first 15 could have finished.
      const double expected = solved_columns > 0 ? solved_seconds / static_cast<double>(solved_columns) *
                                                       static_cast<double>(cols.size())
                                                 : 0.0;
      bool solve = true;
      if (remaining <= 0.0 || remaining < expected) {
        pass_cut_short = true;
        // Out of time. A pass that moved budgets still takes every block to its budget (rounded
        // and repaired, without CBC), or Σx would not be n.
        if (!moves_budget) break;
        if (budget[k] == kept) continue;
        solve = false;
      }
      BlockInstance b = builder.Build(cols, column_block, k, x, budget[k]);
      std::vector<uint8_t> warm(cols.size());
      for (uint32_t t = 0; t < cols.size(); ++t) warm[t] = x[cols[t]];
      if (kept != budget[k] || b.problem.num_rows() == 0) {
        // The start rounded and repaired to the block's budget (ties by cost: the most valuable
        // are kept or added first); without rows that is the block's optimum, its budget of
        // cheapest landmarks.
        std::vector<double> priority(cols.size());
        for (uint32_t t = 0; t < cols.size(); ++t) {
          priority[t] = b.problem.num_rows() == 0 ? -b.problem.cost[t] : warm[t];
        }
        warm = RoundAndRepair(b.problem, priority);
      }
      if (solve && b.problem.num_rows() > 0) {
        block_options.time_limit_s = remaining;
        const Clock::time_point solve_start = Clock::now();
        const BackendResult r = SolveWithCbc(b.problem, block_options, warm, kBranchAndCut);
        const double solve_seconds = SecondsSince(solve_start);
        cbc_seconds += solve_seconds;
        lp_seconds += r.lp_seconds;
        ++cbc_solves;
        if (r.status == SummaryStatus::kHeuristicFallback) {
          ++cut_short;
        } else {
          solved_columns += cols.size();
          solved_seconds += solve_seconds;
        }
        // SolveWithCbc never returns worse than its warm start; the check keeps the pass
        // monotone whatever it returns.
        if (Evaluate(b.problem, r.keep).objective <= Evaluate(b.problem, warm).objective) warm = r.keep;
        if (r.row_duals.size() == b.rows.size()) {
          for (size_t t = 0; t < b.rows.size(); ++t) {
            const uint32_t j = b.rows[t];
            if (b.inside_share[t] >= pi_share[j]) {
              pi[j] = r.row_duals[t];
              pi_share[j] = b.inside_share[t];
            }
          }
        }
      }
      for (uint32_t t = 0; t < cols.size(); ++t) x[cols[t]] = warm[t];
    }
    ++passes;
    objective = Evaluate(problem, x).objective;
    if (moves_budget && objective > objective_before) {
      x = before;  // the budgets moved the wrong way: back to the selection the pass started from
      objective = objective_before;
    }
    bound = std::max(bound, LagrangianBound(problem, pi));
    if (options.verbose) {
      std::fprintf(stderr, "blocks: pass %d (%u blocks%s) at %.2f s: objective %.6f bound %.6f gap %.5f %%\n",
                   pass, num_blocks, moves_budget ? ", budgets moved" : "", SecondsSince(t0), objective,
                   bound, 100.0 * (objective - bound) / std::abs(bound));
    }
    const bool proven = objective - bound <= options.mip_gap * std::abs(bound);
    // A pass that moves neither the objective nor the bound by a tenth of the gap asked for
    // would not move the next one either.
    const double progress_floor = 0.1 * options.mip_gap * std::abs(bound);
    const bool stalled = pass > 0 && objective_before - objective <= progress_floor &&
                         bound - bound_before <= progress_floor;
    if (proven || stalled || SecondsSince(t0) >= limit) break;
  }

  BackendResult r;
  r.keep = std::move(x);
  r.bound = bound;
  r.row_duals = std::move(pi);
  r.lp_seconds = lp_seconds;
  const bool proven = objective - bound <= options.mip_gap * std::abs(bound);
  r.status = proven ? SummaryStatus::kOptimal : SummaryStatus::kTimeLimit;
  r.message = std::string("CBC on ") + std::to_string(first_blocks) + " spatial blocks of about " +
              std::to_string(options.block_columns) + " landmarks (the last pass: " +
              std::to_string(blocks_in_pass) + " of about " + std::to_string(last_block_size) + "), " +
              std::to_string(passes) +
              " passes, " + std::to_string(cbc_solves) + " block solves (" + std::to_string(cut_short) +
              " root LPs cut short), " + Format("%.3g s", cbc_seconds) + " in CBC (" +
              Format("%.3g s", lp_seconds) + " in root LPs), order " + Format("%.3g s", order_seconds) +
              "; bound: the Lagrangian bound of the blocks' LP duals" + (proven ? ", within mip_gap" : "");
  return r;
}

}  // namespace internal
}  // namespace perennial::summarization
