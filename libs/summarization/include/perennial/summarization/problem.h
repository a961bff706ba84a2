#pragma once
// The landmark-budget integer program of offline map summarization (Dymczyk et al. 2015, as used
// by Bürki et al. 2018), built from a map, and the solver-independent pieces that every back-end
// shares: evaluating a selection, a Lagrangian lower bound, and the rounding + repair heuristic.
//
//   minimize    qᵀx + λ·1ᵀζ
//   subject to  Σ_i x_i = n                 (n: the landmark budget)
//               A x + ζ ≥ r                 (one row and one integer slack ζ_j ≥ 0 per vertex)
//               x ∈ {0,1}^N, ζ ∈ Z^M, ζ ≥ 0
//
// A_ji = 1 iff vertex j observes landmark i (Map::LandmarksObservedFrom). The paper's right-hand
// side is b·1; here r_j = min(b, |landmarks observed from j|): a vertex that sees fewer than b
// landmarks in the full map cannot reach b under any selection, so with b·1 its slack would
// measure a shortage that no summary causes. With r_j, ζ_j > 0 means that the summary itself
// dropped landmarks that vertex j needed. Vertices that observe nothing give no row.
//
// Landmark cost (lower is more valuable, so minimization keeps the valuable ones):
//   q_i = -(w_s·(|Z_i| + 1) / (n_i + 2) + w_o·obs_i / max_l obs_l)
// with |Z_i| = Map::SessionsObserving(i).size() (rich and observation sessions), n_i the number
// of the map's sessions from the one that created the landmark on (ids are assigned in ingest
// order), and obs_i = Map::TotalObservationCount(i) (keypoint observations plus observation-session
// mark counts). The session term is the rate at which the sessions that could have seen the
// landmark did see it, with Laplace's rule of succession as the estimator: a landmark seen in
// every session since it exists scores near 1, a brand-new one 2/3, one that stopped being seen
// decays towards 0. Counting |Z_i| alone (normalized by its maximum) makes every landmark of a
// new rich session the cheapest to drop, whatever it is worth: on the simulated City (75k
// budget) the 17:30 session kept 2,130 of its 51,706 landmarks, the coverage minimum, against
// day landmarks marked by 16 daylight sessions that no dusk frame sees. Each term lies in [0, 1]
// so that the weights alone set their balance and q_i ∈ [-(w_s + w_o), 0] whatever the map size.
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "perennial/map/map.h"

namespace perennial::summarization {

struct ProblemOptions {
  // n_desired: landmarks to keep. Must be >= 1.
  uint64_t budget = 0;
  // b: landmarks that should stay visible from every vertex (maplab's implementation uses 30).
  uint32_t min_landmarks_per_vertex = 30;
  // w_s, w_o of the cost q (see above). Both >= 0, not both 0.
  double session_weight = 1.0;
  double observation_weight = 1.0;
  // λ: cost of one missing landmark at one vertex. One swap (keep landmark a instead of c)
  // changes qᵀx by at most w_s + w_o, so any λ > w_s + w_o makes every swap that removes a unit
  // of shortage worth more than any change of score it costs: coverage comes first, score
  // second. The default 10 (5x the default w_s + w_o) keeps that margin also for short chains
  // of swaps, while staying small enough that the LP relaxation remains well scaled.
  double slack_cost = 10.0;

  bool Check(std::string* why) const;
};

// The instance in sparse form (both orientations of A; instances reach 350k columns, 10k rows
// and 5M non-zeros). Row j stands for map vertex row_vertex[j]; column i is landmark i of the
// map (dense landmark index).
struct SummarizationProblem {
  uint64_t budget = 0;
  double slack_cost = 0.0;
  std::vector<double> cost;           // q, one per landmark
  std::vector<uint32_t> rhs;          // r_j = min(b, row length) >= 1, one per row
  std::vector<uint32_t> row_vertex;   // map vertex index of each row
  std::vector<uint64_t> row_begin;    // CSR: landmarks of row j are
  std::vector<uint32_t> row_columns;  //   row_columns[row_begin[j] .. row_begin[j+1])
  std::vector<uint64_t> col_begin;    // CSC: rows of landmark i are
  std::vector<uint32_t> col_rows;     //   col_rows[col_begin[i] .. col_begin[i+1])

