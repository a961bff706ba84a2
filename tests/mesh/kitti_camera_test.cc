// A real recording through the camera front-end (issue 10, section 5): KITTI 07 imported, mapped
// from its even frames with the ground-truth poses, and its odd frames localized twice, offline
// (`perennial localize`, features extracted from the images in the process) and online, the images
// played by `perennial play --step` into the real service executables on DDS over loopback (map
// store, landmark selector, odometry, pose solver and the camera front-end, which extracts the
// features), under a discovery tag of its own.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "mesh_process.h"
#include "perennial/features/extractor.h"
#include "perennial/testing/command.h"
#include "perennial/testing/data.h"

namespace perennial {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using testing::CommandResult;
using testing::RunCommand;
using testing::ServiceProcess;
using testing::ShellQuote;

std::string Bin() { return ShellQuote(testing::PerennialBin().string()); }

std::string ReadText(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// The bar of tests/localization/real_data_test.cc: the stock OpenCV peer's RMS on this protocol.
constexpr double kPeerKittiRmsM = 0.022;
// The odd frames of the shared excerpt (160 frames, 000000-000159).
constexpr int kOddFrames = 80;

class KittiCamera : public ::testing::Test {
 protected:
  void TearDown() override {
    // The logs of a failed test say why; a passing one leaves nothing behind.
    if (HasFailure()) {
      for (const auto& p : processes_) std::fprintf(stderr, "---- %s\n", p->Log().c_str());
    }
    processes_.clear();  // stops them (SIGTERM, then SIGKILL after a bound)
    if (!HasFailure() && !dir_.empty()) fs::remove_all(dir_);
  }
  ServiceProcess* Start(const std::string& service, const std::string& name, const std::string& options) {
    processes_.push_back(std::make_unique<ServiceProcess>(testing::BinDir(), service, name, options, tag_, dir_));
    return processes_.back().get();
  }

  fs::path dir_;
  std::string tag_ = "kitti-camera-" + std::to_string(::getpid());  // Discovery/Tag: at most 64
  std::vector<std::unique_ptr<ServiceProcess>> processes_;
};

TEST_F(KittiCamera, ImagesThroughTheCameraFrontEndLocalizeAsPerennialLocalize) {
  PERENNIAL_REQUIRE_DATA(kitti, "kitti07");
  dir_ = testing::TempDir("mesh_kitti_camera");
  const fs::path& dir = dir_;
  const fs::path recording = dir / "kitti.mcap";
  const fs::path map = dir / "map.db";
  const CommandResult import = RunCommand(Bin() + " dataset import kitti " + ShellQuote(kitti.string()) + " --out " +
                                          ShellQuote(recording.string()));
  ASSERT_EQ(import.exit_code, 0) << import.err;
  ASSERT_EQ(json::parse(import.out)["images"], 2 * kOddFrames) << "the shared excerpt is not the expected one";
  const CommandResult build = RunCommand(Bin() + " map build --quiet --frames ::2 --sortie " +
                                         ShellQuote(recording.string()) + " --out " + ShellQuote(map.string()));
  ASSERT_EQ(build.exit_code, 0) << build.err;

  // One extractor configuration for both sides: the front-end's one option (keypoints) given
  // the value localize gets; detector and descriptor are the defaults in both (asserted below
  // from the front-end's effective options).
  const features::ExtractorOptions extractor;
  const std::string keypoints = std::to_string(extractor.keypoints_per_rig);

  // Offline.
  const fs::path offline_tum = dir / "offline.tum";
  const CommandResult localize =
      RunCommand(Bin() + " localize --quiet --map " + ShellQuote(map.string()) + " --sortie " +
                 ShellQuote(recording.string()) + " --frames 1::2 --ranking f0 --sr 1.0 --keypoints " + keypoints +
                 " --trajectory " + ShellQuote(offline_tum.string()) + " --out " +
                 ShellQuote((dir / "offline.json").string()));
  ASSERT_EQ(localize.exit_code, 0) << localize.err;
  const json offline = json::parse(localize.out);

  // Online: the mesh under a tag of its own, Omega(f0, 1.0) as offline.
  Start("map-store", "map-store", "map: " + map.string());
  Start("landmark-selector", "landmark-selector", "ranking: f0\nsr: 1.0");
  Start("odometry", "odometry-car-1", "vehicle: car-1");
  Start("pose-solver", "pose-solver-car-1", "vehicle: car-1");
  const ServiceProcess* frontend =
      Start("camera-frontend", "camera-frontend-car-1", "vehicle: car-1\nkeypoints: " + keypoints);

  // --timeout bounds the wait for each pose: an image takes ~25 ms to describe, ~100 ms with the
  // two cores busy; 10 s means a frame that never comes back (a lost image) rather than a slow one.
  const fs::path online_tum = dir / "online.tum";
  const CommandResult play =
      RunCommand(Bin() + " play --quiet --sortie " + ShellQuote(recording.string()) +
                 " --frames 1::2 --vehicle car-1 --step --ranking f0 --sr 1.0 --wait 60 --timeout 10 --tag " + tag_ +
                 " --trajectory " + ShellQuote(online_tum.string()) + " --out " +
                 ShellQuote((dir / "online.json").string()));
  ASSERT_EQ(play.exit_code, 0) << play.err;
  const json online = json::parse(play.out);

  // The last statuses of the front-end and the pose solver (published every 0.2 s, latched), once
  // they count every frame. Bounded: at most 4 listens of 1.5 s.
  json frontend_status, solver_status;
  const auto counted = [](const json& status, const char* field) {
    return status.is_object() && status.contains("detail") && status["detail"].is_object()
               ? status["detail"].value(field, -1)
               : -1;
  };
  for (int attempt = 0; attempt < 4 && (counted(frontend_status, "frames") != kOddFrames ||
                                        counted(solver_status, "iterations") != kOddFrames);
       ++attempt) {
    const CommandResult status = RunCommand(Bin() + " status --listen 1.5 --tag " + tag_);
    ASSERT_EQ(status.exit_code, 0) << status.err;
    const json seen = json::parse(status.out);
    for (const json& s : seen["services"]) {
      if (s["name"] == "camera-frontend-car-1") frontend_status = s;
      if (s["name"] == "pose-solver-car-1") solver_status = s;
    }
  }
  ASSERT_TRUE(frontend_status.is_object()) << "no status of the camera front-end";
  ASSERT_TRUE(solver_status.is_object()) << "no status of the pose solver";

  // The same extractor: the front-end's effective options are localize's.
  const std::string effective = "keypoints: " + keypoints + "\ndetector: " +
                                std::string(features::DetectorName(extractor.detector)) + "\ndescriptor: " +
                                std::string(features::DescriptorName(extractor.descriptor)) + "\n";
  EXPECT_NE(frontend->Log().find(effective), std::string::npos) << frontend->Log();
  // Every image became a whole frame (none lost, none refused), and every frame was begun.
  EXPECT_EQ(frontend_status["detail"]["frames"], kOddFrames) << frontend_status.dump();
  EXPECT_EQ(frontend_status["detail"]["partial_frames"], 0);
  EXPECT_EQ(frontend_status["samples_rejected"], 0) << frontend_status.dump();
  EXPECT_EQ(solver_status["detail"]["iterations"], kOddFrames) << solver_status.dump();
  EXPECT_EQ(solver_status["detail"]["frames_dropped"], 0);
  EXPECT_EQ(solver_status["detail"]["abandoned"], 0);
  EXPECT_EQ(solver_status["samples_rejected"], 0) << solver_status.dump();

  // Every odd frame localized, at least as accurately as the peer.
  EXPECT_EQ(offline["iterations"], kOddFrames);
  EXPECT_EQ(offline["localized"], kOddFrames);
  EXPECT_LE(offline["rms_gt_m"].get<double>(), kPeerKittiRmsM);
  EXPECT_EQ(online["iterations"], kOddFrames);
  EXPECT_EQ(online["estimates"], kOddFrames);
  EXPECT_EQ(online["localized"], kOddFrames);
  EXPECT_LE(online["rms_gt_m"].get<double>(), kPeerKittiRmsM);

  // With --step the same objects run in the same order on the same inputs: the images cross DDS
  // as the recording's bytes, the front-end's FeatureExtractor is ExtractSortieFeatures' with the
  // same options (deterministic, and independent of OpenCV's thread count: one thread gives the
  // same trajectory), then LandmarkSelector and PoseTracker as in tests/mesh/mesh_test.cc. So the
  // poses are equal bit for bit: the trajectories are written with the shortest round-trip digits
  // of every double, and the files are byte-equal; the metrics are equal, not close.
  EXPECT_EQ(online["relocalizations"], offline["relocalizations"]);
  EXPECT_EQ(online["rms_gt_m"].get<double>(), offline["rms_gt_m"].get<double>());
  EXPECT_EQ(online["rms_prior_m"].get<double>(), offline["rms_prior_m"].get<double>());
  EXPECT_EQ(online["r_sel"].get<double>(), offline["r_sel"].get<double>());
  const std::string online_poses = ReadText(online_tum), offline_poses = ReadText(offline_tum);
  EXPECT_FALSE(offline_poses.empty());
  EXPECT_EQ(online_poses, offline_poses);
  // Per frame: the same candidates, selection, matches and inliers.
  const json online_records = json::parse(ReadText(dir / "online.json"))["records"];
  const json offline_records = json::parse(ReadText(dir / "offline.json"))["records"];
  ASSERT_EQ(online_records.size(), offline_records.size());
  for (size_t i = 0; i < online_records.size(); ++i) {
    json a = online_records[i], b = offline_records[i];
    a.erase("seconds");
    b.erase("seconds");
    EXPECT_EQ(a, b) << "frame " << b["frame"];
  }

  // The downlink: one whole selection per request, Omega(f0, 1.0) sending every candidate. A
  // tracking iteration that failed was retried as a relocalization (a second request of its frame;
  // every frame localized, so each relocalization is such a retry): the pose solver, which needs
  // each selection before it sends the next request, received exactly one per request. play
  // counts with a reader of its own, and the topic keeps only the newest selection per vehicle
  // (keep-last 1): the failed attempt's selection, when play has not received it whole by the time
  // the retry's selection is written ~6 ms later, can be replaced by it. So play's count is at
  // most the pose solver's: 80 or 81 from run to run here.
  // A weak tracking solve checked by a relocalization (PoseTrackerOptions::
  // verify_below_inlier_share) is a second request too, whichever pose won.
  int requests = kOddFrames;
  {
    std::ifstream records_file(dir / "offline.json");
    const json doc = json::parse(records_file);  // held: a range-for over a temporary's member dangles
    for (const json& r : doc.at("records")) {
      if (r.at("relocalization").get<bool>() || r.at("verified").get<bool>()) ++requests;
    }
  }
  EXPECT_EQ(solver_status["detail"]["selections"], requests);
  EXPECT_LE(online["downlink_selections"].get<int>(), requests);
  EXPECT_GT(online["downlink_selections"].get<int>(), 0);
  const double downlink_bytes = solver_status["detail"]["downlink_payload_bytes"].get<double>();
  // Cache updates: each carries at least its header (> 100 bytes), and the records together at
  // least the 76 bytes (3 float32, a 64-byte descriptor) of each record the cache got.
  EXPECT_GT(downlink_bytes, 100.0 * requests + 76.0 * solver_status["detail"]["cache_records"].get<double>());
  EXPECT_LE(online["downlink_bytes"].get<double>(), downlink_bytes);
  EXPECT_GT(online["latency_ms"]["p50"].get<double>(), 0.0);
  std::printf("offline: %d/%d localized, rms_gt_m %.6f, %.2f ms per iteration\n"
              "online:  %d/%d localized, rms_gt_m %.6f, latency p50 %.1f ms p99 %.1f ms, downlink %.0f "
              "bytes in %d selections received by the pose solver (%.0f on the wire; play counted %.0f in %d)\n",
              offline["localized"].get<int>(), offline["iterations"].get<int>(), offline["rms_gt_m"].get<double>(),
              offline["ms_per_iteration"].get<double>(), online["localized"].get<int>(),
              online["iterations"].get<int>(), online["rms_gt_m"].get<double>(),
              online["latency_ms"]["p50"].get<double>(), online["latency_ms"]["p99"].get<double>(), downlink_bytes,
              solver_status["detail"]["selections"].get<int>(),
              solver_status["detail"]["downlink_wire_bytes"].get<double>(), online["downlink_bytes"].get<double>(),
              online["downlink_selections"].get<int>());

  // SIGTERM ends every service cleanly.
  for (auto& p : processes_) EXPECT_EQ(p->Stop(), 0) << p->Log();
}

}  // namespace
}  // namespace perennial
