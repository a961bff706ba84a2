// bench_chaos: SIGKILLs at random instants of `perennial ingest` (the offline localization, the
// session's build and commit, the summarization and the removal's commit into the map store),
// issue 12's fault benchmark. See README.md in this folder.
//
// A reference run ingests the sorties of a simulated scenario in order into an empty map, with a
// landmark budget, and keeps the content of every version the map passes through (the versions a
// session made before its summarization too), and how long each ingest took. Chaos runs do the
// same, but each `perennial ingest` is SIGKILLed at an instant drawn afresh for every attempt,
// uniformly over --span times the uninterrupted ingest's duration (so the kills fall anywhere in
// it, each phase in proportion to its length, and about one attempt in --span finishes), and then
// run again, as an operator or a supervisor would, until it exits 0 (the window widens by a
// quarter with each attempt of a step killed in a row, so a busy machine cannot starve a step).
// After every kill the map is checked:
//  - it opens, passes SQLite's integrity check and the map's invariants (else: corrupt);
//  - its version is one the reference went through and its content (sessions, vertices,
//    landmarks, observations, marks and the version history) is that version's, record by
//    record (else: partial);
// and at the end of each chaos run the map must equal the reference's final map (final_equal).
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "perennial/common/error.h"
#include "perennial/map/map_store.h"

namespace perennial {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point since) { return std::chrono::duration<double>(Clock::now() - since).count(); }

