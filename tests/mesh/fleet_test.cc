// The fleet's cloud side (issue 11).
//
// Selectors scale by instances: two landmark selectors in one pool share two vehicles
// that drive at once (each vehicle's odometry and pose solver, `perennial play` in real time);
// one selector is killed with SIGKILL mid-sortie and stays dead (launch's back-off outlasts the
// sortie). Its vehicle moves to the other selector when the dead one's lease runs out, without
// losing track for more than the frames of the first wait for an answer; the other vehicle,
// whose selector lived, loses nothing.
//
// Ingests scale by instances too: two ingest processes, each taking the vehicles of its
// partition, ingest four returned sorties of two vehicles at once; the map store serializes their
// commits, and the final map is the one `perennial ingest` makes of the same sorties in the order
// the store committed them.
#include <future>
#include <map>
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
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
#include "perennial/map/map_store.h"
#include "perennial/common/pool.h"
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

// Per frame of a play's --out: localized or not (a frame without an estimate is lost).
std::vector<bool> LocalizedPerFrame(const fs::path& play_out) {
  const nlohmann::json doc = nlohmann::json::parse(std::ifstream(play_out));
  std::vector<bool> localized(doc.at("iterations").get<size_t>(), false);
  for (const nlohmann::json& r : doc.at("records")) localized.at(r.at("frame").get<size_t>()) = r.at("localized").get<bool>();
  return localized;
}

size_t Lost(const std::vector<bool>& localized) {
  size_t lost = 0;
  for (const bool l : localized) lost += l ? 0 : 1;
  return lost;
}

