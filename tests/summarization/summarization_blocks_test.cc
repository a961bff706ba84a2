// CBC on spatial blocks (SummarizerOptions::block_columns): the order along the map, the cut into
// blocks, and the decomposed solve against the monolithic MILP that CBC solves exactly.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <set>
#include <string>
#include <vector>

#include "perennial/common/error.h"
#include "perennial/map/synthetic.h"
#include "perennial/summarization/problem.h"
#include "perennial/summarization/summarizer.h"
#include "test_maps.h"

namespace perennial::summarization {
namespace {

using testing::MapBuilder;
using testing::RandomMap;

std::vector<map::LandmarkId> Ids(const map::Map& m) {
  std::vector<map::LandmarkId> ids;
  for (const map::Landmark& l : m.landmarks()) ids.push_back(l.id);
  return ids;
}

std::vector<uint32_t> Positions(const std::vector<uint32_t>& order) {
  std::vector<uint32_t> position(order.size());
  for (uint32_t t = 0; t < order.size(); ++t) position[order[t]] = t;
  return position;
}

TEST(SpatialColumnOrderTest, IsAPermutationThatKeepsEachVertexsLandmarksTogether) {
  // 4,000 landmarks seen by runs of up to 8 of 800 vertices along a route.
  const map::Map m = RandomMap(4000, 800, 8, 3);
  ProblemOptions o;
  o.budget = 1000;
  const SummarizationProblem p = BuildProblem(m, o);
  const std::vector<uint32_t> order = SpatialColumnOrder(p);
  ASSERT_EQ(order.size(), p.num_columns());
  std::vector<uint32_t> sorted = order;
  std::sort(sorted.begin(), sorted.end());
  for (uint32_t i = 0; i < sorted.size(); ++i) ASSERT_EQ(sorted[i], i);
  // The landmarks a vertex sees lie within 16 vertices of one another (runs of <= 8), about 80 of
  // the 4,000 landmarks; along the order they span a few times that (a breadth-first level is
  // unordered inside), where the input order (random along the route) spreads them over all.
  const std::vector<uint32_t> position = Positions(order);
  uint32_t widest = 0;
  uint64_t input_spread = 0;
  for (uint32_t j = 0; j < p.num_rows(); ++j) {
    uint32_t lo = p.num_columns(), hi = 0, in_lo = p.num_columns(), in_hi = 0;
    for (const uint32_t i : p.Row(j)) {
      lo = std::min(lo, position[i]);
      hi = std::max(hi, position[i]);
      in_lo = std::min(in_lo, i);
      in_hi = std::max(in_hi, i);
    }
    widest = std::max(widest, hi - lo);
    input_spread += in_hi - in_lo;
  }
  EXPECT_LT(widest, p.num_columns() / 10) << "a vertex's landmarks are scattered along the order";
  EXPECT_GT(input_spread / p.num_rows(), p.num_columns() / 2) << "the input order was already spatial";
}

TEST(SpatialColumnOrderTest, ConnectedPartsAreContiguousAndUnseenLandmarksComeLast) {
  // Two routes that share no landmark (vertices 0-9 and 10-19), interleaved in the input, and
  // two landmarks that no vertex sees (marked by an observation session only).
  MapBuilder b(20, 1);
  std::vector<uint32_t> part;  // 0: first route, 1: second, 2: unseen
  for (uint32_t k = 0; k < 30; ++k) {
    const uint32_t route = k % 2;
    const uint32_t first = route * 10 + (k / 2) % 8;
    b.AddLandmark({first, first + 1, first + 2});
    part.push_back(route);
    if (k == 7 || k == 21) {
      b.AddLandmark({}, {0});
      part.push_back(2);
    }
  }
  ProblemOptions o;
  o.budget = 10;
  const SummarizationProblem p = BuildProblem(b.Build(), o);
  const std::vector<uint32_t> order = SpatialColumnOrder(p);
  ASSERT_EQ(order.size(), part.size());
  // Along the order the part changes exactly twice: route, other route, unseen.
  int changes = 0;
  for (size_t t = 1; t < order.size(); ++t) changes += part[order[t]] != part[order[t - 1]] ? 1 : 0;
  EXPECT_EQ(changes, 2);
  EXPECT_EQ(part[order[order.size() - 1]], 2u);
  EXPECT_EQ(part[order[order.size() - 2]], 2u);
}

TEST(SpatialBlocksTest, CutsIntoRunsOfTheBlockSizeShiftedByThePhase) {
  std::vector<uint32_t> order(1000);
  std::iota(order.begin(), order.end(), 0u);
  std::reverse(order.begin(), order.end());  // blocks follow the order, not the column index
  uint32_t num_blocks = 0;
  std::vector<uint32_t> block = SpatialBlocks(order, 300, 0.0, &num_blocks);
  // 300, 300, 400 (the last 100 join their neighbour).
  EXPECT_EQ(num_blocks, 3u);
  EXPECT_EQ(block[999], 0u);
  EXPECT_EQ(block[700], 0u);
  EXPECT_EQ(block[699], 1u);
  EXPECT_EQ(block[400], 1u);
  EXPECT_EQ(block[399], 2u);
  EXPECT_EQ(block[0], 2u);
  // Phase 0.5: 150, 300, 300, 250; every cut of phase 0 is now inside a block.
  block = SpatialBlocks(order, 300, 0.5, &num_blocks);
  EXPECT_EQ(num_blocks, 4u);
  EXPECT_EQ(block[999 - 149], 0u);
  EXPECT_EQ(block[999 - 150], 1u);
  EXPECT_EQ(block[700], block[699]);
  EXPECT_EQ(block[400], block[399]);
  EXPECT_EQ(block[0], 3u);
  // Fewer columns than a block: one block.
  block = SpatialBlocks(std::vector<uint32_t>{2, 0, 1}, 300, 0.5, &num_blocks);
  EXPECT_EQ(num_blocks, 1u);
  EXPECT_EQ(block, (std::vector<uint32_t>{0, 0, 0}));
  EXPECT_THROW(SpatialBlocks(order, 0, 0.0, &num_blocks), InvariantError);
  EXPECT_THROW(SpatialBlocks(order, 300, 1.0, &num_blocks), InvariantError);
}

struct Solved {
  SummarizationResult exact;  // the monolithic MILP, CBC to optimality
  SummarizationResult blocks;
  double heuristic = 0.0;  // the rounding heuristic's objective (the start)
};

// Solves `p` monolithically to optimality and in blocks, and checks what must hold whatever the
// instance: the blocks' result is a selection of the monolithic problem (exactly the budget,
// every landmark once, the objective and slack it reports are its selection's), its bound
// bounds the optimum, the optimum lies within its reported gap, and it improves on its start.
Solved SolveBothWays(const map::Map& m, const SummarizationProblem& p, uint32_t b, uint32_t block_columns) {
  SummarizerOptions o;
  o.problem.budget = p.budget;
  o.problem.min_landmarks_per_vertex = b;
  o.time_limit_s = 120.0;
  o.mip_gap = 0.0;
  o.certify_start = false;
  o.block_columns = 0;
  Solved s;
  s.exact = Summarize(p, Ids(m), 0, o);
  EXPECT_EQ(s.exact.status, SummaryStatus::kOptimal) << s.exact.message;
  EXPECT_EQ(s.exact.message.find("spatial blocks"), std::string::npos) << s.exact.message;

  std::vector<double> by_cost(p.num_columns());
  for (uint32_t i = 0; i < p.num_columns(); ++i) by_cost[i] = -p.cost[i];
  s.heuristic = Evaluate(p, RoundAndRepair(p, by_cost)).objective;
  // Coverage binds: the best-scored selection (the zero-multiplier bound) is not the optimum, so
  // the blocks have something to decide.
  EXPECT_GT(s.exact.objective, LagrangianBound(p, {}) + 1.0);

  o.block_columns = block_columns;
  o.mip_gap = 1e-4;
  s.blocks = Summarize(p, Ids(m), 0, o);
  const SummarizationResult& r = s.blocks;
  EXPECT_NE(r.message.find("spatial blocks"), std::string::npos) << r.message;
  EXPECT_EQ(r.kept.size(), p.budget);
  EXPECT_EQ(r.kept.size() + r.removed.size(), p.num_columns());
  std::vector<uint8_t> keep(p.num_columns(), 0);
  for (const map::LandmarkId id : r.kept) keep[m.LandmarkIndex(id)] = 1;
  std::set<map::LandmarkId> all(r.kept.begin(), r.kept.end());
  all.insert(r.removed.begin(), r.removed.end());
  EXPECT_EQ(all.size(), p.num_columns());
  const Evaluation e = Evaluate(p, keep);
  EXPECT_EQ(e.kept, p.budget);
  // The same sum over the same selection: only the summation order differs.
  EXPECT_NEAR(e.objective, r.objective, 1e-9 * std::abs(e.objective));
  EXPECT_EQ(e.total_slack, r.total_slack);
  EXPECT_EQ(e.rows_short, r.vertices_short);
  // Objectives are sums of some 10^4 costs of magnitude <= 2 and slacks of 10: 1e-6 relative is
  // rounding.
  const double rounding = 1e-6 * std::max(1.0, std::abs(s.exact.objective));
  EXPECT_LE(r.bound, s.exact.objective + rounding);
  EXPECT_GE(r.objective, s.exact.objective - rounding);
  EXPECT_LE(r.objective - s.exact.objective, r.gap * std::abs(r.bound) + rounding);
  EXPECT_LT(r.objective, s.heuristic - rounding);
  return s;
}

// A map like the benchmark's, at a tenth of its size: 35,000 landmarks along a route driven by 3
// rich sessions (1,000 vertices, each seeing ~500 landmarks), budget 15,000 at b = 300, so that
// coverage binds at almost every vertex; blocks of 5,000 landmarks.
TEST(DecompositionTest, OnABenchmarkLikeMapWithinATenthOfAPercentOfTheOptimum) {
  map::SyntheticMapOptions mo;
  mo.num_vertices = 1000;
  mo.num_landmarks = 35000;
  const map::Map m = map::SyntheticMapInMemory(mo);
  ProblemOptions po;
  po.budget = 15000;
  po.min_landmarks_per_vertex = 300;
  const SummarizationProblem p = BuildProblem(m, po);
  const Solved s = SolveBothWays(m, p, 300, 5000);
  // Measured: 0.0019 % to its own bound, 0.0009 % above the optimum (3 s; the exact solve 15 s).
  EXPECT_LE(s.blocks.gap, 1e-3) << s.blocks.message;
  EXPECT_LE((s.blocks.objective - s.exact.objective) / std::abs(s.exact.objective), 1e-3);
}

struct RouteInstance {
  uint64_t seed;
  uint32_t b;  // min landmarks per vertex
};

class DecompositionRandomRouteTest : public ::testing::TestWithParam<RouteInstance> {};

// 6,000 landmarks seen by runs of up to 8 of 1,200 vertices, budget 2,400, blocks of 500
// landmarks (12 blocks of ~100 vertices). Here the blocks' first budgets (their counts of the
// best-scored landmarks) are far from the optimum's where coverage binds unevenly; the passes
// with growing blocks move the budget back: measured 0.05 % (b = 12), 0 (b = 15) and 0.0004 %
// (b = 18) above the optimum after 8 passes, with reported gaps of 1.5 %, 0.01 % and 0.004 %
// (with blocks of a fixed size: 4.2 %, 0.009 %, 0.003 %). Only what must hold is asserted.
TEST_P(DecompositionRandomRouteTest, FeasibleForTheMonolithicProblemAndItsGapCertified) {
  const RouteInstance in = GetParam();
  const map::Map m = RandomMap(6000, 1200, 8, in.seed);
  ProblemOptions po;
  po.budget = 2400;
  po.min_landmarks_per_vertex = in.b;
  const SummarizationProblem p = BuildProblem(m, po);
  const Solved s = SolveBothWays(m, p, in.b, 500);
}

INSTANTIATE_TEST_SUITE_P(RandomRoutes, DecompositionRandomRouteTest,
                         ::testing::Values(RouteInstance{1, 12}, RouteInstance{2, 15}, RouteInstance{3, 18}),
                         [](const ::testing::TestParamInfo<RouteInstance>& param_info) {
                           return "seed" + std::to_string(param_info.param.seed) + "_b" +
                                  std::to_string(param_info.param.b);
                         });

TEST(DecompositionTest, OutOfTimeStillAnExactSelectionNoWorseThanItsStart) {
  // A limit far below one block's root LP: the first pass goes to its budgets without CBC (or is
  // undone), and the result is still a selection of exactly the budget, no worse than the start.
  const map::Map m = RandomMap(6000, 1200, 8, 1);
  SummarizerOptions o;
  o.problem.budget = 2400;
  o.problem.min_landmarks_per_vertex = 12;
  o.certify_start = false;
  o.block_columns = 500;
  o.time_limit_s = 1e-9;
  const SummarizationProblem p = BuildProblem(m, o.problem);
  std::vector<double> by_cost(p.num_columns());
  for (uint32_t i = 0; i < p.num_columns(); ++i) by_cost[i] = -p.cost[i];
  const double heuristic = Evaluate(p, RoundAndRepair(p, by_cost)).objective;
  const SummarizationResult r = Summarize(p, Ids(m), 0, o);
  EXPECT_NE(r.message.find("spatial blocks"), std::string::npos) << r.message;
  EXPECT_EQ(r.kept.size(), 2400u);
  EXPECT_EQ(r.kept.size() + r.removed.size(), 6000u);
  EXPECT_LE(r.objective, heuristic);
  EXPECT_LE(r.bound, r.objective);
}

TEST(DecompositionTest, SmallInstancesStayMonolithic) {
  // Not more than 3·block_columns landmarks: the monolithic MILP, as without blocks.
  const map::Map m = RandomMap(1500, 300, 8, 5);
  SummarizerOptions o;
  o.problem.budget = 400;
  o.problem.min_landmarks_per_vertex = 12;
  o.certify_start = false;
  o.block_columns = 500;
  const SummarizationResult r = Summarize(m, o);
  EXPECT_EQ(r.message.find("spatial blocks"), std::string::npos) << r.message;
  EXPECT_EQ(r.kept.size(), 400u);
}

TEST(DecompositionTest, BudgetTooSmallForBIsStillExactAndReportsTheSlack) {
  // 40 vertices each seeing 5 landmarks of its own, b = 5, budget 80: 200 wanted, 120 missing
  // whatever the selection; blocks of 50 landmarks.
  MapBuilder b(40, 1);
  for (uint32_t v = 0; v < 40; ++v) {
    for (uint32_t k = 0; k < 5; ++k) b.AddLandmark({v}, k % 2 == 0 ? std::vector<uint32_t>{0} : std::vector<uint32_t>{});
  }
  const map::Map m = b.Build();
  SummarizerOptions o;
  o.problem.budget = 80;
  o.problem.min_landmarks_per_vertex = 5;
  o.certify_start = false;
  o.block_columns = 50;
  const SummarizationResult r = Summarize(m, o);
  EXPECT_NE(r.message.find("spatial blocks"), std::string::npos) << r.message;
  EXPECT_EQ(r.kept.size(), 80u);
  EXPECT_EQ(r.total_slack, 120u);
  EXPECT_LE(r.bound, r.objective);
}

}  // namespace
}  // namespace perennial::summarization
