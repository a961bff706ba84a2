#pragma once
// The solver back-ends behind Summarize (private).
#include <cstdint>
#include <limits>
#include <span>
#include <string>
#include <vector>

#include "perennial/summarization/problem.h"
#include "perennial/summarization/summarizer.h"

namespace perennial::summarization::internal {

struct BackendResult {
  std::vector<uint8_t> keep;  // one entry per column, exactly `budget` nonzero
  SummaryStatus status = SummaryStatus::kOptimal;
  std::string message;
  // The solver's lower bound on the integer optimum; NaN when it has none.
  double bound = std::numeric_limits<double>::quiet_NaN();
  double relaxation_objective = std::numeric_limits<double>::quiet_NaN();
  uint64_t repair_swaps = 0;
  // CBC only: the root LP's row duals of the coverage rows, one per row of the instance (empty
  // when there was no LP iterate). Any values in [0, λ] give a valid LagrangianBound, also those
  // of an LP stopped at the time limit; SolveInBlocks stitches the blocks' into one bound.
  std::vector<double> row_duals;
  double lp_seconds = 0.0;  // CBC only: the root LP
};

// `warm_start`: a feasible selection passed to CBC as its first incumbent (may be empty); it is
// also what is returned when CBC ends without an incumbent of its own. Without `branch_and_cut`,
// only the root LP is solved and the better of the warm start and the LP's rounding returned
// (status kOptimal when the LP bound proves it within mip_gap, kTimeLimit otherwise).
BackendResult SolveWithCbc(const SummarizationProblem& problem, const SummarizerOptions& options,
                           std::span<const uint8_t> warm_start, bool branch_and_cut = true);

// CBC block by block over spatial blocks of the instance (decomposition.cc), starting from the
// feasible `start` (exactly `budget` kept); see SummarizerOptions::block_columns.
BackendResult SolveInBlocks(const SummarizationProblem& problem, const SummarizerOptions& options,
                            std::span<const uint8_t> start);

BackendResult SolveWithIpopt(const SummarizationProblem& problem, const SummarizerOptions& options);

}  // namespace perennial::summarization::internal
