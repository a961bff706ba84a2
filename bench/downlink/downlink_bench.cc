// bench_downlink: what one vehicle's downlink carries per second under the encodings that a
// vehicle-side landmark cache allows, measured on the selections of real runs (LocalizeSortie's
// LandmarkSelector, the mesh's, with the same requests), against sending each selection whole as
// the mesh does today. The study before the protocol of issue 11.
//
// Encodings of selection S_k (the vehicle holds a cache of the landmark records it was sent, for
// the sortie; records are id, position, descriptor):
//   whole        the LandmarkSelection message as the mesh sends it (CDR): every record, every time
//   ids          the ids of S_k (8 B each) + the records of S_k the cache lacks
//   delta        ids added to and dropped from S_{k-1} (8 B each) + the records the cache lacks
//   delta_packed as delta, ids as varints of the gaps of the sorted ids, positions as float32
//                (a millimetre at 10 km from the map's origin)
// Each adds a header (the LandmarkSelection's fields other than the sets). A set given as ids
// loses the order of S_k (best first); the vehicle then holds the set, not its ranking.
//
//   bench_downlink --map MAP --sortie FILE [--sortie FILE]... [--ranking frank --sr 0.2]
//                  [--max-landmarks N] [--keypoints N] [--json OUT]
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <unordered_set>
#include <vector>

#include "perennial/features/sortie_features.h"
#include "perennial/io/sortie.h"
#include "perennial/localization/messages.h"
#include "perennial/localization/sortie_localizer.h"
#include "perennial/map/map_store.h"
#include "perennial/msg/messages_localization.h"