std::string ReadText(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

using Content = map::StoredContent;

// Throws what the store throws for a map that does not open, fails SQLite's integrity check or
// the map's invariants.
Content Read(const fs::path& path) { return map::ReadStoredContent(path); }

struct Ended {
  bool killed = false;
  int status = 0;
  double seconds = 0.0;
};

std::string Describe(int status) {
  if (WIFEXITED(status)) return "exit code " + std::to_string(WEXITSTATUS(status));
  if (WIFSIGNALED(status)) return "signal " + std::to_string(WTERMSIG(status));
  return "status " + std::to_string(status);
}

// Runs `argv` with stdout to `out` and stderr to `err`; SIGKILLs it once `kill_after_s` passed
// (never when unset).
Ended Run(const std::vector<std::string>& argv, const fs::path& out, const fs::path& err,
          std::optional<double> kill_after_s) {
  const auto start = Clock::now();
  const pid_t child = fork();
  if (child < 0) throw Error("fork failed");
  if (child == 0) {
    const int o = open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    const int e = open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (o < 0 || e < 0 || dup2(o, 1) < 0 || dup2(e, 2) < 0) _exit(126);
    std::vector<char*> args;
    for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    execv(args[0], args.data());
    _exit(127);
  }
  Ended ended;
  while (true) {
    const pid_t done = waitpid(child, &ended.status, WNOHANG);
    if (done == child) break;
    if (kill_after_s && Seconds(start) >= *kill_after_s) {
      kill(child, SIGKILL);
      waitpid(child, &ended.status, 0);
      ended.killed = true;
      break;
    }
    std::this_thread::sleep_for(std::chrono::microseconds(500));
  }
  ended.seconds = Seconds(start);
  return ended;
}

// The step `perennial ingest` reported last on stderr (its progress lines, "label: done/total
// ...", of which the first comes when the step begins), as a phase of the ingest; "start" before
// the first. `session_committed`: an earlier run committed this sortie's session, so a "load" is
// the summarization's.
std::string PhaseOf(const std::string& log, bool session_committed) {
  std::string last;
  size_t begin = 0;
  while (begin < log.size()) {
    size_t end = log.find_first_of("\r\n", begin);
    if (end == std::string::npos) end = log.size();
    const std::string line = log.substr(begin, end - begin);
    begin = end + 1;
    const size_t colon = line.find(':');
    if (colon == std::string::npos || colon == 0) continue;
    const std::string label = line.substr(0, colon);
    const auto starts = [&label](const char* prefix) { return label.rfind(prefix, 0) == 0; };
    std::string phase;
    if (starts("load ")) {
      phase = session_committed ? "load for summary" : "load map";
    } else if (starts("features ")) {
      phase = "features";
    } else if (starts("localize ")) {
      phase = "localize";
    } else if (starts("build session")) {
      phase = "build session";
    } else if (starts("adjust session")) {
      phase = "adjust session";
    } else if (starts("commit session")) {
      phase = "commit session";
      session_committed = true;
    } else if (starts("summarize")) {
      phase = "summarize";
    } else if (starts("remove landmarks")) {
      phase = "commit removal";
    } else {
      continue;
    }
    last = phase;
  }
  return last.empty() ? "start (read the sortie)" : last;
}

struct Args {
  fs::path sim;
  fs::path out;
  fs::path bin;
  int kills = 1000;
  double span = 1.25;
  int64_t budget = 12000;
  uint64_t seed = 1;
};

int Main(const Args& a) {
  std::vector<fs::path> sorties;
  for (const auto& e : fs::directory_iterator(a.sim)) {
    const std::string name = e.path().filename().string();
    if (name.rfind("sortie_", 0) == 0 && e.path().extension() == ".mcap") sorties.push_back(e.path());
  }
  std::sort(sorties.begin(), sorties.end());
  if (sorties.empty()) throw InputError(a.sim.string() + " holds no sortie_*.mcap");
  if (!fs::exists(a.bin)) throw NotFoundError(a.bin.string() + " does not exist (build the perennial target)");
  fs::create_directories(a.out);
  const auto ingest = [&](const fs::path& map, const fs::path& sortie, bool budget, bool quiet) {
    std::vector<std::string> argv = {a.bin.string(), "ingest", "--map", map.string(), "--sortie", sortie.string()};
    if (budget) argv.insert(argv.end(), {"--budget", std::to_string(a.budget)});
    if (quiet) argv.push_back("--quiet");
    return argv;
  };
  const auto started = Clock::now();

  // The reference: every version's content, and how long each step took uninterrupted.
  const fs::path ref_dir = a.out / "reference";
  fs::remove_all(ref_dir);
  fs::create_directories(ref_dir);
  const fs::path ref_map = ref_dir / "map.db";
  std::map<map::MapVersion, Content> states;
  std::vector<double> step_seconds;
  std::vector<map::MapVersion> step_end;  // the version after each step
  for (size_t i = 0; i < sorties.size(); ++i) {
    const fs::path before = ref_dir / ("before_" + std::to_string(i) + ".db");
    if (i > 0) fs::copy_file(ref_map, before);
    const Ended e = Run(ingest(ref_map, sorties[i], true, true), ref_dir / "out.json", ref_dir / "err.log", {});
    if (e.killed || !WIFEXITED(e.status) || WEXITSTATUS(e.status) != 0) {
      throw Error("reference ingest of " + sorties[i].string() + " failed (" + Describe(e.status) +
                  "): " + ReadText(ref_dir / "err.log"));
    }
    step_seconds.push_back(e.seconds);
    step_end.push_back(Read(ref_map).version);
    const nlohmann::json report = nlohmann::json::parse(ReadText(ref_dir / "out.json"));
    const auto session_version = report["session_version"].get<map::MapVersion>();
    const Content after = Read(ref_map);
    states[after.version] = after;
    if (session_version != after.version) {
      // The session's own version, before the summarization removed landmarks: the same ingest
      // without a budget on the map as it was.
      const fs::path mid = ref_dir / ("session_" + std::to_string(i) + ".db");
      if (i > 0) fs::copy_file(before, mid);
      const Ended m = Run(ingest(mid, sorties[i], false, true), ref_dir / "mid.json", ref_dir / "mid.log", {});
      if (m.killed || !WIFEXITED(m.status) || WEXITSTATUS(m.status) != 0) {
        throw Error("reference ingest without a budget failed: " + ReadText(ref_dir / "mid.log"));
      }
      const Content session = Read(mid);
      if (session.version != session_version) {
        throw Error("the ingest without a budget made version " + std::to_string(session.version) +
                    ", the one with a budget reported its session at " + std::to_string(session_version));
      }
      states[session.version] = session;
    }
    std::fprintf(stderr, "reference: %s in %.1f s, map version %lld\n", sorties[i].filename().c_str(), e.seconds,
                 static_cast<long long>(after.version));
  }
  const Content final_state = Read(ref_map);
  double reference_seconds = 0.0;
  for (double s : step_seconds) reference_seconds += s;

  // The chaos runs.
  std::mt19937_64 rng(a.seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  nlohmann::json kills = nlohmann::json::array();
  std::map<std::string, int> by_phase;
  std::map<std::string, int> by_outcome;
  int corrupt = 0;
  int partial = 0;
  int runs = 0;
  int runs_equal = 0;
  int attempts_total = 0;
  std::vector<std::string> problems;
  const fs::path run_dir = a.out / "run";
  while (static_cast<int>(kills.size()) < a.kills) {
    fs::remove_all(run_dir);
    fs::create_directories(run_dir);
    const fs::path chaos_map = run_dir / "map.db";
    map::MapVersion step_start = 0;
    for (size_t i = 0; i < sorties.size(); ++i) {
      map::MapVersion attempt_start = step_start;  // the version the next attempt finds
      for (int attempt = 1;; ++attempt) {
        ++attempts_total;
        // The window widens by a quarter with each attempt of the step killed in a row: on a
        // machine busier than during the reference an attempt takes longer, and a fixed window
        // would kill every attempt of a step before it could finish.
        const double kill_after = unit(rng) * a.span * step_seconds[i] * std::pow(1.25, attempt - 1);
        const Ended e = Run(ingest(chaos_map, sorties[i], true, false), run_dir / "out.json",
                            run_dir / "err.log", kill_after);
        if (!e.killed) {
          if (!WIFEXITED(e.status) || WEXITSTATUS(e.status) != 0) {
            throw Error("run " + std::to_string(runs) + ": the ingest of " + sorties[i].filename().string() +
                        " failed (" + Describe(e.status) + ") after " + std::to_string(attempt - 1) +
                        " kills: " + ReadText(run_dir / "err.log"));
          }
          break;
        }
        nlohmann::json k = {{"run", runs},
                            {"step", i},
                            {"attempt", attempt},
                            {"after_s", e.seconds},
                            {"phase", PhaseOf(ReadText(run_dir / "err.log"), attempt_start > step_start)}};
        std::string outcome;
        if (!fs::exists(chaos_map)) {
          // Only the first ingest creates the map (atomically, by a rename).
          if (i == 0) {
            outcome = "no map";
          } else {
            outcome = "partial";
            problems.push_back("run " + std::to_string(runs) + " step " + std::to_string(i) + ": the map file is gone");
          }
        } else {
          try {
            const Content got = Read(chaos_map);
            k["version"] = got.version;
            attempt_start = got.version;
            const auto want = states.find(got.version);
            const std::string difference =
                want == states.end() ? "version " + std::to_string(got.version) + " is none the reference made"
                                     : map::FirstDifference(got, want->second);
            if (!difference.empty()) {
              outcome = "partial";
              problems.push_back("run " + std::to_string(runs) + " step " + std::to_string(i) + ": " + difference);
            } else if (got.version == step_start) {
              outcome = "previous";
            } else if (got.version == step_end[i]) {
              outcome = "next";
            } else if (got.version > step_start && got.version < step_end[i]) {
              outcome = "session committed, not summarized";
            } else {
              outcome = "partial";
              problems.push_back("run " + std::to_string(runs) + " step " + std::to_string(i) + ": version " +
                                 std::to_string(got.version) + " is not one of this step's");
            }
          } catch (const std::exception& ex) {
            outcome = "corrupt";
            problems.push_back("run " + std::to_string(runs) + " step " + std::to_string(i) + ": " + ex.what());
          }
        }
        if (outcome == "corrupt") ++corrupt;
        if (outcome == "partial") ++partial;
        k["outcome"] = outcome;
        ++by_phase[k["phase"].get<std::string>()];
        ++by_outcome[outcome];
        kills.push_back(k);
        if (kills.size() % 25 == 0) {
          std::fprintf(stderr,
                       "kills %zu/%d (run %d, step %zu, %s): corrupt %d, partial %d, runs ended as the reference %d/%d, "
                       "%.0f s\n",
                       kills.size(), a.kills, runs + 1, i, k["phase"].get<std::string>().c_str(), corrupt, partial,
                       runs_equal, runs, Seconds(started));
        }
      }
      step_start = Read(chaos_map).version;
      if (step_start != step_end[i]) {
        throw Error("run " + std::to_string(runs) + ": step " + std::to_string(i) + " ended at version " +
                    std::to_string(step_start) + ", the reference at " + std::to_string(step_end[i]));
      }
    }
    const std::string difference = map::FirstDifference(Read(chaos_map), final_state);
    if (difference.empty()) {
      ++runs_equal;
    } else {
      problems.push_back("run " + std::to_string(runs) + " ended unlike the uninterrupted run: " + difference);
    }
    ++runs;
  }

  nlohmann::json j = {{"kills", kills.size()},
                      {"corrupt", corrupt},
                      {"partial", partial},
                      {"final_equal", runs_equal == runs},
                      {"runs", runs},
                      {"runs_final_equal", runs_equal},
                      {"attempts", attempts_total},
                      {"span", a.span},
                      {"sorties", sorties.size()},
                      {"budget", a.budget},
                      {"reference_seconds", reference_seconds},
                      {"reference_step_seconds", step_seconds},
                      {"reference_versions", states.size()},
                      {"kills_by_phase", by_phase},
                      {"kills_by_outcome", by_outcome},
                      {"problems", problems},
                      {"seconds", Seconds(started)},
                      {"kill_records", kills}};
  std::ofstream(a.out / "chaos.json") << j.dump(1) << "\n";
  nlohmann::json summary = j;
  summary.erase("kill_records");
  std::cout << summary.dump(2) << "\n";
  return corrupt == 0 && partial == 0 && runs_equal == runs ? 0 : 1;
}

}  // namespace
}  // namespace perennial

