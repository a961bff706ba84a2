// bench_downlink: one vehicle's downlink under the landmark cache and its byte budget
// (localization/downlink.h), measured on real runs: each sortie localized against the map with
// LocalizeSortie (the mesh's LandmarkSelector, DownlinkEncoder, DownlinkReceiver and PoseTracker,
// stepped in one process with the same requests and messages), once per budget.
//
// For every budget it reports the payload the downlink carried (msg::Encode of each
// LandmarkSelection as the selector sends it: the cache update) per second of the sortie's own
// clock, what the budget deferred, and what the localization made of it: frames localized, RMS
// against ground truth, and against the run without a budget (the first budget, 0): the frames
// that run localizes and this one does not, and the RMS ratio over the frames both localize.
// The naive figure is the selection sent whole (every record of S_k, CDR: 8-byte id, 3 doubles,
// the descriptor, every iteration), as the mesh did before the cache.
//
// With --warm one vehicle drives the sorties in order and keeps its cache between them (the
// mesh's pose solver and selector do); without it every sortie starts from an empty cache.
//
//   bench_downlink --map MAP --sortie FILE [--sortie FILE]... [--budgets 0,10000,25000,...]
//                  [--warm] [--frames SLICE] [--ranking frank --sr 0.2] [--max-landmarks N] [--keypoints N] [--json OUT]
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "perennial/features/sortie_features.h"
#include "perennial/io/sortie.h"
#include "perennial/localization/messages.h"
#include "perennial/localization/sortie_localizer.h"
#include "perennial/map/map_store.h"
#include "perennial/msg/messages_localization.h"

