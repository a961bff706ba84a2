// Descriptor aliasing, measured the way the matcher meets it (features::MeasureRatioTestAmbiguity):
// of the keypoints of one image whose nearest descriptor in the next image is their true
// counterpart, the share that the ratio test refuses because a second keypoint of that image is
// nearly as close. Real data: consecutive KITTI 07 frames (a match is true when it lies within
// --threshold-px of the epipolar line of the true relative pose) at several keypoint budgets, and
// EuRoC V1_01 stereo pairs. A simulated sortie (--sortie, `perennial simulate` output): consecutive
// frames of each camera, a match true when both keypoints are of the same landmark
// (/ground_truth/associations). The simulator's aliasing is set so that the two agree
// (libs/sim/scenarios/README.md).
//
//   bench_features_aliasing [--data DIR] [--sortie FILE.mcap]... [--step 5] [--json FILE]
#include <CLI/CLI.hpp>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>

#include "perennial/common/data_dir.h"
#include "perennial/io/recording.h"
#include "perennial/msg/messages_sim.h"
#include "real_pairs.h"

namespace pf = perennial::features;
namespace pft = perennial::features::testing;
namespace pm = perennial::msg;

namespace {

struct Row {
  std::string data;
  std::string setting;
  int pairs = 0;
  pf::RatioTestAmbiguity ambiguity;
};

nlohmann::json ToJson(const Row& r) {
  return {{"data", r.data},
          {"setting", r.setting},
          {"pairs", r.pairs},
          {"true_matches", r.ambiguity.true_matches},
          {"ambiguous", r.ambiguity.ambiguous},
          {"ambiguous_share", r.ambiguity.share()}};
}

Row RealPairs(const std::string& name, const std::vector<pft::ImagePair>& pairs, int keypoints, double threshold) {
  pf::ExtractorOptions options;
  options.max_keypoints = keypoints;
  pf::FeatureExtractor extractor(options);
  Row row{name, std::to_string(keypoints) + " keypoints"};
  for (const pft::ImagePair& pair : pairs) {
    const pm::CameraFeatures a = extractor.Extract(pair.a);
    const pm::CameraFeatures b = extractor.Extract(pair.b);
    row.ambiguity += pf::MeasureRatioTestAmbiguity(
        a.descriptors, b.descriptors, a.descriptor_bytes, [&](std::uint32_t q, std::uint32_t t) {
          return pft::EpipolarErrorPx(pair, {a.x[q], a.y[q]}, {b.x[t], b.y[t]}) <= threshold;
        });
    ++row.pairs;
    std::fprintf(stderr, "\r%s %d keypoints: %d of %zu pairs", name.c_str(), keypoints, row.pairs, pairs.size());
  }
  std::fprintf(stderr, "\n");
  return row;
}

Row SimulatedSortie(const std::string& path, int step) {
  perennial::io::McapReader reader = perennial::io::McapReader::Open(path);
  const auto frames = perennial::io::ReadTopic<pm::FeatureFrame>(reader, perennial::io::topics::kFeatures);
  const auto truth =
      perennial::io::ReadTopic<pm::FeatureAssociations>(reader, perennial::io::topics::kGroundTruthAssociations);
  if (frames.size() != truth.size()) {
    throw perennial::InputError(path + ": " + std::to_string(frames.size()) + " feature frames but " +
                                std::to_string(truth.size()) + " association frames");
  }
  Row row{std::filesystem::path(path).filename().string(), "simulated"};
  for (size_t f = 0; f + 1 < frames.size(); f += static_cast<size_t>(step)) {
    for (size_t c = 0; c < frames[f].cameras.size() && c < frames[f + 1].cameras.size(); ++c) {
      const pm::CameraFeatures& a = frames[f].cameras[c];
      const pm::CameraFeatures& b = frames[f + 1].cameras[c];
      const std::vector<std::int64_t>& ids_a = truth[f].cameras.at(c).landmark_ids;
      const std::vector<std::int64_t>& ids_b = truth[f + 1].cameras.at(c).landmark_ids;
      row.ambiguity += pf::MeasureRatioTestAmbiguity(
          a.descriptors, b.descriptors, a.descriptor_bytes,
          [&](std::uint32_t q, std::uint32_t t) { return ids_a.at(q) >= 0 && ids_a.at(q) == ids_b.at(t); });
      ++row.pairs;
    }
  }
  return row;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app("descriptor aliasing: the share of true matches the ratio test refuses");
  std::string data = perennial::DataDir().string();
  std::vector<std::string> sorties;
  std::vector<int> budgets = {500, 1000, 2000};
  double threshold = 2.0;
  int step = 5;
  std::string json_path;
  app.add_option("--data", data, "shared data folder");
  app.add_option("--sortie", sorties, "simulated sortie (MCAP) to measure as well");
  app.add_option("--keypoints", budgets, "keypoint budgets for KITTI 07");
  app.add_option("--threshold-px", threshold, "epipolar threshold of a true real match (pixels)");
  app.add_option("--step", step, "frame step between measured pairs")->check(CLI::PositiveNumber);
  app.add_option("--json", json_path, "write the rows as JSON");
  CLI11_PARSE(app, argc, argv);
  try {
    std::vector<Row> rows;
    if (std::filesystem::exists(data + "/kitti07")) {
      std::vector<pft::ImagePair> kitti;
      for (int i = 0; i + 1 < 160; i += step) kitti.push_back(pft::KittiPair(data + "/kitti07", i, i + 1));
      for (int budget : budgets) rows.push_back(RealPairs("kitti07", kitti, budget, threshold));
      std::vector<pft::ImagePair> euroc;
      for (int i = 0; i < 95; i += step) euroc.push_back(pft::EurocStereoPair(data + "/euroc_v101", i));
      rows.push_back(RealPairs("euroc stereo", euroc, 500, threshold));
    } else {
      std::fprintf(stderr, "no real data at %s: only the simulated sorties are measured\n", data.c_str());
    }
    for (const std::string& s : sorties) rows.push_back(SimulatedSortie(s, step));
    std::printf("ratio test 0.8, max distance 25 %% of the bits; true real match: within %.1f px of the epipolar line\n",
                threshold);
    std::printf("%-28s %-16s %6s %12s %10s %8s\n", "data", "setting", "pairs", "true matches", "ambiguous", "share");
    nlohmann::json out = nlohmann::json::array();
    for (const Row& r : rows) {
      std::printf("%-28s %-16s %6d %12zu %10zu %7.1f%%\n", r.data.c_str(), r.setting.c_str(), r.pairs,
                  r.ambiguity.true_matches, r.ambiguity.ambiguous, 100.0 * r.ambiguity.share());
      out.push_back(ToJson(r));
    }
    if (!json_path.empty()) std::ofstream(json_path) << out.dump(2) << "\n";
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_features_aliasing: %s\n", e.what());
    return 1;
  }
  return 0;
}
