// The mesh end to end on loopback: the real service executables (map store, landmark selector,
// odometry, pose solver) and `perennial play`, on the quick scenario. Each test runs its own
// processes under a discovery tag of its own, so concurrent tests never see each other.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "mesh_process.h"
#include "perennial/testing/command.h"
#include "perennial/testing/data.h"
#include "perennial/testing/suite_set_up.h"

namespace perennial {
namespace {

namespace fs = std::filesystem;
using testing::RunCommand;
using testing::ServiceProcess;
using testing::ShellQuote;

std::string Bin() { return ShellQuote(testing::PerennialBin().string()); }

nlohmann::json Json(const testing::CommandResult& r, const std::string& what) { return testing::CommandJson(r, what); }

// The quick scenario and a midday map, made once for the suite.
class Mesh : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { set_up_.Run(&Prepare); }
  static void Prepare() {
    dir_ = new fs::path(fs::temp_directory_path() / ("perennial_mesh_" + std::to_string(::getpid())));
    fs::remove_all(*dir_);
    fs::create_directories(*dir_);
    Json(RunCommand(Bin() + " simulate --scenario quick --seed 1 --quiet --out " + ShellQuote((*dir_ / "sim").string())),
         "simulate");
    Json(RunCommand(Bin() + " map build --sortie " + ShellQuote(Sortie("sortie_00").string()) +
                    " --poses ground-truth --frames ::2 --quiet --out " + ShellQuote((*dir_ / "map.db").string())),
         "map build");
  }
  static void TearDownTestSuite() {
    fs::remove_all(*dir_);
    delete dir_;
  }
  void SetUp() override {
    set_up_.Check();
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    static int tests = 0;
    tag_ = "mesh-" + std::to_string(::getpid()) + "-" + std::to_string(++tests);  // Discovery/Tag: at most 64
    run_ = *dir_ / info->name();
    fs::remove_all(run_);
    fs::create_directories(run_);
    fs::copy_file(*dir_ / "map.db", run_ / "map.db");
  }
  void TearDown() override {
    // The logs of a failed test say why.
    if (HasFailure()) {
      for (const auto& p : processes_) std::fprintf(stderr, "---- %s\n", p->Log().c_str());
    }
    processes_.clear();
  }

  static fs::path Sortie(const std::string& prefix) {
    for (const auto& e : fs::directory_iterator(*dir_ / "sim")) {
      if (e.path().filename().string().rfind(prefix, 0) == 0) return e.path();
    }
    throw std::runtime_error("no simulated sortie " + prefix);
  }

  ServiceProcess& Start(const std::string& service, const std::string& name, const std::string& options) {
    processes_.push_back(
        std::make_unique<ServiceProcess>(testing::BinDir(), service, name, options, tag_, run_));
    return *processes_.back();
  }
  // The cloud side and one vehicle's services, f_rank with sr = 0.2 as the paper.
  void StartMesh() {
    Start("map-store", "map-store", "map: " + (run_ / "map.db").string());
    Start("landmark-selector", "landmark-selector", "ranking: frank\nsr: 0.2");
    Start("odometry", "odometry-car-1", "vehicle: car-1");
    Start("pose-solver", "pose-solver-car-1", "vehicle: car-1");
  }
  testing::CommandResult Play(const fs::path& sortie, const std::string& mode) {
    return RunCommand(Bin() + " play --sortie " + ShellQuote(sortie.string()) + " --vehicle car-1 " + mode +
                      " --quiet --wait 60 --tag " + tag_);
  }
  // The detail of each service's newest status, by instance name.
  nlohmann::json Details() {
    const nlohmann::json status = Json(RunCommand(Bin() + " status --tag " + tag_), "status");
    nlohmann::json details = nlohmann::json::object();
    for (const nlohmann::json& s : status.at("services")) details[s.at("name").get<std::string>()] = s.at("detail");
    return details;
  }
  nlohmann::json Localize(const fs::path& sortie, const std::string& more = "") {
    return Json(RunCommand(Bin() + " localize --map " + ShellQuote((run_ / "map.db").string()) + " --sortie " +
                           ShellQuote(sortie.string()) + " --ranking frank --sr 0.2 --quiet " + more),
                "localize");
  }

