// The whole loop through the mesh, as `perennial launch deploy/mesh/loopback.yaml` runs it: a
// vehicle's sorties uploaded and ingested, each commit a new map version that the selector picks
// up, a summarization commit after the rich night, and the next sortie localized online against
// the grown map exactly as `perennial localize` localizes it against the same map file.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "launched_mesh.h"
#include "perennial/localization/pose_solver.h"
#include "perennial/testing/command.h"
#include "perennial/testing/data.h"

namespace perennial {
namespace {

namespace fs = std::filesystem;
using testing::RunCommand;
using testing::ShellQuote;

nlohmann::json Json(const testing::CommandResult& r, const std::string& what) { return testing::CommandJson(r, what); }

TEST(WholeLoop, UploadsGrowTheMapTheSelectorPicksUpAndTheNextSortieLocalizesAgainstIt) {
  const std::string tag = "loop-" + std::to_string(::getpid());
  const fs::path dir = testing::TempDir("mesh_whole_loop");
  const std::string bin = testing::PerennialBin().string();
  const std::string sh = ShellQuote(bin);
  const std::vector<fs::path> sorties = testing::SimulateQuick(dir / "sim");
  ASSERT_EQ(sorties.size(), 6u);

  // The repository's loopback mesh, on an empty map, with the quick scenario's budget.
  const fs::path launch_file = testing::SourceDir() / "deploy" / "mesh" / "loopback.yaml";
  const fs::path map = dir / "map.db";
  const testing::LaunchedMesh mesh_up(launch_file, map, tag, dir,
                                      {"ingest.budget=12000", "ingest.spool=" + (dir / "spool").string()});
  ASSERT_EQ(mesh_up.ready().exit_code, 0) << mesh_up.ready().err;

  const auto upload = [&](const fs::path& sortie) {
    return Json(RunCommand(sh + " upload --quiet --sortie " + ShellQuote(sortie.string()) +
                           " --vehicle car-1 --wait 30 --timeout 300 --tag " + tag),
                "upload " + sortie.filename().string());
  };
  const auto play = [&](const fs::path& sortie) {
    return Json(RunCommand(sh + " play --quiet --step --sortie " + ShellQuote(sortie.string()) +
                           " --vehicle car-1 --wait 60 --tag " + tag),
                "play " + sortie.filename().string());
  };

  // The first sortie makes the map (version 1); the afternoon then localizes against it online.
  const nlohmann::json first = upload(sorties[0]);
  EXPECT_EQ(first.at("kind"), "first");
  EXPECT_EQ(first.at("version"), 1);
  const nlohmann::json afternoon = play(sorties[1]);
  EXPECT_EQ(afternoon.at("localized"), afternoon.at("iterations"));
  // Three observation sessions, then the night: a rich session, summarized back to the budget
  // by a second commit of its own.
  for (size_t i = 1; i <= 3; ++i) EXPECT_EQ(upload(sorties[i]).at("kind"), "observation") << sorties[i];
  const nlohmann::json night = upload(sorties[4]);
  EXPECT_EQ(night.at("kind"), "rich");
  ASSERT_TRUE(night.at("summarization").is_object()) << night.dump();
  EXPECT_GT(night.at("summarization").at("removed").get<int>(), 0);
  EXPECT_EQ(night.at("landmarks_total"), 12000);
  EXPECT_EQ(night.at("version"), night.at("session_version").get<int>() + 1) << "the removal is a commit of its own";

  // The second night, online against the grown map (play waits for a selector that holds the
  // store's newest version), and offline against the same file: the same objects on the same map
  // and the same frames, so the same figures.
  const nlohmann::json online = play(sorties[5]);
  const nlohmann::json offline = Json(RunCommand(sh + " localize --quiet --map " + ShellQuote(map.string()) +
                                                 " --sortie " + ShellQuote(sorties[5].string()) + " --ranking frank --sr 0.2"),
                                      "localize");
  EXPECT_EQ(online.at("iterations"), offline.at("iterations"));
  EXPECT_EQ(online.at("localized"), offline.at("localized"));
  EXPECT_EQ(online.at("rms_gt_m").get<double>(), offline.at("rms_gt_m").get<double>());
  // A night against a map grown by a different night: localized, not merely tracked. The bar is
  // the paper's 0.10 m threshold for a localized session, on the paper's measure (rms_prior: the
  // refined poses against the odometry prior). Against the truth the poses are as good as the
  // night session's landmarks, which its reference trajectory placed (GNSS/INS, decimetres off:
  // the first night localized nowhere), so there the bar is the false-localization one.
  EXPECT_GE(online.at("localized").get<double>(), 0.95 * online.at("iterations").get<double>());
  EXPECT_LT(online.at("rms_prior_m").get<double>(), 0.10);
  EXPECT_EQ(online.at("false_localized"), 0);
  EXPECT_LT(online.at("rms_gt_m").get<double>(), localization::kFalseLocalizationM);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace perennial
