// Nordland railway, the same 26 places in summer and in winter (../shared/data/nordland): how many
// of the summer "landmarks" (the summer frame's keypoints with their descriptors) the winter frame
// of the same place re-observes, the cross-season question of the paper's Parking Lot.
//
// The folder has no calibration and no poses, so no metric map can be triangulated from it; a
// landmark is therefore a summer keypoint, and a re-observation is a winter keypoint matched to it
// (brute-force Hamming with the ratio test, as the map builder matches) that is also consistent
// with the two-view geometry of the place (a fundamental matrix fitted by RANSAC at 2 px: without
// calibration the epipolar constraint is the only geometric check there is). Same-season pairs of
// neighbouring places (summer k vs summer k+1) are the reference of what the matcher keeps when
// appearance does not change.
//
// "With f_rank": a map holding only the summer session has a single appearance class, so
// Omega(f_rank, sr) selects a share sr of the candidates by the fixed tie permutation, unrelated
// to appearance, and re-observes in expectation sr times what all landmarks give; the figure
// printed is that expectation (running the ranker itself needs the metric map this data cannot
// give).
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <opencv2/calib3d.hpp>
#include <random>
#include <string>
#include <vector>

#include "perennial/common/data_dir.h"
#include "perennial/common/error.h"
#include "perennial/common/progress.h"
#include "perennial/features/extractor.h"
#include "perennial/features/matching.h"

namespace {

namespace fs = std::filesystem;
using namespace perennial;

struct PairCount {
  size_t matches = 0;
  size_t verified = 0;
};

PairCount Reobserved(const msg::CameraFeatures& map, const msg::CameraFeatures& query, double ransac_px) {
  PairCount out;
  const std::vector<features::Match> matches =
      features::MatchBruteForce(query.descriptors, map.descriptors, map.descriptor_bytes);
  out.matches = matches.size();
  // Eight points fit a fundamental matrix exactly, so a consensus among barely more than eight
  // says nothing; below twice the minimal sample the matches count as unverified.
  if (matches.size() < 16) return out;
  std::vector<cv::Point2f> a, b;
  for (const features::Match& m : matches) {
    a.emplace_back(map.x[m.train], map.y[m.train]);
    b.emplace_back(query.x[m.query], query.y[m.query]);
  }
  std::vector<uchar> inlier;
  const cv::Mat f = cv::findFundamentalMat(a, b, cv::FM_RANSAC, ransac_px, 0.999, inlier);
  if (f.empty()) return out;
  out.verified = static_cast<size_t>(std::count(inlier.begin(), inlier.end(), uchar{1}));
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Nordland summer/winter re-observation of summer landmarks"};
  int keypoints = 500;
  double ransac_px = 2.0;
  double sr = 0.2;
  app.add_option("--keypoints", keypoints, "keypoints per image")->capture_default_str();
  app.add_option("--ransac-px", ransac_px, "epipolar RANSAC threshold (px)")->capture_default_str();
  app.add_option("--sr", sr, "selection ratio for the Omega(f_rank, sr) figure")->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  try {
    const auto dir = FindData("nordland");
    if (!dir) throw InputError("the shared data folder " + (DataDir() / "nordland").string() + " is absent");
    std::vector<fs::path> places;
    for (const auto& e : fs::directory_iterator(*dir / "summer")) places.push_back(e.path().filename());
    std::sort(places.begin(), places.end());
    features::ExtractorOptions options;
    options.max_keypoints = keypoints;
    features::FeatureExtractor extractor(options);
    std::vector<msg::CameraFeatures> summer, winter;
    Progress progress("nordland features", places.size(), true);
    for (const fs::path& p : places) {
      if (!fs::exists(*dir / "winter" / p)) throw InputError("winter/" + p.string() + " is missing");
      summer.push_back(extractor.Extract(features::ReadImageFile(*dir / "summer" / p)));
      winter.push_back(extractor.Extract(features::ReadImageFile(*dir / "winter" / p)));
      progress.Advance();
    }
    progress.Finish();
    nlohmann::json rows = nlohmann::json::array();
    size_t landmarks = 0, winter_matches = 0, winter_verified = 0, summer_verified = 0, summer_pairs = 0;
    for (size_t i = 0; i < places.size(); ++i) {
      const PairCount w = Reobserved(summer[i], winter[i], ransac_px);
      landmarks += summer[i].count();
      winter_matches += w.matches;
      winter_verified += w.verified;
      nlohmann::json row = {{"place", places[i].stem().string()}, {"summer_landmarks", summer[i].count()},
                            {"winter_keypoints", winter[i].count()}, {"winter_matches", w.matches},
                            {"winter_reobserved", w.verified}};
      if (i + 1 < places.size()) {
        const PairCount s = Reobserved(summer[i], summer[i + 1], ransac_px);
        summer_verified += s.verified;
        ++summer_pairs;
        row["next_summer_reobserved"] = s.verified;
      }
      rows.push_back(row);
    }
    const double all = static_cast<double>(winter_verified) / static_cast<double>(landmarks);
    nlohmann::json doc = {
        {"places", places.size()},
        {"keypoints_per_image", keypoints},
        {"summer_landmarks", landmarks},
        {"winter_matches", winter_matches},
        {"winter_reobserved", winter_verified},
        {"winter_reobserved_fraction", all},
        {"summer_next_place_reobserved_fraction",
         summer_pairs ? static_cast<double>(summer_verified) / static_cast<double>(landmarks) : 0.0},
        {"frank_sr", sr},
        {"frank_one_session_expected_reobserved", all * sr * static_cast<double>(landmarks)},
        {"rows", rows}};
    std::printf("%s\n", doc.dump(1).c_str());
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_nordland: error: %s\n", e.what());
    return 1;
  }
}
