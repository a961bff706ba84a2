// The protocols on the shared real recordings, against the stock OpenCV peer's figures
// (bench/peer_opencv): KITTI 07 mapped from every second frame with the ground-truth poses and the
// other frames localized; EuRoC V1_01 mapped over the first half with cam0 + cam1, the second half
// localized. Features come from the images inside `map build` and `localize`. Also the bad inputs
// a user meets first: a sortie of another rig, a recording without features or images, an empty
// map, and a sortie without ground truth (relocalized from scratch).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <nlohmann/json.hpp>

#include "perennial/features/sortie_features.h"
#include "perennial/io/recording.h"
#include "perennial/io/sortie.h"
#include "perennial/localization/sortie_localizer.h"
#include "perennial/map/map_store.h"
#include "perennial/testing/command.h"
#include "perennial/testing/data.h"

namespace perennial::localization {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using testing::RunCommand;
using testing::ShellQuote;

std::string Bin() { return ShellQuote(testing::PerennialBin().string()); }

// Imports a dataset and builds its map from `map_frames`; returns the recording's path.
fs::path ImportAndMap(const fs::path& dir, const std::string& kind, const fs::path& data, const std::string& map_frames) {
  const fs::path recording = dir / (kind + ".mcap");
  const auto import = RunCommand(Bin() + " dataset import " + kind + " " + ShellQuote(data.string()) + " --out " +
                                 ShellQuote(recording.string()));
  EXPECT_EQ(import.exit_code, 0) << import.err;
  const auto build = RunCommand(Bin() + " map build --quiet --frames " + map_frames + " --sortie " +
                                ShellQuote(recording.string()) + " --out " + ShellQuote((dir / "map.db").string()));
  EXPECT_EQ(build.exit_code, 0) << build.err;
  return recording;
}

json Localize(const fs::path& dir, const fs::path& recording, const std::string& extra) {
  const auto run = RunCommand(Bin() + " localize --quiet --map " + ShellQuote((dir / "map.db").string()) +
                              " --sortie " + ShellQuote(recording.string()) + " " + extra);
  EXPECT_EQ(run.exit_code, 0) << run.err;
  return run.exit_code == 0 ? json::parse(run.out) : json();
}

// The peer's figures on the same protocols (issue 4): at least as accurate, every frame localized.
constexpr double kPeerKittiRmsM = 0.022;
constexpr double kPeerEurocRmsM = 0.0012;

TEST(RealData, KittiEveryOtherFrameLocalizesAtLeastAsWellAsThePeer) {
  PERENNIAL_REQUIRE_DATA(kitti, "kitti07");
  const fs::path dir = testing::TempDir("localization_real_kitti");
  const fs::path recording = ImportAndMap(dir, "kitti", kitti, "::2");
  // Omega(f_0, 1.0): every map landmark near the prior, as the peer matches against all its points.
  const json r = Localize(dir, recording, "--frames 1::2 --ranking f0 --sr 1.0");
  ASSERT_FALSE(r.is_null());
  EXPECT_EQ(r["iterations"], 80);
  EXPECT_EQ(r["localized"], 80);
  EXPECT_LE(r["rms_gt_m"].get<double>(), kPeerKittiRmsM);

  // The same frames without a first pose: the first one is relocalized against the whole map.
  const json again = Localize(dir, recording, "--frames 1::2 --ranking f0 --sr 1.0 --initial-pose relocalize");
  ASSERT_FALSE(again.is_null());
  EXPECT_EQ(again["localized"], 80);
  EXPECT_GE(again["relocalizations"].get<int>(), 1);
  EXPECT_LE(again["rms_gt_m"].get<double>(), kPeerKittiRmsM);
}

// Frames 0.4 and 0.6 s apart (every 4th and 6th odd frame: the car moves 2-5 m and accelerates
// between them), so the constant-velocity prior is decimetres off and guided matching around it
// can find a consistent wrong pose: at 2000 keypoints, before tracking solves were checked by a
// second hypothesis (PoseTrackerOptions::verify_below_inlier_share), frames came back localized
// with 18-107 inliers at 0.25-0.45 m from the truth (RMS 0.10 and 0.075 m against 0.009 m). A
// localized frame must be right: at 1000 and 2000 keypoints the right solves on this data are
// within 3.2 cm of the truth at every stride from 2 to 10, so 0.1 m leaves three times that and
// is below the wrong poses this catches; none may be a false localization (> 0.5 m).
TEST(RealData, KittiFramesSeveralMetresApartAreLocalizedRightOrNotAtAll) {
  PERENNIAL_REQUIRE_DATA(kitti, "kitti07");
  const fs::path dir = testing::TempDir("localization_real_kitti_strided");
  const fs::path recording = dir / "kitti.mcap";
  ASSERT_EQ(RunCommand(Bin() + " dataset import kitti " + ShellQuote(kitti.string()) + " --out " +
                       ShellQuote(recording.string())).exit_code, 0);
  for (const std::string keypoints : {"1000", "2000"}) {
    const fs::path map = dir / ("map_" + keypoints + ".db");
    const auto build = RunCommand(Bin() + " map build --quiet --frames ::2 --keypoints " + keypoints + " --sortie " +
                                  ShellQuote(recording.string()) + " --out " + ShellQuote(map.string()));
    ASSERT_EQ(build.exit_code, 0) << build.err;
    for (const std::string frames : {"1::4", "1::6"}) {
      const fs::path out = dir / ("run_" + keypoints + "_every_" + frames.substr(3) + ".json");
      const auto run = RunCommand(Bin() + " localize --quiet --map " + ShellQuote(map.string()) + " --sortie " +
                                  ShellQuote(recording.string()) + " --frames " + frames + " --keypoints " + keypoints +
                                  " --ranking f0 --sr 1.0 --out " + ShellQuote(out.string()));
      ASSERT_EQ(run.exit_code, 0) << run.err;
      const json r = json::parse(run.out);
      SCOPED_TRACE(keypoints + " keypoints, frames " + frames);
      EXPECT_EQ(r.at("false_localized"), 0);
      EXPECT_EQ(r.at("localized"), r.at("iterations"));
      std::ifstream in(out);
      const json doc = json::parse(in);  // held: a range-for over a temporary's member dangles
      for (const json& record : doc.at("records")) {
        if (!record.at("localized").get<bool>()) continue;
        EXPECT_LE(record.at("gt_error_m").get<double>(), 0.1)
            << "frame " << record.at("frame") << ": " << record.at("inliers") << " inliers";
      }
    }
  }
}

TEST(RealData, EurocSecondHalfLocalizesAtLeastAsWellAsThePeer) {
  PERENNIAL_REQUIRE_DATA(euroc, "euroc_v101");
  const fs::path dir = testing::TempDir("localization_real_euroc");
  const fs::path recording = ImportAndMap(dir, "euroc", euroc, ":47");  // 95 stereo frames
  const json r = Localize(dir, recording, "--frames 47: --ranking f0 --sr 1.0");
  ASSERT_FALSE(r.is_null());
  EXPECT_EQ(r["iterations"], 48);
  EXPECT_EQ(r["localized"], 48);
  EXPECT_LE(r["rms_gt_m"].get<double>(), kPeerEurocRmsM);
}

TEST(RealData, WithoutGroundTruthTheFirstFrameIsRelocalizedAndRmsGtIsUndefined) {
  PERENNIAL_REQUIRE_DATA(kitti, "kitti07");
  const fs::path dir = testing::TempDir("localization_real_nogt");
  const fs::path recording = ImportAndMap(dir, "kitti", kitti, "::2");
  const map::Map map = map::MapStore::Open(dir / "map.db", map::OpenMode::kReadOnly).Load();
  io::Sortie sortie = io::ReadSortie(recording, io::ParseFrameSlice("1:40:2"));
  features::ExtractSortieFeatures(&sortie, {}, false);
  sortie.ground_truth = {};  // a recording without ground truth
  const SortieLocalizerOptions options;
  const SortieLocalization run = LocalizeSortie(map, sortie, options);
  ASSERT_FALSE(run.iterations.empty());
  EXPECT_TRUE(run.iterations.front().result.relocalization);
  EXPECT_EQ(run.localized, run.iterations.size());
  EXPECT_TRUE(std::isnan(run.rms_gt_m));
  EXPECT_FALSE(std::isnan(run.rms_prior_m));
}

TEST(RealData, BadInputIsAClearError) {
  PERENNIAL_REQUIRE_DATA(kitti, "kitti07");
  PERENNIAL_REQUIRE_DATA(euroc, "euroc_v101");
  const fs::path dir = testing::TempDir("localization_real_bad");
  ImportAndMap(dir, "kitti", kitti, "::2");
  const fs::path euroc_recording = dir / "euroc.mcap";
  ASSERT_EQ(RunCommand(Bin() + " dataset import euroc " + ShellQuote(euroc.string()) + " --out " +
                       ShellQuote(euroc_recording.string()))
                .exit_code,
            0);
  const std::string map = ShellQuote((dir / "map.db").string());

  // A sortie of another rig against the KITTI map.
  auto run = RunCommand(Bin() + " localize --quiet --map " + map + " --sortie " + ShellQuote(euroc_recording.string()));
  EXPECT_NE(run.exit_code, 0);
  EXPECT_NE(run.err.find("is not a rig this map was built with"), std::string::npos) << run.err;

  // A recording with a rig but neither features nor images.
  const fs::path bare = dir / "bare.mcap";
  {
    const io::Sortie source = io::ReadSortie(euroc_recording, io::ParseFrameSlice(":1"));
    io::RecordingWriter writer = io::RecordingWriter::Open(bare);
    writer.Write(io::topics::kRig, source.rig_message, "state");
    writer.Close();
  }
  run = RunCommand(Bin() + " localize --quiet --map " + map + " --sortie " + ShellQuote(bare.string()));
  EXPECT_NE(run.exit_code, 0);
  EXPECT_NE(run.err.find("neither feature frames"), std::string::npos) << run.err;

  // An empty map.
  const fs::path empty = dir / "empty.db";
  { map::MapStore::Open(empty, map::OpenMode::kCreate); }
  run = RunCommand(Bin() + " localize --quiet --map " + ShellQuote(empty.string()) + " --sortie " +
                   ShellQuote(euroc_recording.string()));
  EXPECT_NE(run.exit_code, 0);
  EXPECT_NE(run.err.find("holds no landmark"), std::string::npos) << run.err;
}

}  // namespace
}  // namespace perennial::localization
