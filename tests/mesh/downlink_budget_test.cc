// The downlink under a byte budget through the mesh: `perennial play --downlink-budget` announces
// the vehicle's budget, the pose solver sends it with every request, the selector keeps its
// answers (cache updates, localization/downlink.h) within it, and the sortie localizes online
// exactly as `perennial localize --downlink-budget` localizes it offline with the same objects.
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
#include "perennial/testing/command.h"
#include "perennial/testing/data.h"

namespace perennial {
namespace {

namespace fs = std::filesystem;
using testing::RunCommand;
using testing::ShellQuote;

nlohmann::json Json(const testing::CommandResult& r, const std::string& what) { return testing::CommandJson(r, what); }

TEST(DownlinkBudget, ASortiePlayedUnderABudgetLocalizesAsOfflineWithTheBudgetKept) {
  const std::string tag = "budget-" + std::to_string(::getpid());
  const fs::path dir = testing::TempDir("mesh_downlink_budget");
  const std::string bin = testing::PerennialBin().string();
  const std::string sh = ShellQuote(bin);
  const std::vector<fs::path> sorties = testing::SimulateQuick(dir / "sim");
  ASSERT_GE(sorties.size(), 2u);
  const fs::path map = dir / "map.db";
  Json(RunCommand(sh + " map build --quiet --sortie " + ShellQuote(sorties[0].string()) +
                  " --poses ground-truth --frames ::2 --out " + ShellQuote(map.string())),
       "map build");

  const fs::path launch_file = testing::SourceDir() / "deploy" / "mesh" / "loopback.yaml";
  const testing::LaunchedMesh mesh_up(launch_file, map, tag, dir, {"ingest.spool=" + (dir / "spool").string()});
  ASSERT_EQ(mesh_up.ready().exit_code, 0) << mesh_up.ready().err;

  // 25 kB/s: the afternoon's first frame alone wants ~850 records (~67 kB), so the budget bites.
  constexpr int kBudget = 25'000;
  const nlohmann::json online =
      Json(RunCommand(sh + " play --quiet --step --sortie " + ShellQuote(sorties[1].string()) +
                      " --vehicle car-1 --wait 60 --downlink-budget " + std::to_string(kBudget) + " --tag " + tag),
           "play");
  const nlohmann::json offline =
      Json(RunCommand(sh + " localize --quiet --map " + ShellQuote(map.string()) + " --sortie " +
                      ShellQuote(sorties[1].string()) + " --ranking frank --sr 0.2 --downlink-budget " +
                      std::to_string(kBudget)),
           "localize");
  EXPECT_EQ(online.at("downlink_budget"), kBudget);
  EXPECT_EQ(online.at("iterations"), offline.at("iterations"));
  EXPECT_EQ(online.at("localized"), offline.at("localized"));
  EXPECT_EQ(online.at("rms_gt_m").get<double>(), offline.at("rms_gt_m").get<double>());
  // The budget, kept and biting: what the selector sent over the sortie's duration stays within
  // it, and some records had to wait.
  const nlohmann::json& downlink = offline.at("downlink");
  EXPECT_LE(downlink.at("bytes_per_s").get<double>(), kBudget);
  EXPECT_GT(downlink.at("deferred").get<int>(), 0);

  // The services' own account: the selector deferred and never overran, the vehicle's cache
  // applied every update.
  const nlohmann::json mesh = Json(RunCommand(sh + " status --tag " + tag), "status");
  bool saw_selector = false, saw_solver = false;
  for (const nlohmann::json& s : mesh.at("services")) {
    const nlohmann::json& detail = s.at("detail");
    if (s.at("service") == "landmark-selector") {
      const nlohmann::json& car = detail.at("vehicles").at("car-1");
      EXPECT_GT(car.at("downlink_deferred").get<int>(), 0);
      EXPECT_EQ(car.at("downlink_over_budget").get<int>(), 0);
      EXPECT_EQ(car.at("downlink_resets").get<int>(), 0);
      saw_selector = true;
    }
    if (s.at("service") == "pose-solver") {
      EXPECT_EQ(detail.at("downlink_budget"), kBudget);
      EXPECT_EQ(detail.at("cache_updates_rejected"), 0);
      EXPECT_EQ(detail.at("cache_updates_applied"), detail.at("selections"));
      saw_solver = true;
    }
  }
  EXPECT_TRUE(saw_selector && saw_solver) << mesh.dump();
  fs::remove_all(dir);
}

}  // namespace
}  // namespace perennial
