// Services killed with SIGKILL in the middle of a real-time run of `perennial launch`: launch
// restarts them, and the vehicle loses at most a bounded number of frames.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "perennial/dds/domain.h"
#include "perennial/dds/topic.h"
#include "perennial/dds/topics.h"
#include "perennial/testing/child_process.h"
#include "perennial/testing/command.h"
#include "perennial/testing/data.h"
#include "launched_mesh.h"

namespace perennial {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using testing::ChildProcess;
using testing::RunCommand;
using testing::ShellQuote;

using testing::LaunchEvents;
using testing::LaunchedPid;

class LaunchRestart : public ::testing::Test {
 protected:
  void SetUp() override {
    tag_ = "restart-" + std::to_string(::getpid());
    dir_ = testing::TempDir("mesh_launch_restart");
    const std::string bin = ShellQuote(testing::PerennialBin().string());
    const auto sim = RunCommand(bin + " simulate --scenario quick --seed 1 --quiet --out " + ShellQuote((dir_ / "sim").string()));
    ASSERT_EQ(sim.exit_code, 0) << sim.err;
    for (const auto& e : fs::directory_iterator(dir_ / "sim")) {
      const std::string f = e.path().filename().string();
      if (f.rfind("sortie_00", 0) == 0) day_ = e.path();
      if (f.rfind("sortie_01", 0) == 0) afternoon_ = e.path();
    }
    const auto build = RunCommand(bin + " map build --sortie " + ShellQuote(day_.string()) +
                                  " --poses ground-truth --frames ::2 --quiet --out " + ShellQuote((dir_ / "map.db").string()));
    ASSERT_EQ(build.exit_code, 0) << build.err;
    std::ofstream(dir_ / "mesh.yaml") << "dds: {profile: loopback}\n"
                                         "restart: {initial_backoff_s: " << kBackoffS << ", max_backoff_s: 2, reset_after_s: 30}\n"
                                         "services:\n"
                                         "  - name: map-store\n"
                                         "    options: {map: " << (dir_ / "map.db").string() << "}\n"
                                         "  - name: landmark-selector\n"
                                         "    options: {ranking: frank, sr: 0.2}\n"
                                         "  - name: odometry-car-1\n"
                                         "    service: odometry\n"
                                         "    options: {vehicle: car-1}\n"
                                         "  - name: pose-solver-car-1\n"
                                         "    service: pose-solver\n"
                                         "    options: {vehicle: car-1}\n";
  }
  void TearDown() override { fs::remove_all(dir_); }

