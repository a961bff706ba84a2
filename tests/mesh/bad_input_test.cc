// Bad input to the running services: each sample is refused, counted in the service's status, and
// the service goes on serving (a vehicle localizes through it afterwards); nothing committed is
// lost. The samples are written the way a faulty peer would: through the wire types directly
// (bypassing the validation of our writers) or well-formed but wrong for the service.
#include <dds/dds.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <limits>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>

#include "mesh_process.h"
#include "perennial/dds/topics.h"
#include "perennial/testing/command.h"
#include "perennial/testing/data.h"

namespace perennial {
namespace {

namespace fs = std::filesystem;
using testing::RunCommand;
using testing::ServiceProcess;
using testing::ShellQuote;
using Clock = std::chrono::steady_clock;

std::string Bin() { return ShellQuote(testing::PerennialBin().string()); }

class BadInput : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = testing::TempDir("mesh_bad_input");
    tag_ = "bad-" + std::to_string(::getpid());
    const auto sim = RunCommand(Bin() + " simulate --scenario quick --seed 1 --quiet --out " + ShellQuote((dir_ / "sim").string()));
    ASSERT_EQ(sim.exit_code, 0) << sim.err;
    for (const auto& e : fs::directory_iterator(dir_ / "sim")) {
      const std::string f = e.path().filename().string();
      if (f.rfind("sortie_00", 0) == 0) day_ = e.path();
      if (f.rfind("sortie_01", 0) == 0) afternoon_ = e.path();
    }
    const auto build = RunCommand(Bin() + " map build --sortie " + ShellQuote(day_.string()) +
                                  " --poses ground-truth --frames ::2 --quiet --out " + ShellQuote((dir_ / "map.db").string()));
    ASSERT_EQ(build.exit_code, 0) << build.err;
    const auto path = [&](const char* n) { return (dir_ / n).string(); };
    procs_.push_back(std::make_unique<ServiceProcess>(testing::BinDir(), "map-store", "map-store", "map: " + path("map.db"), tag_, dir_));
    procs_.push_back(std::make_unique<ServiceProcess>(testing::BinDir(), "landmark-selector", "landmark-selector", "{}", tag_, dir_));
    procs_.push_back(std::make_unique<ServiceProcess>(testing::BinDir(), "odometry", "odometry-car-1", "vehicle: car-1", tag_, dir_));
    procs_.push_back(std::make_unique<ServiceProcess>(testing::BinDir(), "pose-solver", "pose-solver-car-1", "vehicle: car-1", tag_, dir_));
    dds::DomainOptions options;
    options.tag = tag_;
    domain_ = std::make_unique<dds::Domain>(options);
    participant_ = std::make_unique<dds::Participant>(*domain_);
  }
  void TearDown() override {
    if (HasFailure()) {
      for (const auto& p : procs_) std::fprintf(stderr, "---- %s\n", p->Log().c_str());
    }
    participant_.reset();
    domain_.reset();
    procs_.clear();
    fs::remove_all(dir_);
  }

  // The newest status of each service, waiting at most `timeout` until `done` holds for them.
  std::map<std::string, msg::ServiceStatus> WaitForStatus(
      const std::function<bool(const std::map<std::string, msg::ServiceStatus>&)>& done,
      std::chrono::seconds timeout = std::chrono::seconds(30)) {
    const dds::Topic<msg::ServiceStatus> topic(*participant_, dds::topics::kServiceStatus);
    dds::Reader<msg::ServiceStatus> reader(*participant_, topic);
    std::map<std::string, msg::ServiceStatus> seen;
    const auto deadline = Clock::now() + timeout;
    while (Clock::now() < deadline) {
      for (msg::ServiceStatus& s : reader.Take()) seen[s.name] = std::move(s);
      if (done(seen)) break;
      reader.WaitForData(std::chrono::milliseconds(200));
    }
    return seen;
  }

  fs::path dir_, day_, afternoon_;
  std::string tag_;
  std::vector<std::unique_ptr<ServiceProcess>> procs_;
  std::unique_ptr<dds::Domain> domain_;
  std::unique_ptr<dds::Participant> participant_;
};

uint64_t Rejected(const std::map<std::string, msg::ServiceStatus>& s, const std::string& name) {
  const auto it = s.find(name);
  return it == s.end() ? 0 : it->second.samples_rejected;
}