  static testing::SuiteSetUp set_up_;
  static fs::path* dir_;
  std::string tag_;
  fs::path run_;
  std::vector<std::unique_ptr<ServiceProcess>> processes_;
};
testing::SuiteSetUp Mesh::set_up_;
fs::path* Mesh::dir_ = nullptr;

// The same objects (LandmarkSelector, PoseTracker) run in both, the requests and answers cross
// DDS as exact copies (doubles and bytes), and --step waits for every pose: the poses are the
// same bit for bit, so the metrics are equal, not close.
TEST_F(Mesh, OnlineStepEqualsOffline) {
  StartMesh();
  const fs::path sortie = Sortie("sortie_01");
  const nlohmann::json online = Json(Play(sortie, "--step"), "play");
  const nlohmann::json offline = Localize(sortie);
  EXPECT_EQ(online["iterations"], offline["iterations"]);
  EXPECT_EQ(online["estimates"], offline["iterations"]);
  EXPECT_EQ(online["localized"], offline["localized"]);
  EXPECT_EQ(online["relocalizations"], offline["relocalizations"]);
  EXPECT_EQ(online["rms_prior_m"].get<double>(), offline["rms_prior_m"].get<double>());
  EXPECT_EQ(online["rms_gt_m"].get<double>(), offline["rms_gt_m"].get<double>());
  EXPECT_EQ(online["r_sel"].get<double>(), offline["r_sel"].get<double>());
  // Downlink accounting, at both ends of the link: the selector sent one selection per iteration
  // and the pose solver received each (it needs one to solve), the same bytes at both ends, each
  // a cache update: its header (> 100 bytes) and every record once (76 bytes and more), within
  // the bound the selector's budget charges (downlink_bytes). Statuses are published every 0.2 s: the newest may predate the last frame.
  nlohmann::json details;
  for (int attempt = 0; attempt < 10; ++attempt) {
    details = Details();
    if (details.contains("pose-solver-car-1") && details["pose-solver-car-1"]["iterations"] == offline["iterations"]) break;
  }
  const nlohmann::json& solver = details.at("pose-solver-car-1");
  const nlohmann::json& sent = details.at("landmark-selector").at("vehicles").at("car-1");
  EXPECT_EQ(solver.at("iterations"), offline["iterations"]);
  EXPECT_EQ(solver.at("selections"), offline["iterations"]);
  EXPECT_EQ(sent.at("selections"), offline["iterations"]);
  EXPECT_EQ(sent.at("downlink_payload_bytes"), solver.at("downlink_payload_bytes"));
  EXPECT_GT(solver.at("downlink_payload_bytes").get<double>(),
            100.0 * offline["iterations"].get<double>() + 76.0 * sent.at("downlink_records").get<double>());
  EXPECT_LE(sent.at("downlink_payload_bytes").get<double>(), sent.at("downlink_bytes").get<double>());
  EXPECT_EQ(solver.at("cache_updates_rejected"), 0);
  EXPECT_GT(sent.at("downlink_wire_bytes").get<double>(), sent.at("downlink_payload_bytes").get<double>());
  // play listens to the downlink as an observer: the selector's writer keeps only its newest
  // selection per vehicle, so one that play had not acknowledged before the next replaced it
  // never reaches play (seen under load: 187 of 188). Its count is a lower bound.
  EXPECT_LE(online["downlink_selections"].get<int>(), offline["iterations"].get<int>());
  EXPECT_GT(online["downlink_selections"].get<int>(), 0);
  EXPECT_GT(online["latency_ms"]["p50"].get<double>(), 0.0);
}

// A vehicle that starts from its GNSS receiver alone (no pose fix): the pose solver takes the
// fixes as they come, relocalizes the first frame around the latest, and checks every pose
// against them, as perennial localize --initial-pose gnss does offline, bit for bit.
TEST_F(Mesh, AVehicleStartingFromGnssAloneLocalizesAsOffline) {
  StartMesh();
  const fs::path sortie = Sortie("sortie_01");
  const nlohmann::json online = Json(Play(sortie, "--step --initial-pose gnss"), "play");
  const nlohmann::json offline = Localize(sortie, "--initial-pose gnss");
  EXPECT_EQ(online["estimates"], offline["iterations"]);
  EXPECT_EQ(online["localized"], offline["localized"]);
  EXPECT_EQ(online["relocalizations"], offline["relocalizations"]);
  EXPECT_GE(offline["relocalizations"].get<int>(), 1);  // the first frame, around the fix
  EXPECT_EQ(online["rms_gt_m"].get<double>(), offline["rms_gt_m"].get<double>());
  EXPECT_EQ(offline["false_localized"], 0);
  nlohmann::json solver;
  for (int attempt = 0; attempt < 10; ++attempt) {  // statuses every 0.2 s: the newest may lag
    solver = Details().value("pose-solver-car-1", nlohmann::json::object());
    if (solver.value("iterations", 0) == offline["iterations"]) break;
  }
  EXPECT_GT(solver.value("gnss_fixes", 0), 0);
  EXPECT_EQ(solver.value("fixes", -1), 0);  // no pose fix was sent
}

// A sortie played again sends a fix of the same stamp as the play before, which the pose solver's
// status already showed: play took that for the new fix and sent frames the old fix then began,
// until the new one arrived and restarted the tracker in the middle of the play (bench/malformed's
// control: 8 of 76 plays parted from the first, one in twenty lost a frame). Each play now waits
// for the pose solver's count of fixes, and ignores estimates of frames it did not send, so every
// play is the first one again, bit for bit.
TEST_F(Mesh, ASortiePlayedAgainAndAgainLocalizesTheSameEachTime) {
  StartMesh();
  const fs::path sortie = Sortie("sortie_01");
  constexpr int kPlays = 4;
  std::vector<std::string> trajectories;
  for (int i = 0; i < kPlays; ++i) {
    const fs::path tum = run_ / ("play_" + std::to_string(i) + ".tum");
    const nlohmann::json played = Json(Play(sortie, "--step --trajectory " + ShellQuote(tum.string())), "play");
    EXPECT_EQ(played["estimates"], played["frames"]) << "play " << i;
    EXPECT_EQ(played["foreign_estimates"], 0) << "play " << i;
    std::ifstream in(tum);
    trajectories.emplace_back(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    ASSERT_FALSE(trajectories.back().empty());
    EXPECT_EQ(trajectories.back(), trajectories.front()) << "play " << i << " parted from the first";
  }
  nlohmann::json solver;
  for (int attempt = 0; attempt < 10; ++attempt) {  // statuses every 0.2 s: the newest may lag
    solver = Details().value("pose-solver-car-1", nlohmann::json::object());
    if (solver.value("fixes", 0) == kPlays) break;
  }
  EXPECT_EQ(solver.value("fixes", 0), kPlays);
  EXPECT_EQ(solver.value("sorties", 0), kPlays);
  EXPECT_EQ(solver.value("abandoned", -1), 0) << "a fix restarted the tracker in the middle of a play";
  EXPECT_EQ(solver.value("odometry_gaps", -1), 0);
}

// In real time nothing waits for the pose solver: a late selection or a frame dropped from the
// queue changes a prior. The RMS may then differ a little (5 %: a few frames of the 188 with a
// prior from one more frame of dead-reckoning), and the localized count by at most 1 %.
TEST_F(Mesh, OnlineInRealTimeLocalizesLikeOffline) {
  StartMesh();
  const fs::path sortie = Sortie("sortie_01");
  const nlohmann::json online = Json(Play(sortie, "--rate 1"), "play");
  const nlohmann::json offline = Localize(sortie);
  const double localized = online["localized"].get<double>(), reference = offline["localized"].get<double>();
  EXPECT_GE(localized, 0.99 * reference);
  EXPECT_NEAR(online["rms_gt_m"].get<double>(), offline["rms_gt_m"].get<double>(),
              0.05 * offline["rms_gt_m"].get<double>());
  // 12.5 Hz: the selections of 188 frames over the sortie's 15 s.
  EXPECT_GT(online["downlink_bytes_per_s"].get<double>(), 0.0);
}

// A service killed in the middle of a run: the selector comes back (a new process, as launch
// restarts it), gets the map again from the store, and the vehicle localizes again.
TEST_F(Mesh, AKilledSelectorIsReplacedAndTheVehicleLocalizesAgain) {
  StartMesh();
  ServiceProcess& selector = *processes_[1];
  selector.Kill();
  Start("landmark-selector", "landmark-selector-2", "ranking: frank\nsr: 0.2");
  const nlohmann::json online = Json(Play(Sortie("sortie_01"), "--step"), "play");
  EXPECT_EQ(online["localized"], online["iterations"]);
}

}  // namespace
}  // namespace perennial