namespace perennial {
namespace {

size_t VarintBytes(uint64_t v) {
  size_t n = 1;
  while (v >= 0x80) {
    v >>= 7;
    ++n;
  }
  return n;
}

// Sorted ids as varints of their gaps.
size_t PackedIdBytes(std::vector<int64_t> ids) {
  std::sort(ids.begin(), ids.end());
  size_t bytes = VarintBytes(ids.size());
  int64_t previous = 0;
  for (int64_t id : ids) {
    bytes += VarintBytes(static_cast<uint64_t>(id - previous));
    previous = id;
  }
  return bytes;
}

struct Totals {
  size_t iterations = 0;
  size_t selected = 0;
  size_t new_records = 0;
  size_t added = 0, dropped = 0;
  uint64_t whole = 0, ids = 0, delta = 0, delta_packed = 0;
};

nlohmann::json SortieJson(const std::string& name, const Totals& t, double seconds, size_t localized) {
  const auto rate = [&](uint64_t bytes) { return seconds > 0 ? static_cast<double>(bytes) / seconds : 0.0; };
  const double n = std::max<double>(1.0, static_cast<double>(t.iterations));
  return {{"sortie", name},
          {"iterations", t.iterations},
          {"localized", localized},
          {"seconds", seconds},
          {"selected_per_iteration", static_cast<double>(t.selected) / n},
          {"new_records_per_iteration", static_cast<double>(t.new_records) / n},
          {"added_per_iteration", static_cast<double>(t.added) / n},
          {"dropped_per_iteration", static_cast<double>(t.dropped) / n},
          {"bytes_per_s",
           {{"whole", rate(t.whole)}, {"ids", rate(t.ids)}, {"delta", rate(t.delta)}, {"delta_packed", rate(t.delta_packed)}}},
          {"bytes_per_iteration",
           {{"whole", t.whole / n}, {"ids", t.ids / n}, {"delta", t.delta / n}, {"delta_packed", t.delta_packed / n}}}};
}

int Main(int argc, char** argv) {
  CLI::App app{"The downlink of one vehicle under the encodings a landmark cache allows, on real selections"};
  std::string map_path, ranking = "frank", json_out;
  std::vector<std::string> sorties;
  double sr = 0.2;
  size_t max_landmarks = 0;
  int keypoints = features::ExtractorOptions{}.max_keypoints;
  app.add_option("--map", map_path, "the map")->required();
  app.add_option("--sortie", sorties, "a sortie (repeatable), localized against the map")->required();
  app.add_option("--ranking", ranking, "ranking function")->capture_default_str();
  app.add_option("--sr", sr, "selection ratio")->capture_default_str();
  app.add_option("--max-landmarks", max_landmarks, "m: most landmarks selected (0: no cap)")->capture_default_str();
  app.add_option("--keypoints", keypoints, "keypoints per image, for sorties with images")->capture_default_str();
  app.add_option("--json", json_out, "write the figures as JSON");
  CLI11_PARSE(app, argc, argv);

  const map::Map map = map::MapStore::Open(map_path, map::OpenMode::kReadOnly).Load();
  nlohmann::json rows = nlohmann::json::array();
  Totals all;
  double all_seconds = 0.0;
  std::printf("%-34s %6s %8s %7s %7s %11s %11s %11s %11s\n", "sortie", "iters", "selected", "new/it", "+-/it",
              "whole kB/s", "ids kB/s", "delta kB/s", "packed kB/s");
  for (const std::string& path : sorties) {
    io::Sortie sortie = io::ReadSortie(path, io::ParseFrameSlice("::"));
    features::ExtractorOptions extractor;
    extractor.max_keypoints = keypoints;
    features::ExtractSortieFeatures(&sortie, extractor, false);
    localization::SortieLocalizerOptions options;
    options.selector.ranker.function = localization::ParseRankingFunction(ranking);
    options.selector.ranker.selection.selection_ratio = sr;
    if (max_landmarks > 0) options.selector.ranker.selection.max_landmarks = max_landmarks;

    Totals t;
    std::unordered_set<int64_t> cache;
    std::set<int64_t> previous;
    options.on_selection = [&](const localization::Selection& selection) {
      const msg::LandmarkSelection whole = localization::ToMessage(selection, "car-1", 0);
      const size_t whole_bytes = msg::Encode(whole).size();
      msg::LandmarkSelection empty = whole;
      empty.landmarks = {};
      empty.reference = {};
      empty.exploration_count = 0;
      const size_t header = msg::Encode(empty).size();
      const msg::LandmarkSet& set = whole.landmarks;
      const size_t record = 8 + 3 * 8 + set.descriptor_bytes;        // as the CDR carries it
      const size_t packed_record = 3 * 4 + set.descriptor_bytes;     // id in the packed id list
      std::set<int64_t> current(set.ids.begin(), set.ids.end());
      std::vector<int64_t> fresh, added, dropped;
      for (int64_t id : set.ids) {
        if (cache.insert(id).second) fresh.push_back(id);
      }
      std::set_difference(current.begin(), current.end(), previous.begin(), previous.end(), std::back_inserter(added));
      std::set_difference(previous.begin(), previous.end(), current.begin(), current.end(), std::back_inserter(dropped));
      ++t.iterations;
      t.selected += set.ids.size();
      t.new_records += fresh.size();
      t.added += added.size();
      t.dropped += dropped.size();
      t.whole += whole_bytes;
      t.ids += header + 8 * set.ids.size() + record * fresh.size();
      t.delta += header + 8 * (added.size() + dropped.size()) + record * fresh.size();
      t.delta_packed += header + PackedIdBytes(added) + PackedIdBytes(dropped) + PackedIdBytes(fresh) +
                        packed_record * fresh.size();
      previous = std::move(current);
    };
    const localization::SortieLocalization run = localization::LocalizeSortie(map, sortie, options);
    const double seconds =
        sortie.frames.size() > 1
            ? 1e-9 * static_cast<double>(sortie.frames.back().stamp_ns - sortie.frames.front().stamp_ns) *
                  static_cast<double>(sortie.frames.size()) / static_cast<double>(sortie.frames.size() - 1)
            : 0.0;
    const std::string name = std::filesystem::path(path).stem().string();
    const nlohmann::json row = SortieJson(name, t, seconds, run.localized);
    rows.push_back(row);
    std::printf("%-34s %6zu %8.0f %7.1f %7.1f %11.1f %11.1f %11.1f %11.1f\n", name.c_str(), t.iterations,
                row["selected_per_iteration"].get<double>(), row["new_records_per_iteration"].get<double>(),
                row["added_per_iteration"].get<double>() + row["dropped_per_iteration"].get<double>(),
                row["bytes_per_s"]["whole"].get<double>() / 1e3, row["bytes_per_s"]["ids"].get<double>() / 1e3,
                row["bytes_per_s"]["delta"].get<double>() / 1e3, row["bytes_per_s"]["delta_packed"].get<double>() / 1e3);
    std::fflush(stdout);
    all.iterations += t.iterations;
    all.selected += t.selected;
    all.new_records += t.new_records;
    all.added += t.added;
    all.dropped += t.dropped;
    all.whole += t.whole;
    all.ids += t.ids;
    all.delta += t.delta;
    all.delta_packed += t.delta_packed;
    all_seconds += seconds;
  }
  const nlohmann::json total = SortieJson("all", all, all_seconds, 0);
  std::printf("%-34s %6zu %8.0f %7.1f %7.1f %11.1f %11.1f %11.1f %11.1f\n", "all", all.iterations,
              total["selected_per_iteration"].get<double>(), total["new_records_per_iteration"].get<double>(),
              total["added_per_iteration"].get<double>() + total["dropped_per_iteration"].get<double>(),
              total["bytes_per_s"]["whole"].get<double>() / 1e3, total["bytes_per_s"]["ids"].get<double>() / 1e3,
              total["bytes_per_s"]["delta"].get<double>() / 1e3, total["bytes_per_s"]["delta_packed"].get<double>() / 1e3);
  if (!json_out.empty()) {
    std::ofstream(json_out) << nlohmann::json{{"map", map_path}, {"ranking", ranking}, {"sr", sr},
                                              {"max_landmarks", max_landmarks}, {"sorties", rows}, {"all", total}}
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
