// The summarization ILP and its back-ends on small maps whose optimum is known by enumeration.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>
#include <set>

#include "perennial/common/error.h"
#include "perennial/map/invariants.h"
#include "perennial/summarization/problem.h"
#include "perennial/summarization/summarizer.h"
#include "test_maps.h"

namespace perennial::summarization {
namespace {

using testing::MapBuilder;
using testing::RandomMap;

struct BruteForce {
  double objective = std::numeric_limits<double>::infinity();
  uint64_t min_slack = std::numeric_limits<uint64_t>::max();  // over all budget-sized subsets
};

// Every subset of exactly `budget` columns (the instances have at most ~14 landmarks).
BruteForce Enumerate(const SummarizationProblem& p) {
  const uint32_t n = p.num_columns();
  EXPECT_LE(n, 20u);
  BruteForce best;
  std::vector<uint8_t> keep(n);
  for (uint32_t mask = 0; mask < (1u << n); ++mask) {
    if (static_cast<uint64_t>(std::popcount(mask)) != p.budget) continue;
    for (uint32_t i = 0; i < n; ++i) keep[i] = (mask >> i) & 1u;
    const Evaluation e = Evaluate(p, keep);
    best.objective = std::min(best.objective, e.objective);
    best.min_slack = std::min(best.min_slack, e.total_slack);
  }
  return best;
}

std::vector<map::LandmarkId> Ids(const map::Map& m) {
  std::vector<map::LandmarkId> ids;
  for (const map::Landmark& l : m.landmarks()) ids.push_back(l.id);
  return ids;
}

SummarizerOptions Options(uint64_t budget, uint32_t b, SummarizerSolver solver) {
  SummarizerOptions o;
  o.problem.budget = budget;
  o.problem.min_landmarks_per_vertex = b;
  o.solver = solver;
  o.time_limit_s = 20.0;
  o.mip_gap = 0.0;  // prove optimality: the comparison with enumeration is exact
  o.certify_start = false;  // always run CBC itself
  return o;
}

// Objectives are sums of a few dozen doubles of magnitude <= 10; anything beyond 1e-7 is a
// different selection, not rounding.
constexpr double kObjectiveTolerance = 1e-7;

TEST(BuildProblemTest, CostsRowsAndBothOrientationsOfA) {
  MapBuilder b(4, 2);
  b.AddLandmark({0, 1, 2});          // 3 observations, 1 session
  b.AddLandmark({1}, {0, 1}, 3);     // 1 + 6 observations, 3 sessions
  b.AddLandmark({1, 2}, {0});        // 2 + 1 observations, 2 sessions
  // vertex 3 observes nothing: no row
  const map::Map m = b.Build();
  ProblemOptions o;
  o.budget = 2;
  o.min_landmarks_per_vertex = 2;
  const SummarizationProblem p = BuildProblem(m, o);
  ASSERT_EQ(p.num_columns(), 3u);
  ASSERT_EQ(p.num_rows(), 3u);
  EXPECT_EQ(p.row_vertex, (std::vector<uint32_t>{0, 1, 2}));
  // r_j = min(b, what the vertex sees): vertex 0 sees one landmark only.
  EXPECT_EQ(p.rhs, (std::vector<uint32_t>{1, 2, 2}));
  EXPECT_EQ(p.num_nonzeros(), 6u);
  EXPECT_EQ(std::vector<uint32_t>(p.Row(1).begin(), p.Row(1).end()), (std::vector<uint32_t>{0, 1, 2}));
  EXPECT_EQ(std::vector<uint32_t>(p.Column(0).begin(), p.Column(0).end()), (std::vector<uint32_t>{0, 1, 2}));
  EXPECT_EQ(std::vector<uint32_t>(p.Column(2).begin(), p.Column(2).end()), (std::vector<uint32_t>{1, 2}));
  // q_i = -((|Z_i| + 1) / (n_i + 2) + obs_i / 7) with the default weights 1, 1; every landmark was
  // created by the first of the 3 sessions (n_i = 3).
  EXPECT_NEAR(p.cost[0], -(2.0 / 5 + 3.0 / 7), 1e-12);
  EXPECT_NEAR(p.cost[1], -(4.0 / 5 + 7.0 / 7), 1e-12);
  EXPECT_NEAR(p.cost[2], -(3.0 / 5 + 3.0 / 7), 1e-12);
}

TEST(BuildProblemTest, TheSessionTermIsARateSinceCreationSoNewLandmarksAreNotCheapest) {
  MapBuilder b(2, 2);
  b.AddLandmark({0});  // created by session 1, seen in 1 of the 3 sessions since
  b.AddLandmark({1});  // the same count, but created by the last session: seen in 1 of 1
  b.SetCreatedBy(1, map::SessionId(3));
  ProblemOptions o;
  o.budget = 1;
  o.observation_weight = 0.0;
  const SummarizationProblem p = BuildProblem(b.Build(), o);
  EXPECT_NEAR(p.cost[0], -2.0 / 5, 1e-12);
  EXPECT_NEAR(p.cost[1], -2.0 / 3, 1e-12);
}

TEST(BuildProblemTest, RejectsBadOptions) {
  const map::Map m = RandomMap(5, 3, 2, 1);
  ProblemOptions o;
  o.budget = 0;
  EXPECT_THROW(BuildProblem(m, o), InputError);
  o.budget = 2;
  o.slack_cost = 0.0;
  EXPECT_THROW(BuildProblem(m, o), InputError);
  o.slack_cost = 10.0;
  o.session_weight = o.observation_weight = 0.0;
  EXPECT_THROW(BuildProblem(m, o), InputError);
  SummarizerOptions s;
  s.problem.budget = 2;
  s.time_limit_s = 0.0;
  EXPECT_THROW(Summarize(m, s), InputError);
}

// Random instances in which coverage binds at some vertices (b up to 4 of ~5 visible landmarks)
// and does not at others, with budgets from tight to loose.
struct Instance {
  uint64_t seed;
  uint32_t landmarks;
  uint32_t vertices;
  uint32_t max_run;
  uint64_t budget;
  uint32_t b;
};

class EnumerationTest : public ::testing::TestWithParam<Instance> {};

TEST_P(EnumerationTest, CbcReachesTheOptimumAndIpoptIsWithinItsGap) {
  const Instance in = GetParam();
  const map::Map m = RandomMap(in.landmarks, in.vertices, in.max_run, in.seed);
  const SummarizationProblem p = BuildProblem(m, Options(in.budget, in.b, SummarizerSolver::kCbc).problem);
  const BruteForce best = Enumerate(p);

  const SummarizationResult cbc = Summarize(m, Options(in.budget, in.b, SummarizerSolver::kCbc));
  EXPECT_EQ(cbc.status, SummaryStatus::kOptimal) << cbc.message;
  EXPECT_NEAR(cbc.objective, best.objective, kObjectiveTolerance);
  EXPECT_EQ(cbc.kept.size(), in.budget);
  EXPECT_EQ(cbc.kept.size() + cbc.removed.size(), in.landmarks);
  EXPECT_LE(cbc.bound, best.objective + kObjectiveTolerance);
  EXPECT_LE(cbc.gap, 1e-6);
  EXPECT_EQ(cbc.total_slack == 0, cbc.vertices_short == 0);

  const SummarizationResult ip = Summarize(m, Options(in.budget, in.b, SummarizerSolver::kIpopt));
  EXPECT_TRUE(ip.status == SummaryStatus::kRounded) << ip.message;
  EXPECT_EQ(ip.kept.size(), in.budget);
  EXPECT_EQ(ip.kept.size() + ip.removed.size(), in.landmarks);
  // The bound is certified: it never exceeds the true optimum, so the optimum lies within the
  // reported gap of the rounded objective.
  EXPECT_LE(ip.bound, best.objective + kObjectiveTolerance);
  EXPECT_GE(ip.objective, best.objective - kObjectiveTolerance);
  EXPECT_LE(ip.objective - best.objective, ip.gap * std::abs(ip.bound) + kObjectiveTolerance);
  EXPECT_TRUE(std::isfinite(ip.relaxation_objective));
  // The relaxation lies between the Lagrangian bound and the integer optimum (Ipopt's tolerance
  // 1e-7 relative on objectives of magnitude ~10 allows 1e-5).
  EXPECT_LE(ip.relaxation_objective, best.objective + 1e-5);
  EXPECT_GE(ip.relaxation_objective, ip.bound - 1e-5);
  // Repair restores coverage whenever some selection of the budget's size has none missing.
  if (best.min_slack == 0) {
    EXPECT_EQ(ip.total_slack, 0u);
  }
}

const Instance kInstances[] = {{1, 12, 6, 4, 6, 2},  {2, 12, 6, 4, 4, 3}, {3, 12, 8, 3, 7, 2},
                               {4, 12, 5, 5, 3, 3},  {5, 13, 7, 4, 8, 4}, {6, 12, 6, 6, 5, 2},
                               {7, 14, 9, 3, 6, 1},  {8, 12, 4, 4, 2, 4}, {9, 12, 10, 2, 9, 2},
                               {10, 14, 6, 5, 7, 3}};

INSTANTIATE_TEST_SUITE_P(SmallMaps, EnumerationTest, ::testing::ValuesIn(kInstances),
                         [](const ::testing::TestParamInfo<Instance>& param_info) {
                           return "seed" + std::to_string(param_info.param.seed);
                         });

// The comparison above only means something if the instances exercise the coverage rows: in
// some the optimum pays slack, in others coverage changes the selection (the zero-multiplier
// bound, i.e. the best n by score, is below the optimum) without any slack.
TEST(EnumerationInstancesTest, CoverageBindsInSomeAndSlackIsPaidInOthers) {
  int with_slack = 0;
  int binding_without_slack = 0;
  for (const Instance& in : kInstances) {
    const map::Map m = RandomMap(in.landmarks, in.vertices, in.max_run, in.seed);
    const SummarizationProblem p = BuildProblem(m, Options(in.budget, in.b, SummarizerSolver::kCbc).problem);
    const BruteForce best = Enumerate(p);
    if (best.min_slack > 0) {
      ++with_slack;
    } else if (LagrangianBound(p, {}) < best.objective - 1e-9) {
      ++binding_without_slack;
    }
  }
  EXPECT_GE(with_slack, 2);
  EXPECT_GE(binding_without_slack, 2);
}

TEST(SummarizeTest, WithoutBindingCoverageKeepsTheBestScoredLandmarks) {
  // b = 1 and every vertex sees many landmarks: the optimum is the n most valuable landmarks.
  MapBuilder b(3, 2);
  std::vector<uint32_t> all{0, 1, 2};
  b.AddLandmark(all);               // 0: 1 session, 3 obs
  b.AddLandmark(all, {0, 1}, 2);    // 1: 3 sessions, 7 obs  (best)
  b.AddLandmark(all, {0});          // 2: 2 sessions, 4 obs
  b.AddLandmark({0});               // 3: 1 session, 1 obs   (worst)
  b.AddLandmark(all, {1}, 4);       // 4: 2 sessions, 7 obs
  const map::Map m = b.Build();
  const SummarizationResult r = Summarize(m, Options(3, 1, SummarizerSolver::kCbc));
  EXPECT_EQ(r.kept, (std::vector<map::LandmarkId>{m.landmarks()[1].id, m.landmarks()[2].id,
                                                   m.landmarks()[4].id}));
  EXPECT_EQ(r.total_slack, 0u);
  // Coverage does not bind, so the zero-multiplier bound is the optimum itself.
  EXPECT_NEAR(r.bound, r.objective, 1e-9);
}

TEST(SummarizeTest, CertifiedStartSkipsCbcOnlyWhenTheBoundProvesIt) {
  for (const Instance& in : kInstances) {
    const map::Map m = RandomMap(in.landmarks, in.vertices, in.max_run, in.seed);
    SummarizerOptions o = Options(in.budget, in.b, SummarizerSolver::kCbc);
    o.certify_start = true;
    const SummarizationResult r = Summarize(m, o);
    const BruteForce best = Enumerate(BuildProblem(m, o.problem));
    EXPECT_NEAR(r.objective, best.objective, kObjectiveTolerance) << "seed " << in.seed;
    const bool skipped = r.message.find("CBC not needed") != std::string::npos;
    if (skipped) {
      EXPECT_NEAR(r.bound, r.objective, kObjectiveTolerance) << "seed " << in.seed;
    }
  }
}

TEST(SummarizeTest, CoverageOutweighsScore) {
  // Vertex 2 sees only landmark 3, the least valuable one; keeping it costs score but saves
  // slack, and λ > w_s + w_o makes that the optimum.
  MapBuilder b(3, 1);
  b.AddLandmark({0, 1}, {0}, 3);
  b.AddLandmark({0, 1}, {0}, 3);
  b.AddLandmark({0, 1}, {0}, 2);
  b.AddLandmark({2});
  const map::Map m = b.Build();
  for (const SummarizerSolver s : {SummarizerSolver::kCbc, SummarizerSolver::kIpopt}) {
    const SummarizationResult r = Summarize(m, Options(2, 1, s));
    EXPECT_EQ(r.total_slack, 0u) << SolverName(s);
    EXPECT_TRUE(std::find(r.kept.begin(), r.kept.end(), m.landmarks()[3].id) != r.kept.end())
        << SolverName(s);
  }
}

TEST(SummarizeTest, BudgetTooSmallForBReportsSlack) {
  // 4 vertices each seeing 5 landmarks of its own; b = 5 needs 20 landmarks, the budget is 8.
  MapBuilder b(4, 1);
  for (uint32_t v = 0; v < 4; ++v) {
    for (uint32_t k = 0; k < 5; ++k) b.AddLandmark({v}, k % 2 == 0 ? std::vector<uint32_t>{0} : std::vector<uint32_t>{});
  }
  const map::Map m = b.Build();
  for (const SummarizerSolver s : {SummarizerSolver::kCbc, SummarizerSolver::kIpopt}) {
    const SummarizationResult r = Summarize(m, Options(8, 5, s));
    EXPECT_EQ(r.kept.size(), 8u) << SolverName(s);
    // 20 wanted, 8 kept: 12 missing whatever the selection.
    EXPECT_EQ(r.total_slack, 12u) << SolverName(s);
    EXPECT_EQ(r.vertices_short, 4u) << SolverName(s);
    EXPECT_EQ(r.vertices_constrained, 4u);
    EXPECT_GE(r.objective, 12 * 10.0 - 8 * 2.0) << "λ·slack dominates the objective";
  }
}

TEST(SummarizeTest, MapUnderBudgetIsUnchanged) {
  const map::Map m = RandomMap(10, 5, 3, 3);
  for (const uint64_t budget : {10u, 50u}) {
    const SummarizationResult r = Summarize(m, Options(budget, 2, SummarizerSolver::kCbc));
    EXPECT_EQ(r.status, SummaryStatus::kUnderBudget);
    EXPECT_TRUE(r.removed.empty());
    EXPECT_EQ(r.kept, Ids(m));
    EXPECT_EQ(r.gap, 0.0);
    EXPECT_NE(r.message.find("nothing to remove"), std::string::npos) << r.message;
  }
}

// The time limit binds CBC's root LP too. 20,000 landmarks seen by runs of up to 8 of 2,000
// vertices, budget 8,000: at b = 18 a fifth of the vertices are short under the best-scored
// selection (the root LP goes to the dual simplex), at b = 30 almost all (to the barrier). The
// root LP alone takes 0.1-0.25 s there (measured), the limit is 1 ms, so Clp is stopped in it
// whatever the machine.
TEST(SummarizeTest, CbcTimeLimitInterruptsTheRootLp) {
  const map::Map m = RandomMap(20000, 2000, 8, 1);
  for (const uint32_t b : {18u, 30u}) {
    SummarizerOptions o = Options(8000, b, SummarizerSolver::kCbc);
    const SummarizationProblem p = BuildProblem(m, o.problem);
    std::vector<double> by_cost(p.num_columns());
    for (uint32_t i = 0; i < p.num_columns(); ++i) by_cost[i] = -p.cost[i];
    const double heuristic = Evaluate(p, RoundAndRepair(p, by_cost)).objective;
    // Coverage binds: the zero-multiplier bound does not prove the heuristic's selection, so
    // there is an LP to solve.
    ASSERT_GT(heuristic, LagrangianBound(p, {}) + 1.0) << "b = " << b;
    o.time_limit_s = 1e-3;
    const SummarizationResult r = Summarize(m, o);
    EXPECT_EQ(r.status, SummaryStatus::kHeuristicFallback) << "b = " << b << ": " << r.message;
    EXPECT_NE(r.message.find("root LP hit the time limit"), std::string::npos) << r.message;
    EXPECT_EQ(r.kept.size(), 8000u) << "b = " << b;
    EXPECT_EQ(r.kept.size() + r.removed.size(), 20000u) << "b = " << b;
    // It is the rounding heuristic's selection (the same selection, evaluated the same way).
    EXPECT_DOUBLE_EQ(r.objective, heuristic) << "b = " << b;
    EXPECT_LE(r.bound, r.objective) << "b = " << b;
    // The bound (from the duals of the interrupted LP) is a bound on the optimum, which CBC
    // proves within a generous limit (0.4 s measured).
    o.time_limit_s = 60.0;
    const SummarizationResult optimal = Summarize(m, o);
    ASSERT_EQ(optimal.status, SummaryStatus::kOptimal) << optimal.message;
    // Objectives are sums of 8,000 costs of magnitude <= 2 and slacks of 10: 1e-6 is rounding.
    EXPECT_LE(r.bound, optimal.objective + 1e-6) << "b = " << b;
    EXPECT_GE(r.objective, optimal.objective - 1e-6) << "b = " << b;
  }
}

TEST(LagrangianBoundTest, AnyMultipliersBoundTheOptimum) {
  std::mt19937_64 rng(7);
  for (uint64_t seed = 20; seed < 26; ++seed) {
    const map::Map m = RandomMap(12, 6, 4, seed);
    ProblemOptions o;
    o.budget = 5;
    o.min_landmarks_per_vertex = 3;
    const SummarizationProblem p = BuildProblem(m, o);
    const BruteForce best = Enumerate(p);
    EXPECT_LE(LagrangianBound(p, {}), best.objective + 1e-12);
    std::uniform_real_distribution<double> pi(-2.0, 14.0);  // also outside [0, λ]: clamped
    for (int trial = 0; trial < 20; ++trial) {
      std::vector<double> mult(p.num_rows());
      for (double& v : mult) v = pi(rng);
      EXPECT_LE(LagrangianBound(p, mult), best.objective + 1e-9);
    }
  }
}

TEST(RoundAndRepairTest, MeetsBudgetAndRestoresCoverageFromABadStart) {
  int improved = 0;
  for (uint64_t seed = 30; seed < 40; ++seed) {
    const map::Map m = RandomMap(14, 7, 4, seed);
    ProblemOptions o;
    o.budget = 7;
    o.min_landmarks_per_vertex = 2;
    const SummarizationProblem p = BuildProblem(m, o);
    // Worst landmarks first: the rounding alone is as bad as it gets.
    const std::vector<double> priority(p.cost.begin(), p.cost.end());
    std::vector<uint32_t> order(p.num_columns());
    std::iota(order.begin(), order.end(), 0u);
    std::stable_sort(order.begin(), order.end(), [&](uint32_t a, uint32_t b) { return p.cost[a] > p.cost[b]; });
    std::vector<uint8_t> rounded(p.num_columns(), 0);
    for (uint32_t k = 0; k < 7; ++k) rounded[order[k]] = 1;
    const Evaluation before = Evaluate(p, rounded);

    RepairStats stats;
    const std::vector<uint8_t> keep = RoundAndRepair(p, priority, &stats);
    const Evaluation e = Evaluate(p, keep);
    EXPECT_EQ(e.kept, 7u);
    EXPECT_LE(e.objective, before.objective + 1e-12) << "seed " << seed;
    EXPECT_LE(e.total_slack, before.total_slack) << "seed " << seed;
    improved += e.objective < before.objective - 1e-9 ? 1 : 0;
    // Not asserted: zero slack whenever a cover exists. The repair is a single-swap local search
    // and can stall above a feasible cover from this worst-first start (seed 38 keeps 2 units
    // under the rate cost of problem.h); the exact path is CBC, and from Ipopt's relaxation,
    // the start it is built for, EnumerationTest.CbcReachesTheOptimumAndIpoptIsWithinItsGap checks it.
  }
  // The worst-first start is far from the optimum on almost every instance; a repair that rarely
  // moves would be broken.
  EXPECT_GE(improved, 8);
}

}  // namespace
}  // namespace perennial::summarization