TEST(Fleet, AKilledSelectorsVehiclesMoveToTheOtherSelectorOfThePool) {
  const std::string tag = "fleet-" + std::to_string(::getpid());
  const fs::path dir = testing::TempDir("mesh_fleet");
  const std::string bin = testing::PerennialBin().string();
  const std::vector<fs::path> sorties = testing::SimulateQuick(dir / "sim");
  ASSERT_GE(sorties.size(), 2u);
  const fs::path afternoon = sorties[1];
  const auto build = RunCommand(ShellQuote(bin) + " map build --sortie " + ShellQuote(sorties[0].string()) +
                                " --poses ground-truth --frames ::2 --quiet --out " + ShellQuote((dir / "map.db").string()));
  ASSERT_EQ(build.exit_code, 0) << build.err;

  // Two vehicles that the pool splits: car-1 and the first car-<k> the other selector owns (the
  // owners follow from the names alone, as every member computes them).
  const std::string a = "landmark-selector-a", b = "landmark-selector-b";
  Pool pool(a, 1'000'000'000);
  pool.SetSelfServing(true);
  pool.Announce(b, true, 0);
  const std::string first = "car-1", first_owner = pool.Owner(first, 0);
  std::string second;
  for (int k = 2; k < 100 && second.empty(); ++k) {
    if (pool.Owner("car-" + std::to_string(k), 0) != first_owner) second = "car-" + std::to_string(k);
  }
  ASSERT_FALSE(second.empty());
  const std::string survivor = first_owner == a ? b : a;

  std::ostringstream yaml;
  // The back-off keeps a killed selector dead for the rest of the sortie (its vehicles must move).
  yaml << "dds: {profile: loopback}\n"
          "restart: {initial_backoff_s: 120, max_backoff_s: 120, reset_after_s: 30}\n"
          "services:\n"
          "  - name: map-store\n";
  for (const std::string& s : {a, b}) {
    yaml << "  - name: " << s << "\n    service: landmark-selector\n    options: {ranking: frank, sr: 0.2, pool: cloud}\n";
  }
  for (const std::string& v : {first, second}) {
    yaml << "  - name: odometry-" << v << "\n    service: odometry\n    options: {vehicle: " << v << "}\n"
         << "  - name: pose-solver-" << v << "\n    service: pose-solver\n    options: {vehicle: " << v << "}\n";
  }
  std::ofstream(dir / "fleet.yaml") << yaml.str();
  testing::LaunchedMesh mesh(dir / "fleet.yaml", dir / "map.db", tag, dir);
  ASSERT_EQ(mesh.ready().exit_code, 0) << mesh.ready().err;
  ChildProcess& launch = mesh.process();

  dds::DomainOptions options;
  options.tag = tag;
  const dds::Domain domain(options);
  const dds::Participant participant(domain);
  const dds::Topic<msg::PoseEstimate> pose_topic(participant, dds::topics::kPoseEstimate);
  dds::Reader<msg::PoseEstimate> poses(participant, pose_topic, dds::VehiclePartition(first));
  const dds::Topic<msg::ServiceStatus> status_topic(participant, dds::topics::kServiceStatus);
  dds::Reader<msg::ServiceStatus> statuses(participant, status_topic);
  // The selections a selector's status counts for a vehicle (0 when it never answered it).
  const auto selections_of = [&](const std::string& selector, const std::string& vehicle) {
    uint64_t n = 0;
    for (const msg::ServiceStatus& s : statuses.Read()) {
      if (s.name != selector) continue;
      const auto detail = nlohmann::json::parse(s.detail_json, nullptr, false);
      if (!detail.is_discarded() && detail.contains("vehicles") && detail["vehicles"].contains(vehicle)) {
        n = detail["vehicles"][vehicle].value("selections", uint64_t{0});
      }
    }
    return n;
  };

  // The members must have heard each other before the vehicles start: until then a member alone
  // answers every vehicle, and on a loaded machine that can last past frame 20 (CI of 866fe21:
  // the survivor answered car-1's first 45 requests). Statuses come once a second.
  const auto members_heard = [&](const std::string& selector) {
    size_t n = 0;
    for (const msg::ServiceStatus& s : statuses.Read()) {
      if (s.name != selector) continue;
      const auto detail = nlohmann::json::parse(s.detail_json, nullptr, false);
      if (!detail.is_discarded() && detail.contains("pool_members")) n = detail["pool_members"].size();
    }
    return n;
  };
  const auto heard_by = Clock::now() + std::chrono::seconds(30);
  while ((members_heard(a) < 2 || members_heard(b) < 2) && Clock::now() < heard_by) {
    statuses.WaitForData(std::chrono::milliseconds(200));
  }
  ASSERT_EQ(members_heard(a), 2u) << "selector a did not hear b";
  ASSERT_EQ(members_heard(b), 2u) << "selector b did not hear a";

  const fs::path out1 = dir / "play1.json", out2 = dir / "play2.json";
  ChildProcess play1({bin, "play", "--sortie", afternoon.string(), "--vehicle", first, "--rate", "1", "--quiet", "--wait",
                      "60", "--tag", tag, "--out", out1.string()});
  ChildProcess play2({bin, "play", "--sortie", afternoon.string(), "--vehicle", second, "--rate", "1", "--quiet", "--wait",
                      "60", "--tag", tag, "--out", out2.string()});
  uint64_t last_frame = 0;
  const auto wait_for_frame = [&](uint64_t frame) {
    const auto deadline = Clock::now() + std::chrono::seconds(60);
    while (last_frame < frame && Clock::now() < deadline) {
      for (const msg::PoseEstimate& p : poses.Take()) last_frame = std::max(last_frame, p.frame_index);
      launch.WaitFor([] { return false; }, std::chrono::milliseconds(50));
    }
    return last_frame >= frame;
  };
  // Each vehicle is served by its owner only, once the members heard each other (until then a
  // member alone answers every vehicle: a second answer to a request is dropped by the vehicle).
  // Statuses come once a second: the counts of frame 20 and of frame 50 are 2.4 s apart.
  ASSERT_TRUE(wait_for_frame(20)) << play1.err();
  const uint64_t owner_first = selections_of(first_owner, first), survivor_first = selections_of(survivor, first);
  const uint64_t owner_second = selections_of(first_owner, second), survivor_second = selections_of(survivor, second);
  ASSERT_TRUE(wait_for_frame(50)) << play1.err();
  EXPECT_GT(selections_of(first_owner, first), owner_first);
  EXPECT_EQ(selections_of(survivor, first), survivor_first);
  EXPECT_GT(selections_of(survivor, second), survivor_second);
  EXPECT_EQ(selections_of(first_owner, second), owner_second);

  const int victim = testing::LaunchedPid(launch.out(), first_owner);
  ASSERT_GT(victim, 0) << launch.out();
  ASSERT_EQ(::kill(victim, SIGKILL), 0);
  const uint64_t killed_at = last_frame;
  for (ChildProcess* play : {&play1, &play2}) {
    const auto end = Clock::now() + std::chrono::seconds(120);
    while (play->WaitExit(std::chrono::milliseconds(50)) == std::nullopt && Clock::now() < end) {
      launch.WaitFor([] { return false; }, std::chrono::milliseconds(50));
    }
    ASSERT_EQ(play->WaitExit(std::chrono::milliseconds(0)), 0) << play->err();
  }
  // The survivor took the dead one's vehicle.
  const auto moved_by = Clock::now() + std::chrono::seconds(5);
  while (selections_of(survivor, first) <= survivor_first + 10 && Clock::now() < moved_by) {
    statuses.WaitForData(std::chrono::milliseconds(200));
  }
  EXPECT_GT(selections_of(survivor, first), survivor_first + 10) << "the vehicle of the killed selector was not taken over";

  const std::vector<bool> moved = LocalizedPerFrame(out1), stayed = LocalizedPerFrame(out2);
  size_t first_lost = moved.size(), back_at = moved.size();
  for (size_t k = 0; k < moved.size(); ++k) {
    if (!moved[k] && first_lost == moved.size()) first_lost = k;
    if (moved[k] && first_lost < moved.size() && back_at == moved.size()) back_at = k;
  }
  std::printf("%s (on %s, killed at frame %llu): %zu of %zu frames lost, from %zu, localized again at %zu; "
              "%s (on %s): %zu lost\n",
              first.c_str(), first_owner.c_str(), static_cast<unsigned long long>(killed_at), Lost(moved), moved.size(),
              first_lost, back_at, second.c_str(), survivor.c_str(), Lost(stayed));
  // The other vehicle's selector lived: it loses nothing (the loopback run localizes every frame).
  EXPECT_EQ(Lost(stayed), 0u);
  // The moved vehicle: none lost before the kill; then at most the frames of the first wait for an
  // answer (selection_timeout_ms, 1 s: 12.5 frames), since it solves on its cache until the
  // survivor, once the dead one's lease (3 s) ran out, answers it from an empty cache.
  EXPECT_GE(first_lost, killed_at);
  EXPECT_LE(Lost(moved), static_cast<size_t>(std::ceil(12.5 * 1.0)));
  EXPECT_TRUE(moved.back());
  for (const fs::path& out : {out1, out2}) {
    EXPECT_EQ(nlohmann::json::parse(std::ifstream(out)).at("false_localized").get<int>(), 0) << out;
  }
  fs::remove_all(dir);
}

// The cloud of `dir`/cloud.yaml launched; the day uploaded by car-1, then car-1's sorties 1-3
// and car-2's night at once. Returns once every upload was committed and the mesh stopped.
void UploadThroughTwoIngests(const fs::path& dir, const std::string& tag, const std::vector<fs::path>& sorties) {
  const std::string bin = testing::PerennialBin().string();
  testing::LaunchedMesh cloud(dir / "cloud.yaml", dir / "mesh.db", tag, dir);
  ASSERT_EQ(cloud.ready().exit_code, 0) << cloud.ready().err;
  ChildProcess& launch = cloud.process();
  const auto upload = [&](const fs::path& sortie, const std::string& vehicle) {
    return RunCommand(ShellQuote(bin) + " upload --quiet --sortie " + ShellQuote(sortie.string()) + " --vehicle " + vehicle +
                      " --wait 30 --timeout 600 --tag " + tag);
  };
  // The day makes the map; then car-1 returns with sorties 1, 2 and 3 (observation sessions)
  // while car-2 returns with the night (a rich session: tracked, triangulated and adjusted, it
  // takes longer, so car-1's commits usually move the map on under it and the store refuses it as
  // stale: it is prepared again, and where it lands among car-1's sessions varies from run to run).
  const auto first = upload(sorties[0], "car-1");
  ASSERT_EQ(first.exit_code, 0) << first.err;
  auto car1 = std::async(std::launch::async, [&] {
    std::vector<testing::CommandResult> r;
    for (const size_t i : {1, 2, 3}) r.push_back(upload(sorties[i], "car-1"));
    return r;
  });
  auto car2 = std::async(std::launch::async, [&] {
    std::vector<testing::CommandResult> r;
    r.push_back(upload(sorties[4], "car-2"));
    return r;
  });
  // launch's pipes are read while the uploads run (a full pipe would stall its services' logs).
  while (car1.wait_for(std::chrono::milliseconds(0)) != std::future_status::ready ||
         car2.wait_for(std::chrono::milliseconds(0)) != std::future_status::ready) {
    launch.WaitFor([] { return false; }, std::chrono::milliseconds(100));
  }
  for (auto* f : {&car1, &car2}) {
    for (const testing::CommandResult& r : f->get()) ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  // What each did: the store's commits_stale counts the night's commits refused as stale, the
  // ingest's stale_redone its preparations again (printed: they depend on timing).
  const auto after = RunCommand(ShellQuote(bin) + " status --listen 3 --tag " + tag);
  ASSERT_EQ(after.exit_code, 0) << after.err;
  const nlohmann::json services = nlohmann::json::parse(after.out);
  std::map<std::string, nlohmann::json> detail;
  for (const nlohmann::json& s : services.at("services")) detail[s.at("name").get<std::string>()] = s.at("detail");
  std::printf("map store: %s\ningest-1: %s\ningest-2: %s\n", detail["map-store"].dump().c_str(),
              detail["ingest-1"].dump().c_str(), detail["ingest-2"].dump().c_str());
  EXPECT_EQ(detail["ingest-1"].value("uploads_committed", 0), 4);
  EXPECT_EQ(detail["ingest-2"].value("uploads_committed", 0), 1);
}

TEST(Fleet, TwoIngestsAtOnceMakeTheMapOneIngestMakesInTheSameCommitOrder) {
  const std::string tag = "fleet-ingest-" + std::to_string(::getpid());
  const fs::path dir = testing::TempDir("mesh_fleet_ingest");
  const std::string bin = testing::PerennialBin().string();
  std::vector<fs::path> sorties = testing::SimulateQuick(dir / "sim");
  ASSERT_GE(sorties.size(), 5u);
  sorties.resize(5);  // the day that makes the map, three observation sessions, the night (rich)

  // No budget: a summarization after each rich session would be one more commit whose place
  // among the other ingest's commits the test cannot choose.
  std::ofstream(dir / "cloud.yaml") << "dds: {profile: loopback}\n"
                                       "services:\n"
                                       "  - name: map-store\n"
                                       "  - name: ingest-1\n"
                                       "    service: ingest\n"
                                       "    options: {partitions: [vehicle/car-1], spool: " << (dir / "spool-1").string() << "}\n"
                                       "  - name: ingest-2\n"
                                       "    service: ingest\n"
                                       "    options: {partitions: [vehicle/car-2], spool: " << (dir / "spool-2").string() << "}\n";
  UploadThroughTwoIngests(dir, tag, sorties);
  if (::testing::Test::HasFatalFailure()) return;

  const map::Map mesh = map::MapStore::Open(dir / "mesh.db", map::OpenMode::kReadOnly).Load();
  ASSERT_EQ(mesh.sessions().size(), 5u);
  // Both ingests worked at once: the store's status counted the commits, and the sessions'
  // order is the commit order. The same sorties in that order through one offline ingest:
  std::vector<std::string> order;
  for (const map::Session& session : mesh.sessions()) {
    order.push_back(session.name);
    const auto it = std::find_if(sorties.begin(), sorties.end(), [&](const fs::path& p) { return p.stem() == session.name; });
    ASSERT_NE(it, sorties.end()) << session.name;
    const auto offline = RunCommand(ShellQuote(bin) + " ingest --quiet --map " + ShellQuote((dir / "offline.db").string()) +
                                    " --sortie " + ShellQuote(it->string()));
    ASSERT_EQ(offline.exit_code, 0) << offline.err;
  }
  const map::Map single = map::MapStore::Open(dir / "offline.db", map::OpenMode::kReadOnly).Load();
  std::string sequence;
  for (const std::string& name : order) sequence += " " + name;
  std::printf("commit order:%s\n", sequence.c_str());
  EXPECT_EQ(map::FirstDifference(mesh.data(), single.data()), "");
  EXPECT_EQ(mesh.version(), single.version());
  fs::remove_all(dir);
}

}  // namespace
}  // namespace perennial