int main(int argc, char** argv) {
  CLI::App app{"SIGKILLs at random instants of perennial ingest (localization, session commit, summarization, "
               "removal commit): the map must open at a version the uninterrupted run went through, with its "
               "content, and every run must resume to the uninterrupted run's final map. Writes OUT/chaos.json"};
  perennial::Args a;
  app.add_option("--sim", a.sim, "folder of a simulated scenario (perennial simulate --out)")->required();
  app.add_option("--out", a.out, "output folder (chaos.json, the maps)")->required();
  app.add_option("--bin", a.bin, "the perennial executable")->required();
  app.add_option("--kills", a.kills, "SIGKILLs in all (the last run is finished)")->capture_default_str();
  app.add_option("--span", a.span,
                 "an attempt is killed at a uniform instant of this many times the uninterrupted ingest's duration")
      ->capture_default_str();
  app.add_option("--budget", a.budget, "landmark budget of the ingests")->capture_default_str();
  app.add_option("--seed", a.seed, "seed of the kill delays")->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  try {
    if (!(a.span > 1.0)) throw perennial::InputError("--span must be > 1 (else no attempt finishes)");
    if (a.kills < 1) throw perennial::InputError("--kills must be >= 1");
    return perennial::Main(a);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_chaos: error: %s\n", e.what());
    return 2;
  }
}
