// Record and replay through the mesh on loopback: `perennial record` captures a vehicle's topics
// while `perennial play --step` drives a running mesh, `perennial replay --step` puts the
// recorded sensor bytes into a fresh mesh, and the fresh mesh gives the recorded pose estimates.
// Each run has a discovery tag of its own, so concurrent tests never see each other.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "mesh_process.h"
#include "perennial/dds/topics.h"
#include "perennial/io/recording.h"
#include "perennial/msg/messages_localization.h"
#include "perennial/msg/messages_testing.h"
#include "perennial/testing/child_process.h"
#include "perennial/testing/command.h"
#include "perennial/testing/data.h"
#include "perennial/testing/mcap_js.h"
#include "perennial/testing/suite_set_up.h"

namespace perennial {
namespace {

namespace fs = std::filesystem;
using std::chrono::seconds;
using testing::ChildProcess;
using testing::RunCommand;
using testing::ServiceProcess;
using testing::ShellQuote;

constexpr std::string_view kPoseChannel = "vehicle/car-1/perennial/localization/pose";

nlohmann::json Json(const testing::CommandResult& r, const std::string& what) { return testing::CommandJson(r, what); }

// `perennial record` in the background, stopped by a signal as a user stops it.
class Recorder {
 public:
  Recorder(const fs::path& out, const std::string& tag, const std::vector<std::string>& flags) : out_(out) {
    std::vector<std::string> argv = {testing::PerennialBin().string(), "record", "--out", out.string(), "--tag", tag};
    argv.insert(argv.end(), flags.begin(), flags.end());
    process_ = std::make_unique<ChildProcess>(argv);
    // Its readers exist once it says so; the writers it records are discovered while the mesh
    // gets ready (a selector holding the map takes longer than discovery on loopback).
    if (!process_->WaitFor([&] { return process_->err().find("recording into") != std::string::npos; },
                           std::chrono::seconds(20))) {
      throw std::runtime_error("perennial record did not start: " + process_->err());
    }
  }
  // SIGINT, then its summary; the recording is then complete.
  nlohmann::json Stop(int signal = SIGINT) {
    process_->Signal(signal);
    const std::optional<int> code = process_->WaitExit(std::chrono::seconds(20));
    if (code != 0) throw std::runtime_error("perennial record did not end cleanly: " + process_->err());
    return nlohmann::json::parse(process_->out());
  }
  ChildProcess& process() { return *process_; }

 private:
  fs::path out_;
  std::unique_ptr<ChildProcess> process_;
};

std::string Bin() { return ShellQuote(testing::PerennialBin().string()); }

// Discovery/Tag of one run (at most 64 characters).
std::string NewTag() {
  static int runs = 0;
  return "replay-" + std::to_string(::getpid()) + "-" + std::to_string(++runs);
}

std::map<int64_t, msg::PoseEstimate> PoseEstimates(const fs::path& file) {
  io::McapReader reader = io::McapReader::Open(file);
  std::map<int64_t, msg::PoseEstimate> out;
  for (msg::PoseEstimate& e : io::ReadTopic<msg::PoseEstimate>(reader, kPoseChannel)) out[e.header.stamp_ns] = e;
  return out;
}

// The quick scenario and its midday map, made once per test process.
class Replay : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { set_up_.Run(&Prepare); }
  static void Prepare() {
    dir_ = new fs::path(fs::temp_directory_path() / ("perennial_replay_" + std::to_string(::getpid())));
    fs::remove_all(*dir_);
    fs::create_directories(*dir_);
    Json(RunCommand(Bin() + " simulate --scenario quick --seed 1 --quiet --out " + ShellQuote((*dir_ / "sim").string())),
         "simulate");
    for (const auto& e : fs::directory_iterator(*dir_ / "sim")) {
      if (e.path().filename().string().rfind("sortie_01", 0) == 0) *sortie_ = e.path();
    }
    Json(RunCommand(Bin() + " map build --sortie " + ShellQuote((*dir_ / "sim").string()) + "/sortie_00_*.mcap" +
                    " --poses ground-truth --frames ::2 --quiet --out " + ShellQuote((*dir_ / "map.db").string())),
         "map build");
  }
  static void TearDownTestSuite() {
    fs::remove_all(*dir_);
    delete dir_;
  }
  void SetUp() override { set_up_.Check(); }
  void TearDown() override {
    if (HasFailure()) {
      for (const auto& p : processes_) std::fprintf(stderr, "---- %s\n", p->Log().c_str());
    }
    processes_.clear();
  }

