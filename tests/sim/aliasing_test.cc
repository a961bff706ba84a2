// The simulator's repeated structure (AliasingOptions), asserted on the world itself and, against
// real images, on what the matcher meets: the share of true matches between consecutive frames
// that the ratio test refuses because a second keypoint is nearly as close. Real figure: KITTI 07
// through our own front-end, measured here (the shared data; skipped without it, failing in CI).
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <filesystem>
#include <iterator>
#include <map>
#include <utility>

#include "perennial/features/matching.h"
#include "perennial/io/recording.h"
#include "perennial/msg/messages_sim.h"
#include "perennial/sim/simulator.h"
#include "perennial/sim/world.h"
#include "perennial/testing/data.h"
#include "real_pairs.h"

namespace perennial::sim {
namespace {

namespace fs = std::filesystem;

int Bits(const Descriptor& a, const Descriptor& b) {
  int n = 0;
  for (int i = 0; i < kDescriptorBytes; ++i) n += std::popcount(static_cast<unsigned>(a[i] ^ b[i]));
  return n;
}

Scenario WithAliasing(double share) {
  Scenario scenario = LoadScenario("quick");
  scenario.world.aliasing.share = share;
  return scenario;
}

// The options change descriptors only: the geometry and every descriptor not aliased are those
// of the world without aliasing.
TEST(Aliasing, ChangesOnlyTheDescriptorsOfTheMembersItAliases) {
  const World plain = GenerateWorld(WithAliasing(0.0), 1);
  const World aliased = GenerateWorld(WithAliasing(0.5), 1);
  ASSERT_EQ(plain.landmarks.size(), aliased.landmarks.size());
  size_t members = 0, taken = 0;
  for (size_t id = 0; id < plain.landmarks.size(); ++id) {
    const Landmark& a = plain.landmarks[id];
    const Landmark& b = aliased.landmarks[id];
    ASSERT_EQ(a.position, b.position) << id;
    ASSERT_EQ(a.alias_group, b.alias_group) << id;
    EXPECT_FALSE(a.aliased());
    if (b.alias_group >= 0) ++members;
    if (b.aliased()) {
      ++taken;
      EXPECT_GE(b.alias_group, 0);
    } else {
      EXPECT_EQ(plain.descriptors[id], aliased.descriptors[id]) << id;
    }
  }
  // Every repetitive kind has members in the quick world; half of them take a prototype, within
  // 5 binomial sigmas.
  ASSERT_GT(members, 500u);
  const double sigma = std::sqrt(0.25 * static_cast<double>(members));
  EXPECT_NEAR(static_cast<double>(taken), 0.5 * static_cast<double>(members), 5.0 * sigma);
}

// Two members of one group on one prototype differ by at most 2 x instance_bits (exactly that
// when their own bits do not overlap); members of different prototypes or groups by about half
// the bits, as unrelated descriptors do (256 +- 11.3: beyond 200 is 5 sigmas).
TEST(Aliasing, SiblingsDifferByTheirOwnBitsAndStrangersByHalfTheBits) {
  const Scenario scenario = WithAliasing(1.0);
  const int own = scenario.world.aliasing.instance_bits;
  const World world = GenerateWorld(scenario, 2);
  std::map<std::pair<std::int32_t, std::int32_t>, std::vector<size_t>> siblings;  // (group, prototype)
  for (size_t id = 0; id < world.landmarks.size(); ++id) {
    const Landmark& l = world.landmarks[id];
    if (l.alias_group >= 0) {
      ASSERT_TRUE(l.aliased()) << "share 1 aliases every member";
      siblings[{l.alias_group, l.prototype}].push_back(id);
    }
  }
  ASSERT_GE(siblings.size(), 10u);
  size_t sibling_pairs = 0, exact = 0;
  for (const auto& [key, ids] : siblings) {
    for (size_t i = 0; i + 1 < ids.size() && i < 20; ++i) {
      const int d = Bits(world.descriptors[ids[i]], world.descriptors[ids[i + 1]]);
      EXPECT_LE(d, 2 * own);
      exact += d == 2 * own;
      ++sibling_pairs;
    }
  }
  EXPECT_GT(sibling_pairs, 100u);
  // 8 own bits of 512 each overlap with probability ~1 - (1 - 8/512)^8 = 12 %: most pairs are exact.
  EXPECT_GT(exact, sibling_pairs / 2);
  // Strangers: consecutive keys are another prototype of the group or another group.
  for (auto it = siblings.begin(); std::next(it) != siblings.end(); ++it) {
    EXPECT_GT(Bits(world.descriptors[it->second.front()], world.descriptors[std::next(it)->second.front()]), 200);
  }
}

struct Measured {
  features::RatioTestAmbiguity ambiguity;
  int pairs = 0;
};

// Consecutive frames of every camera of a simulated sortie; a match is true when both keypoints
// are of one landmark.
Measured SimulatedAmbiguity(const fs::path& sortie) {
  io::McapReader reader = io::McapReader::Open(sortie);
  const auto frames = io::ReadTopic<msg::FeatureFrame>(reader, io::topics::kFeatures);
  const auto truth = io::ReadTopic<msg::FeatureAssociations>(reader, io::topics::kGroundTruthAssociations);
  Measured m;
  for (size_t f = 0; f + 1 < frames.size(); f += 2) {
    for (size_t c = 0; c < frames[f].cameras.size(); ++c) {
      const msg::CameraFeatures& a = frames[f].cameras[c];
      const msg::CameraFeatures& b = frames[f + 1].cameras.at(c);
      const auto& ids_a = truth.at(f).cameras.at(c).landmark_ids;
      const auto& ids_b = truth.at(f + 1).cameras.at(c).landmark_ids;
      m.ambiguity += features::MeasureRatioTestAmbiguity(
          a.descriptors, b.descriptors, a.descriptor_bytes,
          [&](std::uint32_t q, std::uint32_t t) { return ids_a.at(q) >= 0 && ids_a.at(q) == ids_b.at(t); });
      ++m.pairs;
    }
  }
  return m;
}

Measured KittiAmbiguity(const fs::path& dir, int keypoints) {
  features::ExtractorOptions options;
  options.max_keypoints = keypoints;
  features::FeatureExtractor extractor(options);
  Measured m;
  for (int i = 0; i + 1 < 160; i += 5) {
    const features::testing::ImagePair pair = features::testing::KittiPair(dir, i, i + 1);
    const msg::CameraFeatures a = extractor.Extract(pair.a);
    const msg::CameraFeatures b = extractor.Extract(pair.b);
    // True: within 2 px of the epipolar line of the true relative pose (bench_features_choice).
    m.ambiguity += features::MeasureRatioTestAmbiguity(
        a.descriptors, b.descriptors, a.descriptor_bytes, [&](std::uint32_t q, std::uint32_t t) {
          return features::testing::EpipolarErrorPx(pair, {a.x[q], a.y[q]}, {b.x[t], b.y[t]}) <= 2.0;
        });
    ++m.pairs;
  }
  return m;
}

double StandardError(const features::RatioTestAmbiguity& a) {
  const double p = a.share(), n = static_cast<double>(a.true_matches);
  return std::sqrt(std::max(p * (1.0 - p), 1e-4) / std::max(n, 1.0));
}

// The simulated ambiguity of the City's midday sortie at the default aliasing lies within the
// range KITTI 07 spans over the keypoint budgets we support (500-2000 a camera), widened by three
// standard errors of each side (binomial; the matches of one image pair are not independent, so
// this understates the real spread, which makes the check stricter, not looser). Without
// aliasing the simulated share is ~0 and this fails.
TEST(Aliasing, TheSimulatedRatioTestAmbiguityIsInTheRangeMeasuredOnKitti07) {
  PERENNIAL_REQUIRE_DATA(kitti_dir, "kitti07");
  double low = 1.0, high = 0.0, widest_error = 0.0;
  for (int keypoints : {500, 2000}) {
    const Measured kitti = KittiAmbiguity(kitti_dir, keypoints);
    ASSERT_GT(kitti.ambiguity.true_matches, 1000u);
    std::cerr << "KITTI 07, " << keypoints << " keypoints: " << kitti.ambiguity.ambiguous << " of "
              << kitti.ambiguity.true_matches << " true matches ambiguous (" << 100.0 * kitti.ambiguity.share()
              << " %)\n";
    low = std::min(low, kitti.ambiguity.share());
    high = std::max(high, kitti.ambiguity.share());
    widest_error = std::max(widest_error, StandardError(kitti.ambiguity));
  }
  // The City, the world of the paper's evaluation, which the default is calibrated on.
  Scenario scenario = LoadScenario("city");
  scenario.traversals.resize(1);  // midday
  const fs::path dir = testing::TempDir("sim_aliasing");
  SimulateOptions options;
  options.show_progress = false;
  options.sync_files = false;
  const SimulationSummary summary = Simulate(scenario, 1, dir, options);
  const Measured sim = SimulatedAmbiguity(dir / summary.sorties.at(0).file);
  ASSERT_GT(sim.ambiguity.true_matches, 1000u);
  std::cerr << "simulated (City, midday): " << sim.ambiguity.ambiguous << " of " << sim.ambiguity.true_matches
            << " true matches ambiguous (" << 100.0 * sim.ambiguity.share() << " %)\n";
  const double margin = 3.0 * (widest_error + StandardError(sim.ambiguity));
  EXPECT_GE(sim.ambiguity.share(), low - margin);
  EXPECT_LE(sim.ambiguity.share(), high + margin);
  if (!::testing::Test::HasFailure()) fs::remove_all(dir);
}

}  // namespace
}  // namespace perennial::sim