  static constexpr double kBackoffS = 0.5;
  std::string tag_;
  fs::path dir_, day_, afternoon_;
};

// The map store and then the selector are killed while the vehicle drives the afternoon sortie in
// real time (12.5 Hz). The map store is not on the vehicle's path (the selector holds a replica),
// so its death costs no frame. The selector is: from its death until its successor holds the map
// and answers, the pose solver gets no selection. It waits selection_timeout_ms (1 s) for the
// first answer, while the frames behind it queue up (the oldest beyond max_queued_frames are
// dropped: lost), then solves on the landmarks its cache holds and waits only degraded_timeout_ms
// for the next answers: the vehicle keeps localizing on its cache until the new selector answers.
TEST_F(LaunchRestart, KilledServicesAreRestartedAndTheVehicleLocalizesAgainWithinABoundOfFrames) {
  const std::string bin = testing::PerennialBin().string();
  ChildProcess launch({bin, "launch", (dir_ / "mesh.yaml").string(), "--tag", tag_, "--run-dir", (dir_ / "run").string()});
  struct StopLaunch {
    ChildProcess& launch;
    ~StopLaunch() {
      launch.Signal(SIGINT);
      launch.WaitExit(std::chrono::seconds(30));
    }
  } stop{launch};
  const auto status = RunCommand(ShellQuote(bin) + " status --wait 60 --launch " + ShellQuote((dir_ / "mesh.yaml").string()) +
                                 " --tag " + tag_);
  ASSERT_EQ(status.exit_code, 0) << status.err << launch.err();

  // The test watches the vehicle's pose estimates to kill at chosen frames of the run.
  dds::DomainOptions options;
  options.tag = tag_;
  const dds::Domain domain(options);
  const dds::Participant participant(domain);
  const dds::Topic<msg::PoseEstimate> topic(participant, dds::topics::kPoseEstimate);
  dds::Reader<msg::PoseEstimate> poses(participant, topic, dds::VehiclePartition("car-1"));
  uint64_t last_frame = 0;
  // Launch's output is read while the test waits (its events name the pids; a full pipe would
  // stall it): the wait for poses is a bounded wait on launch's pipes, 50 ms at a time.
  const auto wait_for_frame = [&](uint64_t frame) {
    const auto deadline = Clock::now() + std::chrono::seconds(60);
    while (last_frame < frame && Clock::now() < deadline) {
      for (const msg::PoseEstimate& p : poses.Take()) last_frame = std::max(last_frame, p.frame_index);
      launch.WaitFor([] { return false; }, std::chrono::milliseconds(50));
    }
    return last_frame >= frame;
  };

  const fs::path result = dir_ / "play.json";
  ChildProcess play({bin, "play", "--sortie", afternoon_.string(), "--vehicle", "car-1", "--rate", "1", "--quiet",
                     "--wait", "60", "--tag", tag_, "--out", result.string()});
  ASSERT_TRUE(wait_for_frame(40)) << play.err();
  const int store = LaunchedPid(launch.out(), "map-store");
  ASSERT_GT(store, 0) << launch.out();
  ASSERT_EQ(::kill(store, SIGKILL), 0);
  const uint64_t store_killed_at = last_frame;
  ASSERT_TRUE(wait_for_frame(90)) << play.err();
  const int selector = LaunchedPid(launch.out(), "landmark-selector");
  ASSERT_GT(selector, 0) << launch.out();
  ASSERT_EQ(::kill(selector, SIGKILL), 0);
  const uint64_t selector_killed_at = last_frame;
  const auto deadline = Clock::now() + std::chrono::seconds(120);
  while (play.WaitExit(std::chrono::milliseconds(50)) == std::nullopt && Clock::now() < deadline) {
    launch.WaitFor([] { return false; }, std::chrono::milliseconds(50));
  }
  ASSERT_EQ(play.WaitExit(std::chrono::milliseconds(0)), 0) << play.err();

  // launch saw both deaths by SIGKILL and started each service again.
  ASSERT_TRUE(launch.WaitFor([&] { return LaunchedPid(launch.out(), "landmark-selector") != selector; }, std::chrono::seconds(10)));
  int killed = 0;
  for (const nlohmann::json& e : LaunchEvents(launch.out(), "exited")) {
    if (e.value("signal", 0) == SIGKILL) ++killed;
  }
  EXPECT_EQ(killed, 2) << launch.out();
  EXPECT_NE(LaunchedPid(launch.out(), "map-store"), store);

  // The services' logs (through launch) say why, when this test fails.
  struct PrintLogs {
    ChildProcess& launch;
    ~PrintLogs() {
      if (::testing::Test::HasFailure()) std::fprintf(stderr, "---- launch\n%s\n", launch.err().c_str());
    }
  } logs{launch};
  const nlohmann::json doc = nlohmann::json::parse(std::ifstream(result));
  // Per frame of the sortie; a frame without an estimate (the pose solver skips frames that queued
  // up while it waited for a selection) is a frame lost.
  std::vector<bool> localized(doc.at("iterations").get<size_t>(), false);
  for (const nlohmann::json& r : doc.at("records")) localized.at(r.at("frame").get<size_t>()) = r.at("localized").get<bool>();
  ASSERT_GT(localized.size(), selector_killed_at + 1);
  // The lost frames: none before the selector's death (the map store's cost none), then one gap.
  size_t first_lost = localized.size(), lost = 0, back_at = localized.size();
  for (size_t k = 0; k < localized.size(); ++k) {
    if (localized[k]) {
      if (first_lost < localized.size() && back_at == localized.size()) back_at = k;
      continue;
    }
    ++lost;
    if (first_lost == localized.size()) first_lost = k;
  }
  std::printf("map store killed at frame %llu, selector at frame %llu; frames lost: %zu, from %zu, localized again at %zu\n",
              static_cast<unsigned long long>(store_killed_at), static_cast<unsigned long long>(selector_killed_at), lost,
              first_lost, back_at);
  EXPECT_GE(first_lost, selector_killed_at) << "a frame was lost before the selector died";
  // The bound: the frames that arrive during the first wait for an answer (1 s, 12.5 frames)
  // are all the vehicle can lose, the rest is solved on its cache. Without the cache it stayed
  // lost until the new selector answered: launch's back-off (0.5 s), the new selector's start,
  // discovery, the map snapshot and the classes (18 frames measured, of a bound of 31).
  const size_t bound = static_cast<size_t>(std::ceil(12.5 * 1.0));
  EXPECT_LE(back_at - first_lost, bound) << "the vehicle stayed lost too long";
  EXPECT_EQ(lost, back_at - first_lost) << "frames were lost again after the vehicle was back";
  EXPECT_TRUE(localized.back()) << "iterations " << doc.at("iterations") << ", estimates " << doc.at("estimates")
                                << ", localized " << doc.at("localized");
}

}  // namespace
}  // namespace perennial
