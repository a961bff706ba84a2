// Crash safety of the map update: `perennial ingest` SIGKILLed while it writes its session leaves
// a map that opens, passes its invariants and is at the version before or, if the commit record
// made it to disk, the one after; never anything in between. "Before" and "after" are checked on
// the content, not only on the version: at the version before, the sessions, vertices, landmarks,
// observations and marks are exactly the previous map's; at the version after, exactly those of
// an uninterrupted ingest of the same sortie into a copy of the previous map (the ingest is
// deterministic). A session written in two transactions, killed between them, is caught here.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <functional>
#include <fstream>
#include <iostream>
#include <iterator>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "perennial/map/invariants.h"
#include "perennial/map/map_store.h"
#include "perennial/testing/command.h"
#include "perennial/testing/data.h"

namespace perennial::mapping {
namespace {

namespace fs = std::filesystem;
using testing::RunCommand;
using testing::ShellQuote;

fs::path SortieStartingWith(const fs::path& dir, const std::string& prefix) {
  for (const auto& e : fs::directory_iterator(dir)) {
    if (e.path().filename().string().rfind(prefix, 0) == 0) return e.path();
  }
  return {};
}

// Starts `perennial ingest --quiet --stop-after-commit --map MAP --sortie SORTIE` with its output
// sent to `log`. The ingest stops itself (SIGSTOP) once its commits are made, before it closes the
// map, so a kill is never too late: a loaded machine could otherwise let it commit, checkpoint its
// log and exit between two of the test's polls.
pid_t StartIngest(const std::string& bin, const fs::path& map, const fs::path& sortie,
                  const fs::path& log) {
  const pid_t child = fork();
  if (child == 0) {
    const int fd = open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (fd < 0 || dup2(fd, 1) < 0 || dup2(fd, 2) < 0) _exit(126);
    execl(bin.c_str(), bin.c_str(), "ingest", "--quiet", "--stop-after-commit", "--map", map.c_str(),
          "--sortie", sortie.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  return child;
}

// How a child ended, for messages.
std::string Ended(int status) {
  if (WIFEXITED(status)) return "exit code " + std::to_string(WEXITSTATUS(status));
  if (WIFSIGNALED(status)) return "signal " + std::to_string(WTERMSIG(status));
  return "status " + std::to_string(status);
}

std::string ReadText(const fs::path& p) {
  std::ifstream in(p);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

using Content = map::StoredContent;

Content Read(const fs::path& path) { return map::ReadStoredContent(path); }

// Every table of `got` equals `want`'s, record by record; `what` names the expectation.
void ExpectSameContent(const Content& got, const Content& want, const std::string& what) {
  const std::string difference = map::FirstDifference(got, want);
  EXPECT_TRUE(difference.empty()) << what << ": " << difference;
}

uint32_t BigEndian32(const unsigned char* p) {
  return (uint32_t{p[0]} << 24) | (uint32_t{p[1]} << 16) | (uint32_t{p[2]} << 8) | uint32_t{p[3]};
}

// Whether the write-ahead log `wal` (fresh: the map's last writer removed the previous one) holds
// a whole commit frame, i.e. a transaction is committed. `*scanned` is the offset of the first
// frame not yet seen whole, kept between calls. An SQLite WAL is a 32-byte header (page size at
// offset 8) and frames of a 24-byte header and a page; a frame header holds, at offset 4, the size
// of the database after the commit for a commit frame and 0 for the others.
bool WalHasCommit(const fs::path& wal, uint64_t* scanned) {
  std::ifstream in(wal, std::ios::binary);
  if (!in) return false;
  unsigned char header[32];
  if (!in.read(reinterpret_cast<char*>(header), sizeof(header))) return false;
  const uint64_t page = BigEndian32(header + 8);
  if (page < 512) return false;
  std::error_code ec;
  const uint64_t size = fs::file_size(wal, ec);
  if (ec) return false;
  if (*scanned < 32) *scanned = 32;
  while (*scanned + 24 + page <= size) {
    unsigned char frame[24];
    in.seekg(static_cast<std::streamoff>(*scanned));
    if (!in.read(reinterpret_cast<char*>(frame), sizeof(frame))) return false;
    if (BigEndian32(frame + 4) != 0) return true;
    *scanned += 24 + page;
  }
  return false;
}

// An ingest into its own copy of the previous map, SIGKILLed at the first poll at which `due`
// says so, or where it stopped itself after its commits when no poll saw `due` before.
struct KilledIngest {
  std::string name;
  fs::path map;
  std::function<bool()> due;
  pid_t pid = -1;
  bool running = true;
  bool killed = false;
  bool stopped_after_commit = false;  // killed where it stopped itself, not at a poll
  bool due_when_stopped = false;      // `due` held then
  int status = 0;
};

TEST(IngestKill, AKilledIngestLeavesThePreviousOrTheNextVersionIntact) {
  const fs::path dir = testing::TempDir("mapping_ingest_kill");
  const std::string bin = testing::PerennialBin().string();
  ASSERT_EQ(RunCommand(ShellQuote(bin) + " simulate --scenario quick --seed 1 --quiet --out " +
                       ShellQuote((dir / "sim").string()))
                .exit_code,
            0);
  const fs::path map = dir / "map.db";
  const auto first = RunCommand(ShellQuote(bin) + " ingest --quiet --map " + ShellQuote(map.string()) + " --sortie " +
                                ShellQuote(SortieStartingWith(dir / "sim", "sortie_00").string()));
  ASSERT_EQ(first.exit_code, 0) << first.err;
  // Copies of the previous map (the ingest closed it: its log was checkpointed into the file and
  // removed): one that an uninterrupted ingest turns into the next version, one per kill.
  const auto wal_of = [](const fs::path& m) { return fs::path(m.string() + "-wal"); };
  const auto wal_size = [](const fs::path& wal) {
    std::error_code ec;
    const uintmax_t n = fs::file_size(wal, ec);
    return ec ? uintmax_t{0} : n;
  };
  ASSERT_EQ(wal_size(wal_of(map)), 0u);
  const fs::path reference_map = dir / "reference.db";
  const fs::path committed_map = dir / "committed.db";
  fs::copy_file(map, reference_map);
  fs::copy_file(map, committed_map);
  const Content previous = Read(reference_map);
  ASSERT_FALSE(previous.data.landmarks.empty());

  // The night sortie is a rich session: the longest write. Three ingests of it run side by side,
  // each on its own copy: the uninterrupted one, and two that are killed:
  //  - "writing": as soon as its write-ahead log grows, i.e. while the session's pages are being
  //    written (usually before its commit record: the previous version);
  //  - "committed": as soon as its log holds a whole commit frame. A session committed in one
  //    transaction is then whole (the next version); one committed in parts is caught between them.
  const fs::path night = SortieStartingWith(dir / "sim", "sortie_04");
  const pid_t reference = StartIngest(bin, reference_map, night, dir / "reference.log");
  // The uninterrupted ingest stops too: it is resumed until it exits (below).
  ASSERT_GE(reference, 0);
  uint64_t scanned = 0;
  std::vector<KilledIngest> runs;
  runs.push_back({"writing", map, [&] { return wal_size(wal_of(map)) > 0; }});
  runs.push_back(
      {"committed", committed_map, [&] { return WalHasCommit(wal_of(committed_map), &scanned); }});
  for (KilledIngest& run : runs) {
    run.pid = StartIngest(bin, run.map, night, dir / (run.name + ".log"));
    ASSERT_GE(run.pid, 0);
  }
  const auto kill_run = [](KilledIngest& run) {
    kill(run.pid, SIGKILL);
    waitpid(run.pid, &run.status, 0);
    run.running = false;
    run.killed = true;
  };
  for (size_t running = runs.size(); running > 0;) {
    for (KilledIngest& run : runs) {
      if (!run.running) continue;
      const pid_t changed = waitpid(run.pid, &run.status, WNOHANG | WUNTRACED);
      if (changed == run.pid && WIFSTOPPED(run.status)) {  // after its commits, before closing
        run.stopped_after_commit = true;
        run.due_when_stopped = run.due();
        kill_run(run);
        --running;
      } else if (changed == run.pid) {  // it ended without reaching its commits
        run.running = false;
        --running;
      } else if (run.due()) {
        kill_run(run);
        --running;
      }
    }
    std::this_thread::sleep_for(std::chrono::microseconds(200));  // polling files, not timing kills
  }
  int reference_status = 0;
  ASSERT_EQ(waitpid(reference, &reference_status, WUNTRACED), reference);
  if (WIFSTOPPED(reference_status)) {
    kill(reference, SIGCONT);
    ASSERT_EQ(waitpid(reference, &reference_status, 0), reference);
  }
  ASSERT_TRUE(WIFEXITED(reference_status) && WEXITSTATUS(reference_status) == 0)
      << "the uninterrupted ingest failed (" << Ended(reference_status)
      << "): " << ReadText(dir / "reference.log");
  const Content next = Read(reference_map);
  ASSERT_EQ(next.version, previous.version + 1);
  ASSERT_GT(next.data.vertices.size(), previous.data.vertices.size());

  for (const KilledIngest& run : runs) {
    SCOPED_TRACE("the ingest killed " + run.name);
    ASSERT_TRUE(run.killed) << "the ingest ended (" << Ended(run.status)
                            << ") before its commits: " << ReadText(dir / (run.name + ".log"));
    // Stopped after its commits with the map open, its log holds them (WalHasCommit's reading of
    // the log is checked here: a "committed" kill that never saw a commit frame would be vacuous).
    if (run.stopped_after_commit) {
      EXPECT_TRUE(run.due_when_stopped);
    }
    const Content after = Read(run.map);  // SQLite's integrity check and the map's invariants
    ASSERT_TRUE(after.version == previous.version || after.version == next.version)
        << previous.version << " -> " << after.version;
    std::cerr << "ingest killed " << run.name
              << (run.stopped_after_commit ? " (where it stopped after its commits)" : " (at a poll)")
              << ": the map is at version " << after.version
              << " (" << (after.version == previous.version ? "previous" : "next") << "), "
              << after.data.sessions.size() << " sessions, " << after.data.vertices.size()
              << " vertices, " << after.data.landmarks.size() << " landmarks\n";
    if (after.version == previous.version) {
      ExpectSameContent(after, previous,
                        "the killed ingest left the previous version " +
                            std::to_string(previous.version) + ", so its previous content");
    } else {
      ExpectSameContent(after, next,
                        "the killed ingest left the next version " + std::to_string(next.version) +
                            ", so the content of an uninterrupted ingest");
    }
  }
  // A later ingest of the same sortie works on whatever survived; on the previous version it makes
  // what the uninterrupted ingest made.
  const bool was_previous = Read(map).version == previous.version;
  const std::string again_command = ShellQuote(bin) + " ingest --quiet --map " +
                                    ShellQuote(map.string()) + " --sortie " +
                                    ShellQuote(night.string());
  const auto again = RunCommand(again_command);
  EXPECT_EQ(again.exit_code, 0) << again.err;
  // Either way the map ends as the uninterrupted ingest left it: on the previous version the
  // session is made again, on the next one the ingest finds it committed under the sortie's id
  // and adds nothing (a sortie is ingested once, however often the command runs).
  ExpectSameContent(Read(map), next,
                    was_previous ? "the ingest repeated on the previous version"
                                 : "the ingest repeated on the next version");
  if (again.exit_code == 0) {
    EXPECT_EQ(testing::CommandJson(again, "ingest again")["resumed"]["session"].get<bool>(), !was_previous)
        << "the repeated ingest says whether it found its session committed: " << again.out;
  }
  if (!::testing::Test::HasFailure()) fs::remove_all(dir);
}

}  // namespace
}  // namespace perennial::mapping
