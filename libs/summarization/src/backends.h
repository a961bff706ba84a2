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
};

// `warm_start`: a feasible selection passed to CBC as its first incumbent (may be empty); it is
// also what is returned when CBC ends without an incumbent of its own.
BackendResult SolveWithCbc(const SummarizationProblem& problem, const SummarizerOptions& options,
                           std::span<const uint8_t> warm_start);

BackendResult SolveWithIpopt(const SummarizationProblem& problem, const SummarizerOptions& options);

}  // namespace perennial::summarization::internal
