// Ranking functions on hand-made maps whose correct ranking is known: the appearance classes
// (with observation sessions), f_0, f_rand, f_orig, f_rank with its window, the first-chance
// policies when a new class becomes relevant, ties, and the feedback contract.
#include "perennial/localization/ranking.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <random>
#include <set>
#include <vector>

#include "perennial/common/error.h"

namespace perennial::localization {
namespace {

using map::CameraIndex;
using map::LandmarkId;
using map::SessionId;
using map::SessionKind;
using map::VertexId;

// Sessions 1..num_rich are rich (one vertex each at the origin), the next num_obs are
// observation sessions. Add(Z) makes a landmark observed exactly by the sessions Z: a keypoint
// observation per rich session, a mark per observation session.
class MapBuilder {
 public:
  MapBuilder(int num_rich, int num_obs) : num_rich_(num_rich) {
    for (int s = 1; s <= num_rich + num_obs; ++s) {
      const SessionKind kind = s <= num_rich ? SessionKind::kRich : SessionKind::kObservation;
      std::string name = "s";  // not "s" + ...: GCC 12's -Wrestrict false positive
      name += std::to_string(s);
      data_.sessions.push_back({SessionId(s), name, kind, s, s, {}, ""});
      if (kind == SessionKind::kRich) {
        map::Vertex v;
        v.id = VertexId(100 + s);
        v.session = SessionId(s);
        data_.vertices.push_back(v);
      }
    }
  }

  // Returns the landmark's index in the Map (landmarks keep insertion order).
  uint32_t Add(const std::vector<int>& z, const Eigen::Vector3d& position = {5.0, 0.0, 1.0}) {
    map::Landmark lm;
    lm.id = LandmarkId(1000 + static_cast<int64_t>(data_.landmarks.size()));
    lm.position_in_map = position;
    lm.created_by = SessionId(z.front());
    for (const int s : z) {
      if (s <= num_rich_) {
        data_.observations.push_back({VertexId(100 + s), lm.id, CameraIndex(0),
                                      static_cast<uint32_t>(data_.observations.size()), 1.0f,
                                      1.0f});
        ++lm.observation_count;
      } else {
        data_.marks.push_back({lm.id, SessionId(s), 1});
      }
    }
    data_.landmarks.push_back(lm);
    return static_cast<uint32_t>(data_.landmarks.size() - 1);
  }

  std::vector<uint32_t> AddMany(int count, const std::vector<int>& z) {
    std::vector<uint32_t> out;
    for (int i = 0; i < count; ++i) out.push_back(Add(z));
    return out;
  }

  map::Map Build() const { return map::Map(data_); }
  map::MapData& data() { return data_; }

