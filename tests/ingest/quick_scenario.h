#pragma once
// What the ingest tests share: the quick scenario's sorties and the figures of an ingest report.
#include <algorithm>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <vector>

#include "perennial/testing/command.h"
#include "perennial/testing/data.h"

namespace perennial::testing {

// `perennial simulate --scenario quick --seed 1` into `out`; throws when it fails (so that a
// suite's set-up fails with it).
inline void SimulateQuick(const std::filesystem::path& out) {
  const CommandResult sim = RunCommand(ShellQuote(PerennialBin().string()) +
                                       " simulate --scenario quick --seed 1 --quiet --out " + ShellQuote(out.string()));
  if (sim.exit_code != 0) throw std::runtime_error("perennial simulate failed: " + sim.err);
}

// The sorties of a simulated scenario in time order (their names start with their index).
inline std::vector<std::filesystem::path> SortiesInTimeOrder(const std::filesystem::path& dir) {
  std::vector<std::filesystem::path> sorties;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    if (e.path().extension() == ".mcap") sorties.push_back(e.path());
  }
  std::sort(sorties.begin(), sorties.end());
  return sorties;
}

// The first five of them, midday through the first night (18:30): the sorties whose ingest the
// tests check figure by figure. The sixth, a second night, is for localizing against their map.
inline std::vector<std::filesystem::path> SortiesThroughTheFirstNight(const std::filesystem::path& dir) {
  std::vector<std::filesystem::path> sorties = SortiesInTimeOrder(dir);
  if (sorties.size() < 5) throw std::runtime_error("the quick scenario has fewer than five sorties in " + dir.string());
  sorties.resize(5);
  return sorties;
}

// An ingest report without what differs from run to run (times), by where it ran (the map) or by
// how (whether `perennial ingest` resumed an earlier run: the mesh's ingest resumes by its own
// commit ids and does not report it).
inline nlohmann::json ReportFigures(nlohmann::json report) {
  report.erase("map");
  report.erase("seconds");
  report.erase("resumed");
  if (!report.at("summarization").is_null()) {
    for (const char* key : {"seconds", "build_seconds", "solve_seconds"}) report["summarization"].erase(key);
  }
  return report;
}

}  // namespace perennial::testing