  uint32_t num_columns() const { return static_cast<uint32_t>(cost.size()); }
  uint32_t num_rows() const { return static_cast<uint32_t>(rhs.size()); }
  uint64_t num_nonzeros() const { return row_columns.size(); }
  std::span<const uint32_t> Row(uint32_t j) const {
    return {row_columns.data() + row_begin[j], row_columns.data() + row_begin[j + 1]};
  }
  std::span<const uint32_t> Column(uint32_t i) const {
    return {col_rows.data() + col_begin[i], col_rows.data() + col_begin[i + 1]};
  }
};

// Builds the instance of `map`. Throws InputError if `options` is invalid. The budget may exceed
// the landmark count (the caller decides what that means; Summarize keeps everything).
SummarizationProblem BuildProblem(const map::Map& map, const ProblemOptions& options);

// What a 0/1 selection achieves. The slack is the smallest feasible ζ for the selection,
// ζ_j = max(0, r_j - (A x)_j), so objective = score + λ·total_slack.
struct Evaluation {
  uint64_t kept = 0;
  double score = 0.0;  // qᵀx
  uint64_t total_slack = 0;
  uint32_t rows_short = 0;  // rows with ζ_j > 0
  double objective = 0.0;
};

// Evaluates `keep` (one entry per column, nonzero = kept). Throws InvariantError on a size
// mismatch. Does not require Σx = n (Evaluation::kept says how many were kept).
Evaluation Evaluate(const SummarizationProblem& problem, std::span<const uint8_t> keep);

// A valid lower bound on the integer optimum (and on the LP relaxation) from row multipliers π:
// for any π ∈ [0, λ]^M,
//   L(π) = Σ_j π_j r_j + (sum of the n smallest values of q_i - (Aᵀπ)_i)
// is the Lagrangian dual of the coverage rows with the budget row solved exactly (the n best
// reduced costs). Multipliers outside [0, λ] are clamped; an empty `multipliers` means π = 0,
// which gives the sum of the n smallest q_i (tight when coverage does not bind). Requires
// budget <= num_columns().
double LagrangianBound(const SummarizationProblem& problem, std::span<const double> multipliers);

struct RepairStats {
  uint64_t coverage_swaps = 0;  // swaps that removed shortage
  uint64_t score_swaps = 0;     // swaps that improved qᵀx without adding shortage
};

// Rounding and repair: turns any priority (e.g. a fractional LP solution, or -q) into a feasible
// 0/1 selection with exactly n kept landmarks.
//  1. keeps the n columns of highest priority (ties: lower cost first, then lower index);
//  2. coverage repair: for every row below r_j, swaps in the missing landmark of that row that
//     helps the most short rows (then the cheapest), and swaps out the most costly kept landmark
//     whose removal leaves all its rows at or above r_j; a swap is made only when it lowers the
//     objective (λ·shortage removed > cost difference), so with λ > w_s + w_o every possible
//     one-for-one fix is made and what remains is reported as slack;
//  3. score improvement: swaps a removed landmark of lower cost for a kept one of higher cost
//     whenever the removal leaves no row short, best pairs first.
// Requires budget <= num_columns() and priority.size() == num_columns(). Linear-ish in the
// number of non-zeros plus O(N log N) sorting.
std::vector<uint8_t> RoundAndRepair(const SummarizationProblem& problem,
                                    std::span<const double> priority, RepairStats* stats = nullptr);

// The columns in an order along the map, for cutting the instance into spatial blocks: rows are
// ordered by a breadth-first search over rows that share a column (from a far end of each
// connected part, as reverse Cuthill-McKee does), and each column sits at the mean position of
// its rows, so landmarks seen from the same vertices end up close together; columns that no row
// sees come last. A permutation of 0..num_columns()-1. O(non-zeros + N log N).
std::vector<uint32_t> SpatialColumnOrder(const SummarizationProblem& problem);

// The block of every column when `order` (a permutation of the columns, e.g. SpatialColumnOrder)
// is cut into runs of `block_columns`, the first cut `phase`·block_columns into the order (phase
// in [0, 1); 0.5 puts the cuts in the middle of the blocks of phase 0); a run at either end shorter
// than half a block joins its neighbour. Blocks are numbered 0..num_blocks-1 along the order.
// Throws InvariantError for block_columns == 0 or a phase outside [0, 1).
std::vector<uint32_t> SpatialBlocks(std::span<const uint32_t> order, uint32_t block_columns,
                                    double phase, uint32_t* num_blocks);

}  // namespace perennial::summarization