 private:
  int num_rich_;
  map::MapData data_;
};

using V = std::vector<uint32_t>;

RankerOptions Opts(RankingFunction f, double sr) {
  RankerOptions o;
  o.function = f;
  o.selection.selection_ratio = sr;
  return o;
}

std::vector<uint32_t> Concat(std::initializer_list<std::vector<uint32_t>> parts) {
  std::vector<uint32_t> out;
  for (const auto& p : parts) out.insert(out.end(), p.begin(), p.end());
  return out;
}

std::vector<uint32_t> AllIndices(const map::Map& m) {
  std::vector<uint32_t> out(m.landmarks().size());
  for (uint32_t i = 0; i < out.size(); ++i) out[i] = i;
  return out;
}

TEST(RankingTest, NamesRoundTrip) {
  for (const char* name : {"f0", "frand", "forig", "frank"}) {
    EXPECT_EQ(RankingFunctionName(ParseRankingFunction(name)), name);
  }
  for (const char* name : {"none", "quota", "prior"}) {
    EXPECT_EQ(FirstChanceName(ParseFirstChance(name)), name);
  }
  try {
    ParseRankingFunction("fbest");
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("fbest"), std::string::npos) << e.what();
  }
  EXPECT_THROW(ParseFirstChance("greedy"), InputError);
}

TEST(RankingTest, ClassesGroupEqualSessionSetsIncludingObservationSessions) {
  MapBuilder b(2, 1);  // rich 1, 2; observation session 3
  const uint32_t a0 = b.Add({1});
  const uint32_t ab = b.Add({1, 2});
  const uint32_t a1 = b.Add({1});
  const uint32_t a_obs = b.Add({1, 3});  // {1} plus an observation-session mark
  const uint32_t bb = b.Add({2});
  const uint32_t ab2 = b.Add({2, 1});  // same set, other order
  const map::Map m = b.Build();
  const AppearanceClasses classes(m);
  EXPECT_EQ(classes.num_landmarks(), 6u);
  EXPECT_EQ(classes.num_classes(), 4u);
  EXPECT_EQ(classes.ClassOf(a0), classes.ClassOf(a1));
  EXPECT_EQ(classes.ClassOf(ab), classes.ClassOf(ab2));
  EXPECT_NE(classes.ClassOf(a0), classes.ClassOf(a_obs));
  EXPECT_NE(classes.ClassOf(a0), classes.ClassOf(bb));
  EXPECT_NE(classes.ClassOf(ab), classes.ClassOf(bb));
  // Dense ids in order of first landmark.
  EXPECT_EQ(classes.ClassOf(a0), 0u);
  EXPECT_EQ(classes.ClassOf(ab), 1u);
  EXPECT_EQ(classes.ClassOf(a_obs), 2u);
  EXPECT_EQ(classes.ClassSize(0), 2u);
  EXPECT_EQ(classes.ClassSize(1), 2u);
  const auto z = classes.Sessions(classes.ClassOf(a_obs));
  ASSERT_EQ(z.size(), 2u);
  EXPECT_EQ(z[0], SessionId(1));
  EXPECT_EQ(z[1], SessionId(3));
  const auto zi = classes.SessionIndices(classes.ClassOf(a_obs));
  ASSERT_EQ(zi.size(), 2u);
  EXPECT_EQ(zi[1], m.SessionIndex(SessionId(3)));
  EXPECT_THROW(classes.ClassOf(6), InputError);

  // Without the observation sessions the mark of session 3 is ignored: a_obs joins {1}.
  const AppearanceClasses rich_only(m, /*observation_sessions=*/false);
  EXPECT_EQ(rich_only.num_classes(), 3u);
  EXPECT_EQ(rich_only.ClassOf(a_obs), rich_only.ClassOf(a0));
  EXPECT_EQ(rich_only.ClassSize(rich_only.ClassOf(a0)), 3u);
  EXPECT_NE(rich_only.ClassOf(ab), rich_only.ClassOf(bb));
  const auto z_rich = rich_only.Sessions(rich_only.ClassOf(a_obs));
  ASSERT_EQ(z_rich.size(), 1u);
  EXPECT_EQ(z_rich[0], SessionId(1));
}

TEST(RankingTest, F0WithFullRatioSelectsTheWholeCandidateSet) {
  MapBuilder b(1, 0);
  b.AddMany(5, {1});
  b.Add({1}, {200.0, 0.0, 1.0});  // far away: not a candidate at the origin
  b.AddMany(4, {1});
  map::MapData& d = b.data();
  // A second vertex near the far landmark, and the far landmark seen only from it.
  map::Vertex far;
  far.id = VertexId(500);
  far.session = SessionId(1);
  far.map_from_body.translation = Eigen::Vector3d(200.0, 0.0, 0.0);
  d.vertices.push_back(far);
  for (map::Observation& o : d.observations) {
    if (o.landmark == LandmarkId(1005)) o.vertex = VertexId(500);
  }
  const map::Map m = b.Build();
  const std::vector<uint32_t> c = m.CandidateLandmarkIndices(Eigen::Vector3d::Zero(), 30.0);
  ASSERT_EQ(c.size(), 9u);
  Ranker f0(m, Opts(RankingFunction::kF0, 1.0));
  const RankedSelection s = f0.Select(c);
  EXPECT_EQ(s.selected, c);
  EXPECT_EQ(s.num_candidates, 9u);
  EXPECT_EQ(s.num_exploration, 0u);
  for (const double score : f0.Score(c)) EXPECT_EQ(score, 0.0);
  // At sr = 0.5, ceil(4.5) = 5 of the candidates, the same ones every time.
  Ranker half(m, Opts(RankingFunction::kF0, 0.5));
  const RankedSelection h1 = half.Select(c);
  EXPECT_EQ(h1.selected.size(), 5u);
  EXPECT_EQ(half.Select(c).selected, h1.selected);
}

TEST(RankingTest, FRandIsDeterministicPerSeedAndUniform) {
  MapBuilder b(1, 0);
  b.AddMany(100, {1});
  const map::Map m = b.Build();
  const std::vector<uint32_t> c = AllIndices(m);
  RankerOptions o = Opts(RankingFunction::kRandom, 0.2);
  Ranker r1(m, o);
  Ranker r2(m, o);
  o.seed = 2;
  Ranker r3(m, o);
  const std::vector<uint32_t> first = r1.Select(c).selected;
  EXPECT_EQ(first.size(), 20u);
  EXPECT_EQ(r2.Select(c).selected, first);
  EXPECT_NE(r3.Select(c).selected, first);
  // The next iteration draws anew.
  EXPECT_NE(r1.Select(c).selected, first);
  r1.Reset();
  EXPECT_EQ(r1.Select(c).selected, first);

  // Selection frequencies over many iterations: each landmark is picked with probability
  // sr = 0.2, so its count over 2000 draws is Binomial(2000, 0.2): mean 400, sd 17.9. A 5 sd band
  // (+-90) leaves a false failure probability of ~1e-4 over the 100 landmarks.
  constexpr int kIterations = 2000;
  std::vector<int> count(c.size(), 0);
  Ranker r(m, Opts(RankingFunction::kRandom, 0.2));
  for (int k = 0; k < kIterations; ++k) {
    for (const uint32_t l : r.Select(c).selected) ++count[l];
  }
  for (size_t l = 0; l < count.size(); ++l) {
    EXPECT_NEAR(count[l], 400, 90) << "landmark " << l;
  }
}

TEST(RankingTest, FOrigFollowsEquationSixWithTheLastObservations) {
  MapBuilder b(3, 0);
  const std::vector<uint32_t> a = b.AddMany(3, {1});
  const std::vector<uint32_t> bs = b.AddMany(3, {2});
  const std::vector<uint32_t> ab = b.AddMany(3, {1, 2});
  const std::vector<uint32_t> cs = b.AddMany(3, {3});
  const map::Map m = b.Build();
  const std::vector<uint32_t> all = AllIndices(m);
  Ranker r(m, Opts(RankingFunction::kOriginal, 0.25));
  // V = O_{k-1} = {a0, a1, ab0}: |V_1| = 3, |V_2| = 1, |V_3| = 0.
  r.Feedback(all, V{a[0], a[1], ab[0]});
  const std::vector<double> s = r.Score(V{a[2], bs[0], ab[2], cs[0]});
  EXPECT_DOUBLE_EQ(s[0], 3.0);                // Z = {1}
  EXPECT_DOUBLE_EQ(s[1], 1.0);                // Z = {2}
  EXPECT_DOUBLE_EQ(s[2], (3.0 + 1.0) / 2.0);  // Z = {1, 2}
  EXPECT_DOUBLE_EQ(s[3], 0.0);                // Z = {3}
  // n = ceil(0.25 * 12) = 3: the three {1} landmarks.
  const std::vector<uint32_t> sel = r.Select(all).selected;
  EXPECT_EQ(std::set<uint32_t>(sel.begin(), sel.end()), std::set<uint32_t>(a.begin(), a.end()));

  // V is only the last iteration: an iteration that observed {3} replaces it entirely.
  r.Feedback(all, V{cs[0]});
  const std::vector<double> s2 = r.Score(V{a[0], cs[1]});
  EXPECT_DOUBLE_EQ(s2[0], 0.0);
  EXPECT_DOUBLE_EQ(s2[1], 1.0);
}

TEST(RankingTest, FOrigWindowIsASetOfLandmarks) {
  MapBuilder b(2, 0);
  const std::vector<uint32_t> a = b.AddMany(3, {1});
  const std::vector<uint32_t> bs = b.AddMany(3, {2});
  const map::Map m = b.Build();
  RankerOptions o = Opts(RankingFunction::kOriginal, 0.5);
  o.orig_window = 2;
  Ranker r(m, o);
  const std::vector<uint32_t> all = AllIndices(m);
  r.Feedback(all, V{a[0], a[1]});
  r.Feedback(all, V{a[0], bs[0]});  // a0 again: V = {a0, a1, b0}
  EXPECT_DOUBLE_EQ(r.Score(V{a[2]})[0], 2.0);
  EXPECT_DOUBLE_EQ(r.Score(V{bs[2]})[0], 1.0);
  r.Feedback(all, V{});  // the first iteration leaves: V = {a0, b0}
  EXPECT_DOUBLE_EQ(r.Score(V{a[2]})[0], 1.0);
  EXPECT_DOUBLE_EQ(r.Score(V{bs[2]})[0], 1.0);
}

TEST(RankingTest, FRankIsTheObservationRateOfTheClassOverTheWindow) {
  MapBuilder b(2, 0);
  const std::vector<uint32_t> x = b.AddMany(10, {1});
  const std::vector<uint32_t> y = b.AddMany(10, {2});
  const std::vector<uint32_t> w = b.AddMany(10, {1, 2});
  const map::Map m = b.Build();
  RankerOptions o = Opts(RankingFunction::kRank, 1.0 / 3.0);
  o.first_chance = FirstChance::kNone;
  o.rank_window = 2;
  Ranker r(m, o);
  const uint32_t cx = r.classes().ClassOf(x[0]);
  const uint32_t cy = r.classes().ClassOf(y[0]);
  const uint32_t cw = r.classes().ClassOf(w[0]);

  // Iteration 1: X 8/10, Y 2/10, W never selected.
  r.Feedback(Concat({x, y}), Concat({V(x.begin(), x.begin() + 8), V(y.begin(), y.begin() + 2)}));
  EXPECT_DOUBLE_EQ(r.Score(V{x[9]})[0], 0.8);
  EXPECT_DOUBLE_EQ(r.Score(V{y[9]})[0], 0.2);
  EXPECT_DOUBLE_EQ(r.Score(V{w[0]})[0], 0.0);
  const std::vector<uint32_t> all = Concat({w, y, x});
  RankedSelection s = r.Select(all);
  ASSERT_EQ(s.selected.size(), 10u);
  EXPECT_EQ(std::set<uint32_t>(s.selected.begin(), s.selected.end()),
            std::set<uint32_t>(x.begin(), x.end()));

  // Iteration 2: Y 10/10. The window holds both: Y = 12/20.
  r.Feedback(y, y);
  EXPECT_EQ(r.WindowCounts(cy).selected, 20u);
  EXPECT_EQ(r.WindowCounts(cy).observed, 12u);
  EXPECT_DOUBLE_EQ(r.Score(V{y[0]})[0], 0.6);
  EXPECT_DOUBLE_EQ(r.Score(V{x[0]})[0], 0.8);

  // Iteration 3: X selected, nothing seen; iteration 1 leaves the window.
  r.Feedback(x, V{});
  EXPECT_EQ(r.WindowCounts(cx).selected, 10u);
  EXPECT_EQ(r.WindowCounts(cx).observed, 0u);
  EXPECT_DOUBLE_EQ(r.Score(V{x[0]})[0], 0.0);
  EXPECT_DOUBLE_EQ(r.Score(V{y[0]})[0], 1.0);
  EXPECT_EQ(r.WindowCounts(cw).selected, 0u);
  s = r.Select(all);
  EXPECT_EQ(std::set<uint32_t>(s.selected.begin(), s.selected.end()),
            std::set<uint32_t>(y.begin(), y.end()));
  EXPECT_EQ(r.iterations_fed_back(), 3u);
  r.Reset();
  EXPECT_EQ(r.iterations_fed_back(), 0u);
  EXPECT_DOUBLE_EQ(r.Score(V{y[0]})[0], 0.0);
}

TEST(RankingTest, ObservationSessionsSplitClassesAndSharpenFRank) {
  // Two rich sessions; landmarks of session 1 that an observation session (3) re-observed at
  // dusk. Under dusk light only the marked ones are visible. With the marks, f_rank learns that
  // the marked class works and the unmarked one does not; without them both are one class.
  const auto build = [](bool with_marks, std::vector<uint32_t>* marked,
                        std::vector<uint32_t>* unmarked) {
    MapBuilder b(2, 1);
    for (int i = 0; i < 10; ++i) {
      marked->push_back(b.Add(with_marks ? std::vector<int>{1, 3} : std::vector<int>{1}));
      unmarked->push_back(b.Add({1}));
    }
    return b.Build();
  };
  std::vector<uint32_t> marked, unmarked;
  const map::Map with = build(true, &marked, &unmarked);
  RankerOptions o = Opts(RankingFunction::kRank, 0.5);
  o.first_chance = FirstChance::kNone;
  Ranker r(with, o);
  r.Feedback(Concat({marked, unmarked}), marked);
  EXPECT_DOUBLE_EQ(r.Score(V{marked[0]})[0], 1.0);
  EXPECT_DOUBLE_EQ(r.Score(V{unmarked[0]})[0], 0.0);
  const std::vector<uint32_t> sel = r.Select(Concat({unmarked, marked})).selected;
  EXPECT_EQ(std::set<uint32_t>(sel.begin(), sel.end()),
            std::set<uint32_t>(marked.begin(), marked.end()));

  std::vector<uint32_t> marked2, unmarked2;
  const map::Map without = build(false, &marked2, &unmarked2);
  Ranker r2(without, o);
  EXPECT_EQ(r2.classes().num_classes(), 1u);
  r2.Feedback(Concat({marked2, unmarked2}), marked2);
  EXPECT_DOUBLE_EQ(r2.Score(V{marked2[0]})[0], 0.5);
  EXPECT_DOUBLE_EQ(r2.Score(V{unmarked2[0]})[0], 0.5);
}

// A sortie that starts in daylight and turns to dusk. Classes: Day (Z = {1}), Both (Z = {1, 2})
// and Dusk (Z = {2}), 50 landmarks each, all candidates every iteration, n = 30. Day landmarks are
// seen with probability 1.0 by day and 0.2 at dusk, Both 0.5 throughout, Dusk 0.0 then 1.0.
// Returns the mean |O_k| over the last 10 dusk iterations and the Dusk share of the last S_k.
struct DuskOutcome {
  double mean_observed = 0.0;
  double dusk_share = 0.0;
};

DuskOutcome RunDayToDusk(FirstChance policy) {
  MapBuilder b(2, 0);
  const std::vector<uint32_t> day = b.AddMany(50, {1});
  const std::vector<uint32_t> both = b.AddMany(50, {1, 2});
  const std::vector<uint32_t> dusk = b.AddMany(50, {2});
  const map::Map m = b.Build();
  RankerOptions o = Opts(RankingFunction::kRank, 0.2);
  o.first_chance = policy;
  Ranker r(m, o);
  const std::vector<uint32_t> all = AllIndices(m);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  DuskOutcome out;
  constexpr int kDay = 30, kDusk = 30;
  for (int k = 0; k < kDay + kDusk; ++k) {
    const bool is_dusk = k >= kDay;
    const RankedSelection s = r.Select(all);
    std::vector<uint32_t> observed;
    size_t dusk_selected = 0;
    for (const uint32_t l : s.selected) {
      const uint32_t c = r.classes().ClassOf(l);
      double p = 0.5;
      if (c == r.classes().ClassOf(day[0])) p = is_dusk ? 0.2 : 1.0;
      if (c == r.classes().ClassOf(dusk[0])) {
        p = is_dusk ? 1.0 : 0.0;
        ++dusk_selected;
      }
      if (u(rng) < p) observed.push_back(l);
    }
    r.Feedback(s.selected, observed);
    if (k >= kDay + kDusk - 10) out.mean_observed += static_cast<double>(observed.size()) / 10.0;
    out.dusk_share = static_cast<double>(dusk_selected) / static_cast<double>(s.selected.size());
  }
  return out;
}

TEST(RankingTest, FirstChancePolicyLetsANewClassIn) {
  // The formula as written: Day keeps a positive score at dusk (0.2) and fills the whole quota, so
  // Dusk is never tried: ~0.2 * 30 = 6 observations per iteration.
  const DuskOutcome none = RunDayToDusk(FirstChance::kNone);
  EXPECT_EQ(none.dusk_share, 0.0);
  EXPECT_LT(none.mean_observed, 12.0);
  // The exploration quota samples Dusk within one window (10 iterations), after which it ranks
  // first (1.0): nearly all 30 selected are seen. The 27 score-ranked slots go to Dusk.
  const DuskOutcome quota = RunDayToDusk(FirstChance::kExplorationQuota);
  EXPECT_GT(quota.dusk_share, 0.85);
  EXPECT_GT(quota.mean_observed, 25.0);
  // The optimistic prior gets there too.
  const DuskOutcome prior = RunDayToDusk(FirstChance::kOptimisticPrior);
  EXPECT_GT(prior.dusk_share, 0.85);
  EXPECT_GT(prior.mean_observed, 25.0);
}

TEST(RankingTest, ExplorationQuotaIsSharedByWaterFilling) {
  MapBuilder b(3, 0);
  const std::vector<uint32_t> one = b.AddMany(1, {1});
  const std::vector<uint32_t> ten_a = b.AddMany(10, {2});
  const std::vector<uint32_t> ten_b = b.AddMany(10, {3});
  const map::Map m = b.Build();
  // 21 candidates, n = ceil(0.7 * 21) = 15, quota = floor(0.5 * 15) = 7 = 1 + 3 + 3.
  RankerOptions o = Opts(RankingFunction::kRank, 0.7);
  o.exploration_fraction = 0.5;
  Ranker r(m, o);
  const RankedSelection s = r.Select(AllIndices(m));
  ASSERT_EQ(s.selected.size(), 15u);
  ASSERT_EQ(s.num_exploration, 7u);
  std::map<uint32_t, int> per_class;
  for (size_t i = s.selected.size() - s.num_exploration; i < s.selected.size(); ++i) {
    ++per_class[r.classes().ClassOf(s.selected[i])];
  }
  EXPECT_EQ(per_class[r.classes().ClassOf(one[0])], 1);
  EXPECT_EQ(per_class[r.classes().ClassOf(ten_a[0])], 3);
  EXPECT_EQ(per_class[r.classes().ClassOf(ten_b[0])], 3);
  // No duplicates between the score-ranked part and the exploration part.
  EXPECT_EQ(std::set<uint32_t>(s.selected.begin(), s.selected.end()).size(), 15u);
  // Once every class was selected in the window, nothing is left to explore.
  r.Feedback(AllIndices(m), V{});
  EXPECT_EQ(r.Select(AllIndices(m)).num_exploration, 0u);
}

TEST(RankingTest, TiesAreBrokenByASeededPermutationIndependentOfInputOrder) {
  MapBuilder b(1, 0);
  b.AddMany(100, {1});
  const map::Map m = b.Build();
  std::vector<uint32_t> c = AllIndices(m);
  RankerOptions o = Opts(RankingFunction::kRank, 0.2);
  o.first_chance = FirstChance::kNone;  // every score 0: all ties
  Ranker r(m, o);
  const std::vector<uint32_t> s = r.Select(c).selected;
  ASSERT_EQ(s.size(), 20u);
  // Not the lowest indices (which would favour the oldest session and one end of the route).
  EXPECT_NE(*std::max_element(s.begin(), s.end()), 19u);
  std::reverse(c.begin(), c.end());
  EXPECT_EQ(r.Select(c).selected, s);  // same landmarks in the same order
  std::mt19937 rng(3);
  std::shuffle(c.begin(), c.end(), rng);
  EXPECT_EQ(r.Select(c).selected, s);
  o.seed = 9;
  Ranker other(m, o);
  EXPECT_NE(other.Select(c).selected, s);
}

TEST(RankingTest, FeedbackContractIsChecked) {
  MapBuilder b(2, 0);
  const std::vector<uint32_t> x = b.AddMany(5, {1});
  const map::Map m = b.Build();
  Ranker r(m, Opts(RankingFunction::kRank, 0.2));
  const uint32_t cx = r.classes().ClassOf(x[0]);
  try {
    r.Feedback(V{x[0], x[1]}, V{x[2]});
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("not in S_k"), std::string::npos) << e.what();
  }
  EXPECT_THROW(r.Feedback(V{x[0], x[0]}, V{}), InputError);
  EXPECT_THROW(r.Feedback(V{x[0], x[1]}, V{x[1], x[1]}), InputError);
  EXPECT_THROW(r.Feedback(V{5}, V{}), InputError);
  EXPECT_THROW(r.Select(V{0, 1, 77}), InputError);
  EXPECT_THROW(r.Score(V{77}), InputError);
  // None of the rejected calls changed the state.
  EXPECT_EQ(r.iterations_fed_back(), 0u);
  EXPECT_EQ(r.WindowCounts(cx).selected, 0u);
  r.Feedback(V{x[0], x[1]}, V{x[1]});
  EXPECT_EQ(r.WindowCounts(cx).selected, 2u);
  EXPECT_EQ(r.WindowCounts(cx).observed, 1u);
}

TEST(RankingTest, InvalidOptionsAndEmptyInputs) {
  MapBuilder b(1, 0);
  const map::Map m = b.Build();  // no landmarks at all
  RankerOptions o;
  std::string why;
  o.rank_window = 0;
  EXPECT_FALSE(o.Check(&why));
  EXPECT_NE(why.find("rank_window"), std::string::npos) << why;
  EXPECT_THROW(Ranker(m, o), InputError);
  o = RankerOptions();
  o.exploration_fraction = 1.0;
  EXPECT_FALSE(o.Check(&why));
  o = RankerOptions();
  o.selection.selection_ratio = 0.0;
  EXPECT_FALSE(o.Check(&why));
  EXPECT_THROW(Ranker(std::shared_ptr<const AppearanceClasses>(), RankerOptions()), InputError);
  Ranker r(m, RankerOptions());
  const RankedSelection s = r.Select(V{});
  EXPECT_TRUE(s.selected.empty());
  EXPECT_EQ(s.num_candidates, 0u);
  r.Feedback(V{}, V{});
  EXPECT_EQ(r.iterations_fed_back(), 1u);
}

}  // namespace
}  // namespace perennial::localization
