// The selection policy Omega: its size rule (ceiling, tolerance, cap), the total order of
// SelectTop, and the r_sel / r_obs metrics with their undefined cases.
#include "perennial/localization/selection.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "perennial/common/error.h"
#include "perennial/localization/sortie_localizer.h"

namespace perennial::localization {
namespace {

SelectionOptions Options(double sr, size_t m = std::numeric_limits<size_t>::max()) {
  SelectionOptions o;
  o.selection_ratio = sr;
  o.max_landmarks = m;
  return o;
}

TEST(SelectionTest, SizeIsTheCeilingCappedByM) {
  EXPECT_EQ(SelectionSize(10, Options(0.2)), 2u);
  EXPECT_EQ(SelectionSize(11, Options(0.2)), 3u);  // 2.2 rounds up
  EXPECT_EQ(SelectionSize(1, Options(0.01)), 1u);  // a candidate always yields a landmark
  EXPECT_EQ(SelectionSize(0, Options(0.2)), 0u);
  EXPECT_EQ(SelectionSize(20000, Options(0.2)), 4000u);
  EXPECT_EQ(SelectionSize(20000, Options(0.3, 1800)), 1800u);  // IROS 2016's m
  EXPECT_EQ(SelectionSize(123, Options(1.0)), 123u);
  EXPECT_EQ(SelectionSize(5, Options(0.5, 1)), 1u);
}

TEST(SelectionTest, BinaryRoundingDoesNotAddALandmark) {
  // 0.07 * 100 is 7.000000000000001 in doubles; a plain ceiling would select 8.
  ASSERT_GT(0.07 * 100.0, 7.0);
  EXPECT_EQ(SelectionSize(100, Options(0.07)), 7u);
  ASSERT_GT(0.55 * 100.0, 55.0);
  EXPECT_EQ(SelectionSize(100, Options(0.55)), 55u);
  // Just below an integer is not rounded up twice.
  ASSERT_LT(0.7 * 90.0, 63.0);
  EXPECT_EQ(SelectionSize(90, Options(0.7)), 63u);
}

TEST(SelectionTest, InvalidOptionsAreNamed) {
  std::string why;
  EXPECT_FALSE(Options(0.0).Check(&why));
  EXPECT_NE(why.find("selection_ratio"), std::string::npos) << why;
  EXPECT_FALSE(Options(1.5).Check(&why));
  EXPECT_FALSE(Options(std::nan("")).Check(&why));
  EXPECT_FALSE(Options(0.2, 0).Check(&why));
  EXPECT_NE(why.find("max_landmarks"), std::string::npos) << why;
  EXPECT_TRUE(Options(1.0, 1).Check(&why));
  EXPECT_THROW(SelectionSize(10, Options(-0.1)), InputError);
}

TEST(SelectionTest, SelectTopOrdersByScoreThenTieThenIndex) {
  std::vector<ScoredCandidate> c = {{0.5, 9, 1}, {0.9, 5, 2}, {0.5, 3, 3},
                                    {0.5, 3, 0}, {0.1, 0, 4}, {0.9, 1, 5}};
  const std::vector<uint32_t> top4 = SelectTop(c, 4);
  EXPECT_EQ(top4, (std::vector<uint32_t>{5, 2, 0, 3}));
  std::vector<ScoredCandidate> again = {{0.5, 9, 1}, {0.9, 5, 2}, {0.5, 3, 3},
                                        {0.5, 3, 0}, {0.1, 0, 4}, {0.9, 1, 5}};
  EXPECT_EQ(SelectTop(again, 100), (std::vector<uint32_t>{5, 2, 0, 3, 1, 4}));
  // Negative scores order below positive ones; -0.0 and 0.0 are one score (the tie decides).
  std::vector<ScoredCandidate> signs = {{-2.0, 0, 0}, {-0.0, 1, 1},   {0.0, 0, 2},
                                        {-1.0, 0, 3}, {1e-300, 0, 4}, {-1e300, 0, 5}};
  EXPECT_EQ(SelectTop(signs, 6), (std::vector<uint32_t>{4, 2, 1, 3, 0, 5}));
  std::vector<ScoredCandidate> none;
  EXPECT_TRUE(SelectTop(none, 3).empty());
}

TEST(SelectionTest, NanScoreIsRejected) {
  std::vector<ScoredCandidate> c = {{0.5, 0, 1}, {std::nan(""), 0, 7}};
  try {
    SelectTop(c, 1);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("7"), std::string::npos) << e.what();
  }
}

TEST(SelectionTest, Ratios) {
  EXPECT_DOUBLE_EQ(*SelectionRatio(2, 10), 0.2);
  EXPECT_FALSE(SelectionRatio(0, 0).has_value());
  EXPECT_DOUBLE_EQ(*ObservationRatio(3, 4), 0.75);
  EXPECT_DOUBLE_EQ(*ObservationRatio(0, 4), 0.0);
  EXPECT_FALSE(ObservationRatio(0, 0).has_value());
  // A selection can observe more than the reference (fewer outliers compete in matching).
  EXPECT_DOUBLE_EQ(*ObservationRatio(5, 4), 1.25);
}

// r_obs of a run against another over the same frames: the mean of the per-frame ratios where
// the reference observed anything (frame 1 counts for neither), not the ratio of the sums.
TEST(SelectionTest, ObservationRatioAgainstAReferenceRunIsTheMeanOverItsFrames) {
  const auto run_of = [](std::vector<size_t> inliers) {
    SortieLocalization run;
    for (size_t n : inliers) {
      SortieIteration it;
      it.result.inliers = n;
      run.iterations.push_back(it);
    }
    return run;
  };
  EXPECT_DOUBLE_EQ(*ObservationRatioAgainst(run_of({5, 2, 30}), run_of({10, 0, 40})), (0.5 + 0.75) / 2.0);
  EXPECT_FALSE(ObservationRatioAgainst(run_of({5, 2}), run_of({0, 0})).has_value());
  EXPECT_FALSE(ObservationRatioAgainst(run_of({}), run_of({})).has_value());
}

}  // namespace
}  // namespace perennial::localization