namespace perennial {
namespace {

// A service with bad options says what is wrong, names the field, and exits 2 (launch then backs
// off instead of restarting it in a loop); nothing is started.
TEST(ServiceOptions, BadOptionsNameTheFieldAndExitWithTwo) {
  const fs::path dir = testing::TempDir("service_options");
  const auto run = [&](const std::string& service, const std::string& options) {
    const fs::path file = dir / "options.yaml";
    std::ofstream(file) << options << "\n";
    return RunCommand(ShellQuote((testing::BinDir() / ("perennial-" + service)).string()) + " --options " +
                      ShellQuote(file.string()) + " --tag options-" + std::to_string(::getpid()));
  };
  const auto unknown = run("landmark-selector", "rankin: frank");
  EXPECT_EQ(unknown.exit_code, 2);
  EXPECT_NE(unknown.err.find("rankin is an unknown field"), std::string::npos) << unknown.err;
  const auto partitions = run("landmark-selector", "partitions: [{a: 1}]");
  EXPECT_EQ(partitions.exit_code, 2);
  EXPECT_NE(partitions.err.find("partitions must list partition names"), std::string::npos) << partitions.err;
  const auto ingest_partitions = run("ingest", "partitions: [{a: 1}]");
  EXPECT_EQ(ingest_partitions.exit_code, 2);
  EXPECT_NE(ingest_partitions.err.find("partitions must list partition names"), std::string::npos)
      << ingest_partitions.err;
  const auto lease = run("landmark-selector", "pool: cloud\npool_lease_s: 0");
  EXPECT_EQ(lease.exit_code, 2);
  EXPECT_NE(lease.err.find("pool_lease_s = 0 is out of range"), std::string::npos) << lease.err;
  const auto ratio = run("landmark-selector", "sr: 1.5");
  EXPECT_EQ(ratio.exit_code, 2);
  EXPECT_NE(ratio.err.find("sr = 1.5 is out of range"), std::string::npos) << ratio.err;
  const auto vehicle = run("pose-solver", "selection_timeout_ms: 100");
  EXPECT_EQ(vehicle.exit_code, 2);
  EXPECT_NE(vehicle.err.find("vehicle"), std::string::npos) << vehicle.err;
  const auto not_yaml = run("odometry", "vehicle: [unclosed");
  EXPECT_NE(not_yaml.exit_code, 0);
  EXPECT_NE(not_yaml.err.find("not valid YAML"), std::string::npos) << not_yaml.err;
  fs::remove_all(dir);
}

// The commands that talk to the mesh take --dds as the services do: a profile name or a Cyclone
// DDS configuration file, which they read (it was taken for a profile name and refused).
TEST(MeshCommands, DdsTakesAConfigurationFileAndAMissingOneIsAClearError) {
  const std::string tag = " --tag dds-file-" + std::to_string(::getpid());
  const fs::path file = testing::SourceDir() / "deploy" / "cyclonedds" / "loopback.xml";
  const auto read = RunCommand(Bin() + " status --dds " + ShellQuote(file.string()) + tag);
  EXPECT_EQ(read.exit_code, 0) << read.err;
  EXPECT_NO_THROW(nlohmann::json::parse(read.out)) << read.out;
  const auto missing = RunCommand(Bin() + " status --dds /nonexistent/perennial.xml" + tag);
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_NE(missing.err.find("cannot read /nonexistent/perennial.xml"), std::string::npos) << missing.err;
}

}  // namespace
}  // namespace perennial
