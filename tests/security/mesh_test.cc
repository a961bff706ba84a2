// The mesh of deploy/mesh/loopback.yaml run secured (`perennial launch --security DIR`, the
// credentials made by deploy/security/make-fleet.sh for this test): it localizes the quick
// scenario's afternoon sortie exactly as `perennial localize` does (which the open mesh does too,
// tests/mesh/mesh_test.cc), and a participant without credentials sees none of it.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "../mesh/launched_mesh.h"
#include "perennial/testing/child_process.h"
#include "perennial/testing/command.h"
#include "perennial/testing/data.h"
#include "security_fleet.h"

namespace perennial {
namespace {

namespace fs = std::filesystem;
using testing::RunCommand;
using testing::ShellQuote;

nlohmann::json Json(const testing::CommandResult& r, const std::string& what) { return testing::CommandJson(r, what); }

TEST(SecurityMesh, ASecuredRunLocalizesLikeAnOpenOneAndAParticipantWithoutCredentialsSeesNothing) {
  if (!testing::HaveOpenssl()) GTEST_SKIP() << "openssl is absent (make-fleet.sh needs it)";
  const std::string tag = "security-mesh-" + std::to_string(::getpid());
  const fs::path dir = testing::TempDir("security_mesh");
  const fs::path fleet = dir / "fleet";
  testing::MakeFleet("--out " + ShellQuote(fleet.string()) + " --vehicle car-1");
  const std::string sh = ShellQuote(testing::PerennialBin().string());
  const std::vector<fs::path> sorties = testing::SimulateQuick(dir / "sim");
  ASSERT_GE(sorties.size(), 2u);
  const fs::path map = dir / "map.db";
  Json(RunCommand(sh + " map build --quiet --sortie " + ShellQuote(sorties[0].string()) +
                  " --poses ground-truth --frames ::2 --out " + ShellQuote(map.string())),
       "map build");
  const fs::path mesh_map = dir / "mesh.db";
  fs::copy_file(map, mesh_map);

  const fs::path launch_file = testing::SourceDir() / "deploy" / "mesh" / "loopback.yaml";
  testing::ChildProcess launch({testing::PerennialBin().string(), "launch", launch_file.string(), "--security",
                                fleet.string(), "--map", mesh_map.string(), "--tag", tag, "--run-dir",
                                (dir / "run").string()});
  const std::string as_operator = " --dds " + ShellQuote((fleet / "operator.xml").string());
  const testing::CommandResult ready = RunCommand(sh + " status --wait 60 --launch " +
                                                  ShellQuote(launch_file.string()) + " --tag " + tag + as_operator);
  ASSERT_EQ(ready.exit_code, 0) << ready.err << "\n---- launch\n" << launch.err();
  EXPECT_EQ(Json(ready, "status").at("services").size(), 7u);

  // Without credentials: `perennial status` finds no service, and play finds no mesh to play to.
  const nlohmann::json open_status = Json(RunCommand(sh + " status --tag " + tag), "status without credentials");
  EXPECT_TRUE(open_status.at("services").empty()) << open_status.dump();
  const testing::CommandResult open_play = RunCommand(sh + " play --quiet --step --sortie " +
                                                      ShellQuote(sorties[1].string()) +
                                                      " --vehicle car-1 --wait 3 --tag " + tag);
  EXPECT_NE(open_play.exit_code, 0) << "play without credentials localized through the secured mesh: " << open_play.out;

  const nlohmann::json online =
      Json(RunCommand(sh + " play --quiet --step --sortie " + ShellQuote(sorties[1].string()) +
                      " --vehicle car-1 --wait 60 --tag " + tag + " --dds " +
                      ShellQuote((fleet / "car-1.xml").string())),
           "secured play");
  const nlohmann::json offline = Json(RunCommand(sh + " localize --quiet --map " + ShellQuote(map.string()) +
                                                 " --sortie " + ShellQuote(sorties[1].string()) +
                                                 " --ranking frank --sr 0.2"),
                                      "localize");
  // The same objects on the same bytes (encryption is undone before the pose solver sees them):
  // equal, not close.
  EXPECT_EQ(online.at("iterations"), offline.at("iterations"));
  EXPECT_EQ(online.at("estimates"), offline.at("iterations"));
  EXPECT_EQ(online.at("localized"), offline.at("localized"));
  EXPECT_EQ(online.at("rms_prior_m").get<double>(), offline.at("rms_prior_m").get<double>());
  EXPECT_EQ(online.at("rms_gt_m").get<double>(), offline.at("rms_gt_m").get<double>());
  EXPECT_EQ(online.at("r_sel").get<double>(), offline.at("r_sel").get<double>());

  launch.Signal(SIGINT);
  EXPECT_EQ(launch.WaitExit(std::chrono::seconds(30)), 0) << launch.err();
  // Launch removes the configurations it wrote (they name the private keys' files).
  EXPECT_FALSE(fs::exists(dir / "run" / "pose-solver-car-1.dds.xml"));
  if (!::testing::Test::HasFailure()) fs::remove_all(dir);
}

}  // namespace
}  // namespace perennial