TEST_F(BadInput, EveryServiceRefusesCountsAndKeepsServing) {
  const dds::Partitions car = dds::VehiclePartition("car-1");
  // Wait until the selector holds the map, so that what follows reaches running services.
  WaitForStatus([](const auto& s) {
    const auto it = s.find("landmark-selector");
    return it != s.end() && it->second.detail_json.find("\"map_version\":1") != std::string::npos;
  });

  // 1. A request with a NaN prior, written as the wire type (our Writer would refuse it).
  const dds::Topic<msg::LocalizationRequest> request_topic(*participant_, dds::topics::kLocalizationRequest);
  dds::Writer<msg::LocalizationRequest> requests(*participant_, request_topic, car);
  ASSERT_TRUE(requests.WaitForReaders(1, std::chrono::seconds(30)));  // the selector
  {
    msg::LocalizationRequest good;
    good.vehicle_id = "car-1";
    good.request_id = 1000000;
    good.has_prior = true;
    dds::BorrowArena arena;
    perennial_msg_LocalizationRequest sample{};
    dds::TopicTraits<msg::LocalizationRequest>::ToC(good, &sample, &arena);
    sample.prior_map_from_body.position.x = std::numeric_limits<double>::quiet_NaN();
    ASSERT_GE(dds_write(requests.handle(), &sample), 0);
  }
  // 2. A selection for vehicle car-1 that answers no request of its pose solver.
  const dds::Topic<msg::LandmarkSelection> selection_topic(*participant_, dds::topics::kLandmarkSelection);
  dds::Writer<msg::LandmarkSelection> selections(*participant_, selection_topic, car);
  msg::LandmarkSelection stray;
  stray.vehicle_id = "car-1";
  stray.request_id = 77;
  stray.status = "nothing";
  ASSERT_TRUE(selections.WaitForReaders(1, std::chrono::seconds(30)));
  selections.Write(stray);
  // 3. A feature frame of another vehicle in car-1's partition.
  const dds::Topic<msg::FeatureFrame> features_topic(*participant_, dds::topics::kFeatures);
  dds::Writer<msg::FeatureFrame> features(*participant_, features_topic, car);
  msg::FeatureFrame foreign;
  foreign.vehicle_id = "car-9";
  foreign.header.stamp_ns = 1;
  ASSERT_TRUE(features.WaitForReaders(1, std::chrono::seconds(30)));
  // 4. Wheel odometry with a NaN motion, written as the wire type, and the foreign frame.
  const dds::Topic<msg::WheelOdometry> wheel_topic(*participant_, dds::topics::kWheelOdometry);
  dds::Writer<msg::WheelOdometry> wheel(*participant_, wheel_topic, car);
  ASSERT_TRUE(wheel.WaitForReaders(1, std::chrono::seconds(30)));
  {
    msg::WheelOdometry m;
    m.vehicle_id = "car-1";
    m.start_stamp_ns = 100;
    m.header.stamp_ns = 200;
    dds::BorrowArena arena;
    perennial_msg_WheelOdometry sample{};
    dds::TopicTraits<msg::WheelOdometry>::ToC(m, &sample, &arena);
    sample.previous_from_current.position.y = std::numeric_limits<double>::quiet_NaN();
    // Best effort: a sample sent before the reader has matched this writer is dropped, so the
    // bad stream samples go out until the services have counted them (bounded).
    for (int attempt = 0; attempt < 60; ++attempt) {
      ASSERT_GE(dds_write(wheel.handle(), &sample), 0);
      features.Write(foreign);
      const auto s = WaitForStatus(
          [](const auto& st) { return Rejected(st, "odometry-car-1") >= 1 && Rejected(st, "pose-solver-car-1") >= 2; },
          std::chrono::seconds(1));
      if (Rejected(s, "odometry-car-1") >= 1 && Rejected(s, "pose-solver-car-1") >= 2) break;
    }
  }
  // 5. A commit whose only chunk fails its checksum, and a map request for another map.
  const dds::Topic<msg::CommitRequest> commit_topic(*participant_, dds::topics::kMapCommit);
  dds::Writer<msg::CommitRequest> commits(*participant_, commit_topic);
  msg::CommitRequest commit;
  commit.commit_id = "bad-1";
  commit.sender = "test";
  commit.map_id = "map";
  commit.payload.count = 1;
  commit.payload.total_bytes = 4;
  commit.payload.data = {1, 2, 3, 4};
  commit.payload.crc32 = 12345;
  commit.payload.total_crc32 = 12345;
  ASSERT_TRUE(commits.WaitForReaders(1, std::chrono::seconds(30)));
  commits.Write(commit);

  const auto statuses = WaitForStatus([](const auto& s) {
    return Rejected(s, "landmark-selector") >= 1 && Rejected(s, "pose-solver-car-1") >= 2 &&
           Rejected(s, "odometry-car-1") >= 1 && Rejected(s, "map-store") >= 1;
  });
  EXPECT_GE(Rejected(statuses, "landmark-selector"), 1u);
  EXPECT_GE(Rejected(statuses, "pose-solver-car-1"), 2u);
  EXPECT_GE(Rejected(statuses, "odometry-car-1"), 1u);
  EXPECT_GE(Rejected(statuses, "map-store"), 1u);
  for (const auto& p : procs_) EXPECT_TRUE(p->Alive()) << p->Log();
  // Logged once per kind, with what was wrong.
  EXPECT_NE(procs_[1]->Log().find("rejected localization request"), std::string::npos) << procs_[1]->Log();
  EXPECT_NE(procs_[3]->Log().find("rejected selection"), std::string::npos) << procs_[3]->Log();

  // The mesh still serves: a vehicle localizes through it, and the map is where it was.
  const auto play = RunCommand(Bin() + " play --sortie " + ShellQuote(afternoon_.string()) +
                               " --vehicle car-1 --step --frames ::4 --quiet --wait 60 --tag " + tag_);
  ASSERT_EQ(play.exit_code, 0) << play.err;
  const nlohmann::json result = nlohmann::json::parse(play.out);
  EXPECT_EQ(result["localized"], result["iterations"]);
  const auto info = RunCommand(Bin() + " map info " + ShellQuote((dir_ / "map.db").string()));
  ASSERT_EQ(info.exit_code, 0) << info.err;
  EXPECT_EQ(nlohmann::json::parse(info.out)["version"], 1);
}

}  // namespace
}  // namespace perennial
