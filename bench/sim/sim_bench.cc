// bench_sim [--out DIR] [--keep] [SCENARIO...]: generates each scenario (default: city and
// parking-lot) with seed 1 on one thread and prints generation time, output size, landmark
// counts and the process's peak resident memory (VmHWM, cumulative over the scenarios of one run:
// run one scenario per process for its own peak), then the appearance statistics of each sortie
// read back from its ground-truth associations. Results also go to DIR/bench_sim.json.
#include <chrono>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <string>
#include <unordered_set>
#include <vector>

#include <nlohmann/json.hpp>

#include "perennial/io/recording.h"
#include "perennial/msg/messages_sim.h"
#include "perennial/sim/simulator.h"

namespace {

namespace fs = std::filesystem;
using perennial::sim::SimulationSummary;

long PeakRssKib() {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("VmHWM:", 0) == 0) return std::stol(line.substr(6));
  }
  return -1;
}

double CpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

std::vector<std::unordered_set<int64_t>> ObservedSets(const fs::path& dir, const SimulationSummary& s,
                                                      std::vector<uint64_t>* keypoints) {
  std::vector<std::unordered_set<int64_t>> sets;
  for (const auto& sortie : s.sorties) {
    perennial::io::McapReader reader = perennial::io::McapReader::Open(dir / sortie.file);
    std::unordered_set<int64_t> ids;
    uint64_t n = 0;
    for (const auto& a : perennial::io::ReadTopic<perennial::msg::FeatureAssociations>(
             reader, perennial::io::topics::kGroundTruthAssociations)) {
      for (const auto& c : a.cameras) {
        n += c.count();
        for (int64_t id : c.landmark_ids) {
          if (id >= 0) ids.insert(id);
        }
      }
    }
    keypoints->push_back(n);
    sets.push_back(std::move(ids));
  }
  return sets;
}

}  // namespace

int main(int argc, char** argv) {
  fs::path out = fs::temp_directory_path() / "perennial_bench_sim";
  bool keep = false;
  std::vector<std::string> scenarios;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--out") == 0 && i + 1 < argc) {
      out = argv[++i];
    } else if (std::strcmp(argv[i], "--keep") == 0) {
      keep = true;
    } else {
      scenarios.emplace_back(argv[i]);
    }
  }
  if (scenarios.empty()) scenarios = {"city", "parking-lot"};
  nlohmann::json results = nlohmann::json::array();
  std::printf("%-12s %9s %9s %8s %9s %10s %10s %10s %9s\n", "scenario", "wall_s", "cpu_s", "sorties",
              "frames", "landmarks", "observed", "size_MiB", "VmHWM_MiB");
  for (const std::string& name : scenarios) {
    const fs::path dir = out / name;
    fs::remove_all(dir);
    perennial::sim::SimulateOptions options;
    options.show_progress = false;
    options.sync_files = false;
    const perennial::sim::Scenario scenario = perennial::sim::LoadScenario(name);
    const auto t0 = std::chrono::steady_clock::now();
    const double c0 = CpuSeconds();
    const SimulationSummary s = perennial::sim::Simulate(scenario, 1, dir, options);
    const double cpu = CpuSeconds() - c0;
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const long peak_kib = PeakRssKib();
    uint64_t frames = 0;
    for (const auto& sortie : s.sorties) frames += sortie.frame_count;
    std::printf("%-12s %9.1f %9.1f %8zu %9llu %10llu %10llu %10.1f %9.1f\n", name.c_str(), wall, cpu,
                s.sorties.size(), static_cast<unsigned long long>(frames),
                static_cast<unsigned long long>(s.landmark_count),
                static_cast<unsigned long long>(s.observed_landmarks), s.bytes / 1048576.0, peak_kib / 1024.0);
    std::fflush(stdout);

    std::vector<uint64_t> keypoints;
    const auto sets = ObservedSets(dir, s, &keypoints);
    std::printf("  %-3s %-16s %-9s %8s %8s %10s %12s %12s\n", "#", "date time", "weather", "daylight",
                "foliage", "lm_kp/frm", "clutter/frm", "shared_w_0");
    nlohmann::json sorties = nlohmann::json::array();
    for (size_t i = 0; i < s.sorties.size(); ++i) {
      const auto& so = s.sorties[i];
      // Share of sortie i's landmarks that sortie 0 also observed.
      size_t shared = 0;
      for (int64_t id : sets[i]) shared += sets[0].contains(id) ? 1 : 0;
      const double shared_fraction = sets[i].empty() ? 0.0 : static_cast<double>(shared) / sets[i].size();
      const double lm_per_frame = static_cast<double>(so.landmark_keypoints) / so.frame_count;
      const double clutter_per_frame = static_cast<double>(so.keypoints - so.landmark_keypoints) / so.frame_count;
      std::printf("  %-3zu %-16s %-9s %8.2f %8.2f %10.1f %12.1f %12.3f\n", i, (so.date + " " + so.time).c_str(),
                  std::string(perennial::sim::WeatherName(so.condition.weather)).c_str(), so.condition.daylight,
                  so.condition.foliage, lm_per_frame, clutter_per_frame, shared_fraction);
      sorties.push_back({{"file", so.file}, {"daylight", so.condition.daylight}, {"foliage", so.condition.foliage},
                         {"snow_cover", so.condition.snow_cover}, {"landmark_keypoints_per_frame", lm_per_frame},
                         {"clutter_keypoints_per_frame", clutter_per_frame},
                         {"observed_landmarks", so.observed_landmarks},
                         {"landmarks_shared_with_first", shared_fraction}, {"parked_cars", so.parked_cars}});
    }
    nlohmann::json by_kind;
    for (int k = 0; k < perennial::sim::kNumLandmarkKinds; ++k) {
      by_kind[std::string(perennial::sim::LandmarkKindName(static_cast<perennial::sim::LandmarkKind>(k)))] =
          s.landmarks_by_kind[k];
    }
    results.push_back({{"scenario", name}, {"wall_s", wall}, {"cpu_s", cpu}, {"frames", frames},
                       {"landmarks", s.landmark_count}, {"landmarks_by_kind", by_kind},
                       {"observed_landmarks", s.observed_landmarks}, {"bytes", s.bytes},
                       {"route_length_m", s.route_length_m}, {"vm_hwm_kib", peak_kib}, {"sorties", sorties}});
    std::printf("  landmarks by kind: %s\n", by_kind.dump().c_str());
    if (!keep) {
      for (const auto& so : s.sorties) fs::remove(dir / so.file);
    }
  }
  fs::create_directories(out);
  std::ofstream(out / "bench_sim.json") << results.dump(2) << "\n";
  std::printf("results: %s\n", (out / "bench_sim.json").c_str());
  return 0;
}
