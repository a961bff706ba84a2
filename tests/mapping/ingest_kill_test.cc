// Crash safety of the map update: `perennial ingest` SIGKILLed while it writes its session leaves
// a map that opens, passes its invariants and is at the version before or, if the commit record
// made it to disk, the one after; never anything in between.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <string>
#include <thread>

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
  const map::MapVersion before = map::MapStore::Open(map, map::OpenMode::kReadOnly).version();
  const fs::path wal = fs::path(map.string() + "-wal");
  const auto wal_size = [&] { return fs::exists(wal) ? fs::file_size(wal) : 0; };
  const uintmax_t wal_at_start = wal_size();

  // The night sortie is a rich session: the longest write. The child is killed as soon as the
  // write-ahead log grows, i.e. while the session's pages are being written.
  const std::string night = SortieStartingWith(dir / "sim", "sortie_04").string();
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    execl(bin.c_str(), bin.c_str(), "ingest", "--quiet", "--map", map.c_str(), "--sortie", night.c_str(),
          static_cast<char*>(nullptr));
    _exit(127);
  }
  bool killed = false;
  int status = 0;
  for (;;) {
    if (waitpid(child, &status, WNOHANG) == child) break;  // finished before any write was seen
    if (wal_size() > wal_at_start) {
      kill(child, SIGKILL);
      waitpid(child, &status, 0);
      killed = true;
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(1));  // polling a file, not timing the kill
  }
  EXPECT_TRUE(killed) << "the ingest finished before its write could be observed";

  const map::MapStore store = map::MapStore::Open(map, map::OpenMode::kReadOnly);
  store.CheckIntegrity();
  const map::MapVersion after = store.version();
  EXPECT_TRUE(after == before || after == before + 1) << before << " -> " << after;
  const map::Map loaded = store.Load();  // runs CheckInvariants
  EXPECT_FALSE(loaded.landmarks().empty());
  // A later ingest of the same sortie works on whatever survived.
  const auto again = RunCommand(ShellQuote(bin) + " ingest --quiet --map " + ShellQuote(map.string()) +
                                " --sortie " + ShellQuote(night));
  EXPECT_EQ(again.exit_code, 0) << again.err;
}

}  // namespace
}  // namespace perennial::mapping