  // Map store, selector (f_rank, sr = 0.2), odometry and pose solver of car-1 on a fresh copy of
  // the map, in `run`.
  void StartMesh(const std::string& tag, const fs::path& run) {
    fs::create_directories(run);
    fs::copy_file(*dir_ / "map.db", run / "map.db");
    const auto start = [&](const std::string& service, const std::string& name, const std::string& options) {
      processes_.push_back(std::make_unique<ServiceProcess>(testing::BinDir(), service, name, options, tag, run));
    };
    start("map-store", "map-store", "map: " + (run / "map.db").string());
    start("landmark-selector", "landmark-selector", "ranking: frank\nsr: 0.2");
    start("odometry", "odometry-car-1", "vehicle: car-1");
    start("pose-solver", "pose-solver-car-1", "vehicle: car-1");
  }
  void StopMesh() {
    for (auto& p : processes_) EXPECT_EQ(p->Stop(), 0) << p->Log();
    processes_.clear();
  }

  static testing::SuiteSetUp set_up_;
  static fs::path* dir_;
  static fs::path* sortie_;
  std::vector<std::unique_ptr<ServiceProcess>> processes_;
};
testing::SuiteSetUp Replay::set_up_;
fs::path* Replay::dir_ = nullptr;
fs::path* Replay::sortie_ = new fs::path;

// Why the estimates are equal, not close: the fresh mesh runs the same service code on a copy of
// the same map, the replay gives it the very bytes the first one got (the recorded CDR, not a
// re-encoding: every double as it was), in the order they were published, and --step serializes
// the exchange so that no timing enters the computation. Equal inputs give equal doubles. The one
// field left out is solve_seconds, the pose solver's own wall-clock measure of its solve.
TEST_F(Replay, ReplayedSensorsGiveTheRecordedPoseEstimates) {
  const fs::path run = *dir_ / "replay";
  const std::string tag1 = NewTag();
  StartMesh(tag1, run / "mesh1");
  Recorder recorder1(run / "recorded.mcap", tag1, {"--vehicle", "car-1"});
  const nlohmann::json played =
      Json(RunCommand(Bin() + " play --sortie " + ShellQuote(sortie_->string()) +
                      " --vehicle car-1 --step --quiet --wait 60 --tag " + tag1),
           "play");
  const nlohmann::json recorded = recorder1.Stop();
  StopMesh();
  ASSERT_EQ(played["estimates"], played["frames"]);
  const uint64_t frames = played["frames"].get<uint64_t>();
  EXPECT_EQ(recorded["stopped_by"], "SIGINT");
  EXPECT_EQ(recorded["topics"]["perennial/vehicle/features"].get<uint64_t>(), frames);
  EXPECT_EQ(recorded["topics"]["perennial/localization/pose"].get<uint64_t>(), frames);
  EXPECT_EQ(recorded["topics"]["perennial/vehicle/fix"].get<uint64_t>(), 1u);
  EXPECT_GT(recorded["topics"]["perennial/vehicle/gnss"].get<uint64_t>(), 0u);  // the receiver's fixes
  EXPECT_EQ(recorded["topics"]["perennial/vehicle/rig"].get<uint64_t>(), 1u);

  // The file is complete and indexed, and our reader counts what the recorder wrote.
  const nlohmann::json info =
      Json(RunCommand(Bin() + " mcap info " + ShellQuote((run / "recorded.mcap").string())), "mcap info");
  EXPECT_EQ(info["messages"], recorded["messages"]);
  for (const auto& channel : info["channels"]) {
    EXPECT_EQ(channel["schema_encoding"], "omgidl");
    EXPECT_EQ(channel["message_encoding"], "cdr");
  }

  const std::string tag2 = NewTag();
  StartMesh(tag2, run / "mesh2");
  Recorder recorder2(run / "replayed.mcap", tag2, {"--topic", "perennial/localization/pose"});
  const nlohmann::json replayed =
      Json(RunCommand(Bin() + " replay " + ShellQuote((run / "recorded.mcap").string()) +
                      " --step --quiet --wait 60 --tag " + tag2),
           "replay");
  recorder2.Stop();
  StopMesh();
  // The sensors, and only them, went out as recorded.
  EXPECT_EQ(replayed["estimates"].get<uint64_t>(), frames);
  EXPECT_EQ(replayed["frames"].get<uint64_t>(), frames);
  const nlohmann::json& published = replayed["published"];
  EXPECT_EQ(published.size(), 5u) << published.dump();  // rig, fix, GNSS fixes, wheel odometry, features
  EXPECT_EQ(published["vehicle/car-1/perennial/vehicle/gnss"], recorded["topics"]["perennial/vehicle/gnss"]);
  EXPECT_EQ(published["vehicle/car-1/perennial/vehicle/features"].get<uint64_t>(), frames);
  EXPECT_EQ(published["vehicle/car-1/perennial/vehicle/wheel_odometry"],
            recorded["topics"]["perennial/vehicle/wheel_odometry"]);
  EXPECT_EQ(replayed["localization"]["rms_prior_m"].get<double>(), played["rms_prior_m"].get<double>());

  const std::map<int64_t, msg::PoseEstimate> before = PoseEstimates(run / "recorded.mcap");
  const std::map<int64_t, msg::PoseEstimate> after = PoseEstimates(run / "replayed.mcap");
  ASSERT_EQ(before.size(), frames);
  ASSERT_EQ(after.size(), frames);
  size_t localized = 0;
  for (const auto& [stamp, a] : before) {
    const auto it = after.find(stamp);
    ASSERT_NE(it, after.end()) << "no replayed estimate of stamp " << stamp;
    msg::PoseEstimate b = it->second;
    EXPECT_EQ(b.map_from_body.position, a.map_from_body.position) << stamp;
    EXPECT_EQ(b.inlier_count, a.inlier_count) << stamp;
    b.solve_seconds = a.solve_seconds;  // a duration measured by the solver, not a result
    EXPECT_TRUE(b == a) << "the estimate of stamp " << stamp << " differs in a field";
    localized += a.localized ? 1 : 0;
  }
  EXPECT_GT(localized, frames * 9 / 10);  // a run that localizes, not equal failures
}

// A recording's bytes published by hand (rig and feature frames of car-7), recorded, stopped
// by SIGTERM: the path of the small recordings below.
fs::path RecordExample(const fs::path& dir, const std::string& tag, nlohmann::json* summary) {
  const fs::path file = dir / "example.mcap";
  Recorder recorder(file, tag,
                    {"--vehicle", "car-7", "--topic", "perennial/vehicle/rig", "--topic", "perennial/vehicle/features"});
  dds::DomainOptions options;
  options.tag = tag;
  const dds::Domain domain(options);
  const dds::Participant participant(domain);
  const dds::Topic<msg::RigDescription> rig_topic(participant, dds::topics::kRig);
  const dds::Topic<msg::FeatureFrame> features_topic(participant, dds::topics::kFeatures);
  // The frames' writer is announced before the rig's (discovery is in order), so once the
  // recorder acknowledged a rig it knows the frames' writer too: before that, a best-effort frame
  // that reaches it from a writer it has not discovered yet is dropped (a writer that sees the
  // reader matched does not mean the reader sees the writer).
  dds::Writer<msg::FeatureFrame> features(participant, features_topic, dds::VehiclePartition("car-7"));
  dds::Writer<msg::RigDescription> rig(participant, rig_topic, dds::VehiclePartition("car-7"));
  EXPECT_TRUE(rig.WaitForReaders(1, seconds(20)));
  EXPECT_TRUE(features.WaitForReaders(1, seconds(20)));
  rig.Write(msg::testing::ExampleRig("car-7"));
  EXPECT_EQ(dds_wait_for_acks(rig.handle(), DDS_SECS(20)), DDS_RETCODE_OK);
  for (uint64_t k = 0; k < 20; ++k) {
    msg::FeatureFrame f = msg::testing::ExampleFeatureFrame(50, k);
    f.vehicle_id = "car-7";
    f.header.stamp_ns = 1'000'000'000 + static_cast<int64_t>(k) * 80'000'000;
    features.Write(f);
  }
  // The rig again, last: once the recorder acknowledged it, the best-effort frames sent before it
  // have reached the recorder too (all of them, unless loopback dropped one; the checks compare
  // with the recorder's own count).
  rig.Write(msg::testing::ExampleRig("car-7"));
  EXPECT_EQ(dds_wait_for_acks(rig.handle(), DDS_SECS(20)), DDS_RETCODE_OK);
  *summary = recorder.Stop(SIGTERM);
  return file;
}

// A recording cut short (a copy truncated, a recorder killed before it finished) is refused by
// replay, naming the file and the damage, with exit code 1; the complete one replays.
TEST(Recording, ACutShortRecordingIsRefused) {
  const fs::path dir = testing::TempDir("replay_cut");
  nlohmann::json summary;
  const fs::path file = RecordExample(dir, NewTag(), &summary);
  EXPECT_EQ(summary["stopped_by"], "SIGTERM");
  EXPECT_EQ(summary["topics"]["perennial/vehicle/rig"], 2);
  EXPECT_GT(summary["topics"]["perennial/vehicle/features"].get<int>(), 0);

  const auto replay = [&](const fs::path& f) {
    return RunCommand(Bin() + " replay " + ShellQuote(f.string()) + " --topic perennial/vehicle/rig --quiet --tag " +
                      NewTag());
  };
  const testing::CommandResult whole = replay(file);
  ASSERT_EQ(whole.exit_code, 0) << whole.err;
  EXPECT_EQ(nlohmann::json::parse(whole.out)["published"]["vehicle/car-7/perennial/vehicle/rig"], 2);

  const fs::path cut = dir / "cut.mcap";
  fs::copy_file(file, cut);
  fs::resize_file(cut, fs::file_size(file) * 2 / 3);
  const testing::CommandResult refused = replay(cut);
  EXPECT_EQ(refused.exit_code, 1);
  EXPECT_NE(refused.err.find("perennial: error: " + cut.string() + " is incomplete: the recording was cut short"),
            std::string::npos)
      << refused.err;
  EXPECT_EQ(refused.out, "");

  // A recorder killed outright leaves its unfinished .tmp, never a complete-looking file, and the
  // .tmp (here without a chunk yet) is refused as well.
  const fs::path killed = dir / "killed.mcap";
  Recorder recorder(killed, NewTag(), {"--topic", "perennial/vehicle/rig"});
  recorder.process().Signal(SIGKILL);
  recorder.process().WaitExit(std::chrono::seconds(10));
  EXPECT_FALSE(fs::exists(killed));
  const fs::path tmp = killed.string() + ".tmp";
  const testing::CommandResult unfinished = replay(tmp);
  EXPECT_EQ(unfinished.exit_code, 1);
  EXPECT_NE(unfinished.err.find("perennial: error: " + tmp.string() + ": not an MCAP file"), std::string::npos)
      << unfinished.err;
  fs::remove_all(dir);
}

// What `perennial record` writes reads in the reference TypeScript MCAP reader, and Foxglove's
// OMG IDL decoder decodes the raw CDR of its channels to the messages that were sent.
TEST(Recording, ReadsWithTheReferenceReader) {
  const testing::McapJsTool tool = testing::FindMcapJsTool();
  if (!tool.missing.empty()) GTEST_SKIP() << tool.missing;
  const fs::path dir = testing::TempDir("replay_js");
  nlohmann::json summary;
  const fs::path file = RecordExample(dir, NewTag(), &summary);
  const nlohmann::json doc = testing::DumpWithReferenceReader(tool, file);
  ASSERT_TRUE(doc.is_object());
  EXPECT_TRUE(doc["stream"]["done"].get<bool>());
  const std::string features = "vehicle/car-7/perennial/vehicle/features";
  EXPECT_EQ(doc["indexed"]["counts"][features], summary["topics"]["perennial/vehicle/features"]);
  EXPECT_EQ(doc["stream"]["counts"][features], summary["topics"]["perennial/vehicle/features"]);
  bool described = false;
  for (const auto& c : doc["channels"]) {
    if (c["topic"] != features) continue;
    described = true;
    EXPECT_EQ(c["metadata"]["dds.topic"], "perennial/vehicle/features");
    EXPECT_EQ(c["metadata"]["dds.type"], "perennial::msg::FeatureFrame");
    EXPECT_EQ(c["metadata"]["dds.partitions"], "[\"vehicle/car-7\"]");
    EXPECT_EQ(c["metadata"]["perennial.qos"], "stream");
  }
  EXPECT_TRUE(described);
  size_t decoded = 0;
  for (const auto& m : doc["indexed"]["messages"]) {
    if (m["topic"] != features) continue;
    const auto& f = m["decoded"];
    EXPECT_EQ(f["vehicle_id"], "car-7");
    // 64-bit integers come as decimal strings (dump.mjs: JSON has no 64-bit integers).
    const int64_t k = std::stoll(f["frame_index"].get<std::string>());
    EXPECT_EQ(f["header"]["stamp_ns"], std::to_string(1'000'000'000 + k * 80'000'000));
    ++decoded;
  }
  EXPECT_EQ(decoded, summary["topics"]["perennial/vehicle/features"].get<size_t>());
  fs::remove_all(dir);
}

}  // namespace
}  // namespace perennial
