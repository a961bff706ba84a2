#pragma once
// A launch file's mesh for a test, as a user starts it: `perennial launch FILE --map MAP --tag TAG
// [--set ...] --run-dir DIR`, ready once `perennial status --wait` sees every service, stopped with
// SIGINT when the test ends (its stderr printed if the test failed, a clean exit expected).
// launch's output is collected only while the test waits on it: a test's commands must be bounded
// by their own --wait/--timeout, and the services log a few lines per sortie (well under a pipe).
#include <gtest/gtest.h>
#include <signal.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "perennial/testing/child_process.h"
#include "perennial/testing/command.h"
#include "perennial/testing/data.h"

namespace perennial::testing {

// `perennial simulate --scenario quick --seed 1` into `out`: its sorties, in time order.
inline std::vector<std::filesystem::path> SimulateQuick(const std::filesystem::path& out) {
  CommandJson(RunCommand(ShellQuote(PerennialBin().string()) + " simulate --scenario quick --seed 1 --quiet --out " +
                         ShellQuote(out.string())),
              "simulate");
  std::vector<std::filesystem::path> sorties;
  for (const auto& e : std::filesystem::directory_iterator(out)) {
    if (e.path().extension() == ".mcap") sorties.push_back(e.path());
  }
  std::sort(sorties.begin(), sorties.end());
  return sorties;
}

// The launch events (one JSON object per line of launch's stdout) of kind `event`.
inline std::vector<nlohmann::json> LaunchEvents(const std::string& out, const std::string& event) {
  std::vector<nlohmann::json> events;
  std::istringstream lines(out);
  for (std::string line; std::getline(lines, line);) {
    if (line.empty()) continue;
    nlohmann::json j = nlohmann::json::parse(line);
    if (j.at("event") == event) events.push_back(std::move(j));
  }
  return events;
}

// The pid of the newest instance launch started under `name` (-1: none yet).
inline int LaunchedPid(const std::string& out, const std::string& name) {
  int pid = -1;
  for (const nlohmann::json& e : LaunchEvents(out, "started")) {
    if (e.at("name") == name) pid = e.at("pid").get<int>();
  }
  return pid;
}

class LaunchedMesh {
 public:
  LaunchedMesh(const std::filesystem::path& launch_file, const std::filesystem::path& map, const std::string& tag,
               const std::filesystem::path& dir, const std::vector<std::string>& sets = {})
      : launch_(Argv(launch_file, map, tag, dir, sets)) {
    const std::string bin = ShellQuote(PerennialBin().string());
    ready_ = RunCommand(bin + " status --wait 60 --launch " + ShellQuote(launch_file.string()) + " --tag " + tag);
  }
  ~LaunchedMesh() {
    launch_.Signal(SIGINT);
    const auto code = launch_.WaitExit(std::chrono::seconds(30));
    if (::testing::Test::HasFailure()) std::fprintf(stderr, "---- launch\n%s\n", launch_.err().c_str());
    EXPECT_EQ(code, 0) << "launch did not stop cleanly";
  }
  LaunchedMesh(const LaunchedMesh&) = delete;
  LaunchedMesh& operator=(const LaunchedMesh&) = delete;

  // `perennial status --wait` when the mesh came up: exit code 0 once every service reported.
  const CommandResult& ready() const { return ready_; }
  // The launch process: its events (out(): "started" names each service's pid) and its pipes,
  // which a test reads while it waits on something else (WaitFor).
  ChildProcess& process() { return launch_; }

 private:
  static std::vector<std::string> Argv(const std::filesystem::path& launch_file, const std::filesystem::path& map,
                                       const std::string& tag, const std::filesystem::path& dir,
                                       const std::vector<std::string>& sets) {
    std::vector<std::string> argv = {PerennialBin().string(), "launch", launch_file.string(), "--map", map.string(),
                                     "--tag", tag, "--run-dir", (dir / "run").string()};
    for (const std::string& s : sets) argv.insert(argv.end(), {"--set", s});
    return argv;
  }

  ChildProcess launch_;
  CommandResult ready_;
};

}  // namespace perennial::testing