namespace perennial {
namespace {

struct Run {
  size_t iterations = 0, localized = 0, selected = 0, records = 0, deferred = 0;
  uint64_t payload = 0, naive = 0, max_payload = 0;
  double seconds = 0.0, sum_sq = 0.0;
  size_t gt_n = 0;
  // (sortie, frame) -> error against ground truth, for the frames localized with ground truth.
  std::map<std::pair<size_t, size_t>, double> errors;
};

double Rate(uint64_t bytes, double seconds) { return seconds > 0 ? static_cast<double>(bytes) / seconds : 0.0; }

int Main(int argc, char** argv) {
  CLI::App app{"One vehicle's downlink under the landmark cache and a byte budget, on real runs"};
  std::string map_path, ranking = "frank", json_out, frames = "::";
  std::vector<std::string> sorties;
  std::vector<double> budgets = {0, 10'000, 25'000, 50'000, 100'000, 200'000};
  double sr = 0.2;
  size_t max_landmarks = 0;
  int keypoints = features::ExtractorOptions{}.max_keypoints;
  app.add_option("--map", map_path, "the map")->required();
  app.add_option("--sortie", sorties, "a sortie (repeatable), localized against the map")->required();
  app.add_option("--budgets", budgets, "downlink budgets in bytes/s; 0 (none) first, the reference")
      ->delimiter(',')
      ->capture_default_str();
  app.add_option("--frames", frames, "START:END[:STEP] slice of every sortie's frames")->capture_default_str();
  app.add_option("--ranking", ranking, "ranking function")->capture_default_str();
  app.add_option("--sr", sr, "selection ratio")->capture_default_str();
  app.add_option("--max-landmarks", max_landmarks, "m: most landmarks selected (0: no cap)")->capture_default_str();
  app.add_option("--keypoints", keypoints, "keypoints per image, for sorties with images")->capture_default_str();
  bool warm = false;
  size_t cache_capacity = localization::DownlinkOptions{}.cache_capacity;
  app.add_option("--cache-capacity", cache_capacity, "records the vehicle's cache holds at most")->capture_default_str();
  app.add_flag("--warm", warm,
               "one vehicle drives the sorties in order and keeps its cache (as the mesh's pose solver does); "
               "without it each sortie starts with an empty cache");
  app.add_option("--json", json_out, "write the figures as JSON");
  CLI11_PARSE(app, argc, argv);
  if (budgets.empty() || budgets.front() != 0.0) {
    std::fprintf(stderr, "bench_downlink: --budgets must start with 0, the run without a budget\n");
    return 2;
  }

  const map::Map map = map::MapStore::Open(map_path, map::OpenMode::kReadOnly).Load();
  std::vector<io::Sortie> loaded;
  for (const std::string& path : sorties) {
    io::Sortie sortie = io::ReadSortie(path, io::ParseFrameSlice(frames));
    features::ExtractorOptions extractor;
    extractor.max_keypoints = keypoints;
    features::ExtractSortieFeatures(&sortie, extractor, false);
    loaded.push_back(std::move(sortie));
  }

  std::vector<Run> runs;
  std::printf("%10s %6s %8s %9s %9s %7s %8s %8s %9s %8s %8s %8s\n", "budget B/s", "iters", "selected", "naive kB/s",
              "sent kB/s", "max kB", "rec/it", "defer/it", "localized", "lost", "rms m", "rms/ref");
  for (const double budget : budgets) {
    Run r;
    localization::SortieLocalizerOptions options;
    options.selector.ranker.function = localization::ParseRankingFunction(ranking);
    options.selector.ranker.selection.selection_ratio = sr;
    if (max_landmarks > 0) options.selector.ranker.selection.max_landmarks = max_landmarks;
    options.downlink_budget = static_cast<uint32_t>(budget);
    options.selector.downlink.cache_capacity = cache_capacity;
    localization::VehicleAcrossSorties vehicle(map, options);
    for (size_t s = 0; s < loaded.size(); ++s) {
      const io::Sortie& sortie = loaded[s];
      std::fprintf(stderr, "bench_downlink: budget %.0f B/s: sortie %zu/%zu\n", budget, s + 1, loaded.size());
      options.on_selection = [&](const localization::SelectionRequest&, const localization::Selection& selection) {
        const msg::LandmarkSelection m = localization::ToMessage(selection, "car-1", 0);
        const size_t payload = msg::Encode(m).size();
        msg::LandmarkSelection header = m;
        header.evicted = header.removed = header.added = {};
        header.records = {};
        header.reference = {};
        const size_t naive = msg::Encode(header).size() +
                             selection.landmarks.size() * (8 + 3 * 8 + selection.landmarks.descriptor_bytes);
        r.payload += payload;
        r.naive += naive;
        r.max_payload = std::max<uint64_t>(r.max_payload, payload);
        r.selected += selection.landmarks.size();
        r.records += selection.update.records.size();
        r.deferred += selection.update.deferred;
      };
      const localization::SortieLocalization run =
          warm ? localization::LocalizeSortie(vehicle, sortie, options) : localization::LocalizeSortie(map, sortie, options);
      r.iterations += run.iterations.size();
      r.localized += run.localized;
      for (const localization::SortieIteration& it : run.iterations) {
        if (!it.result.localized || !it.ground_truth) continue;
        const double e = (it.result.map_from_body.translation - it.ground_truth->translation).norm();
        r.errors[{s, it.frame_index}] = e;
        r.sum_sq += e * e;
        ++r.gt_n;
      }
      if (sortie.frames.size() > 1) {
        r.seconds += 1e-9 * static_cast<double>(sortie.frames.back().stamp_ns - sortie.frames.front().stamp_ns) *
                     static_cast<double>(sortie.frames.size()) / static_cast<double>(sortie.frames.size() - 1);
      }
    }
    runs.push_back(std::move(r));
    const Run& cur = runs.back();
    const Run& ref = runs.front();
    size_t lost = 0;
    double both_sq = 0.0, both_ref_sq = 0.0;
    std::string lost_frames;
    for (const auto& [key, e] : ref.errors) {
      const auto it = cur.errors.find(key);
      if (it == cur.errors.end()) {
        ++lost;
        if (lost <= 12) lost_frames += " " + std::to_string(key.first) + ":" + std::to_string(key.second);
        continue;
      }
      both_sq += it->second * it->second;
      both_ref_sq += e * e;
    }
    const double rms = cur.gt_n ? std::sqrt(cur.sum_sq / static_cast<double>(cur.gt_n)) : NAN;
    const double ratio = both_ref_sq > 0 ? std::sqrt(both_sq / both_ref_sq) : NAN;
    const double n = std::max<double>(1.0, static_cast<double>(cur.iterations));
    std::printf("%10.0f %6zu %8.0f %9.1f %9.1f %7.1f %8.1f %8.1f %9zu %8zu %8.4f %8.3f\n", budget, cur.iterations,
                cur.selected / n, Rate(cur.naive, cur.seconds) / 1e3, Rate(cur.payload, cur.seconds) / 1e3,
                cur.max_payload / 1e3, cur.records / n, cur.deferred / n, cur.localized, lost, rms, ratio);
    if (lost > 0) std::printf("%10s lost (sortie:frame):%s%s\n", "", lost_frames.c_str(), lost > 12 ? " ..." : "");
    std::fflush(stdout);
  }
  if (!json_out.empty()) {
    nlohmann::json rows = nlohmann::json::array();
    for (size_t b = 0; b < runs.size(); ++b) {
      const Run& cur = runs[b];
      size_t lost = 0;
      double both_sq = 0.0, both_ref_sq = 0.0;
      for (const auto& [key, e] : runs.front().errors) {
        const auto it = cur.errors.find(key);
        if (it == cur.errors.end()) {
          ++lost;
          continue;
        }
        both_sq += it->second * it->second;
        both_ref_sq += e * e;
      }
      const double n = std::max<double>(1.0, static_cast<double>(cur.iterations));
      rows.push_back({{"budget_bytes_per_s", budgets[b]},
                      {"iterations", cur.iterations},
                      {"seconds", cur.seconds},
                      {"selected_per_iteration", cur.selected / n},
                      {"naive_bytes_per_s", Rate(cur.naive, cur.seconds)},
                      {"sent_bytes_per_s", Rate(cur.payload, cur.seconds)},
                      {"max_payload_bytes", cur.max_payload},
                      {"records_per_iteration", cur.records / n},
                      {"deferred_per_iteration", cur.deferred / n},
                      {"localized", cur.localized},
                      {"localized_share", cur.localized / n},
                      {"lost_against_reference", lost},
                      {"rms_gt_m", cur.gt_n ? std::sqrt(cur.sum_sq / static_cast<double>(cur.gt_n)) : -1.0},
                      {"rms_ratio_on_common_frames", both_ref_sq > 0 ? std::sqrt(both_sq / both_ref_sq) : -1.0}});
    }
    std::ofstream(json_out) << nlohmann::json{{"map", map_path}, {"sorties", sorties}, {"warm", warm}, {"cache_capacity", cache_capacity}, {"ranking", ranking},
                                              {"sr", sr}, {"max_landmarks", max_landmarks}, {"runs", rows}}
                                   .dump(2)
                            << "\n";
  }
  return 0;
}

}  // namespace
}  // namespace perennial

int main(int argc, char** argv) {
  try {
    return perennial::Main(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_downlink: error: %s\n", e.what());
    return 1;
  }
}
