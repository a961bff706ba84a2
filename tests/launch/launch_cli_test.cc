// `perennial launch` end to end, with the stand-in service (stand_in_service.cc) linked as every
// perennial-<service> of a test's own --bin-dir. Every wait is on a condition with a deadline.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "perennial/testing/child_process.h"
#include "perennial/testing/command.h"
#include "perennial/testing/data.h"

#ifndef PERENNIAL_LAUNCH_STAND_IN
#error "PERENNIAL_LAUNCH_STAND_IN: the stand-in service executable (tests/launch/CMakeLists.txt)"
#endif

namespace perennial::testing {
namespace {

namespace fs = std::filesystem;
using std::chrono::seconds;
using nlohmann::json;

constexpr const char* kServices[] = {"camera-frontend", "odometry",  "pose-solver", "landmark-selector",
                                     "map-store",       "ingest",    "summarizer"};

bool Contains(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

// The JSON events launch printed on stdout (of one kind, when given).
std::vector<json> Events(const std::string& out, const std::string& kind = "") {
  std::vector<json> events;
  std::istringstream lines(out);
  for (std::string line; std::getline(lines, line);) {
    if (line.empty() || line.front() != '{') continue;
    json e = json::parse(line, nullptr, false);
    if (!e.is_discarded() && (kind.empty() || e.value("event", "") == kind)) events.push_back(e);
  }
  return events;
}

std::vector<json> EventsOf(const std::string& out, const std::string& kind, const std::string& name) {
  std::vector<json> events;
  for (const json& e : Events(out, kind)) {
    if (e.value("name", "") == name) events.push_back(e);
  }
  return events;
}

size_t Count(const std::string& text, const std::string& part) {
  size_t n = 0;
  for (size_t at = text.find(part); at != std::string::npos; at = text.find(part, at + 1)) ++n;
  return n;
}

std::string ReadText(const fs::path& path) {
  std::ifstream in(path);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

bool Gone(int pid) { return ::kill(pid, 0) != 0 && errno == ESRCH; }

std::set<int> ReadPids(const fs::path& file) {
  std::set<int> pids;
  std::ifstream in(file);
  for (int pid = 0; in >> pid;) pids.insert(pid);
  return pids;
}

class LaunchCli : public ::testing::Test {
 protected:
  void SetUp() override {
    // Not TempDir(): a parameterized test's name holds a '/', which would nest the folder.
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    std::string test = std::string(info->test_suite_name()) + "_" + info->name();
    std::replace(test.begin(), test.end(), '/', '_');
    dir_ = fs::temp_directory_path() / ("perennial_launch_" + test + "_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    bin_ = dir_ / "bin";
    fs::create_directories(bin_);
    for (const char* service : kServices) {
      fs::create_symlink(PERENNIAL_LAUNCH_STAND_IN, bin_ / (std::string("perennial-") + service));
    }
  }
  void TearDown() override {
    if (!HasFailure()) fs::remove_all(dir_);
  }

  fs::path Write(const std::string& name, const std::string& text) const {
    const fs::path p = dir_ / name;
    fs::create_directories(p.parent_path());
    std::ofstream(p) << text;
    return p;
  }
  std::vector<std::string> Argv(const fs::path& file, std::vector<std::string> extra) const {
    std::vector<std::string> argv = {PerennialBin().string(), "launch", file.string(), "--bin-dir", bin_.string(),
                                     "--run-dir", (dir_ / "run").string()};
    argv.insert(argv.end(), extra.begin(), extra.end());
    return argv;
  }
  std::unique_ptr<ChildProcess> Start(const fs::path& file, std::vector<std::string> extra = {}) const {
    return std::make_unique<ChildProcess>(Argv(file, std::move(extra)));
  }
  // Runs to completion (for refusals and dry runs).
  CommandResult Run(const fs::path& file, std::vector<std::string> extra = {}, const std::string& env = "") const {
    std::string command = env;
    for (const std::string& a : Argv(file, std::move(extra))) command.append(" ").append(ShellQuote(a));
    return RunCommand(command);
  }
  // Waits until every named child has said it is ready (its signals are set up).
  static bool WaitReady(ChildProcess& launch, const std::vector<std::string>& names) {
    return launch.WaitFor(
        [&] {
          for (const std::string& n : names) {
            if (!Contains(launch.err(), "[" + n + "] " + n + ": ready")) return false;
          }
          return true;
        },
        seconds(30));
  }
  // SIGINT or SIGTERM to launch: it must stop everything and exit 0; returns the pids it started.
  static std::vector<int> StopAndCheck(ChildProcess& launch, int signal = SIGINT) {
    launch.Signal(signal);
    const std::optional<int> code = launch.WaitExit(seconds(30));
    EXPECT_EQ(code, 0) << launch.err();
    std::vector<int> pids;
    for (const json& e : Events(launch.out(), "started")) {
      const int pid = e.at("pid").get<int>();
      pids.push_back(pid);
      EXPECT_TRUE(Gone(pid)) << e.dump() << " survived launch";
    }
    EXPECT_TRUE(Contains(launch.err(), "launch: every service stopped")) << launch.err();
    const std::vector<json> stopped = Events(launch.out(), "stopped");
    EXPECT_EQ(stopped.size(), 1u) << launch.out();
    if (!stopped.empty()) {
      EXPECT_TRUE(stopped[0].at("clean").get<bool>());
    }
    return pids;
  }

  fs::path dir_;
  fs::path bin_;
};

TEST_F(LaunchCli, ADyingChildIsRestartedWithAGrowingBackoffAndLaunchSaysSo) {
  const fs::path file = Write("flaky.yaml", R"(
restart: {initial_backoff_s: 0.1, max_backoff_s: 0.4, reset_after_s: 30}
services:
  - name: flaky
    service: odometry
    options: {exit_code: 3}
  - name: crasher
    service: pose-solver
    options: {kill_signal: 9, exit_after_s: 0.05}
  - name: misconfigured
    service: ingest
    options: {exit_code: 2}
  - name: steady
    service: map-store
)");
  auto launch = Start(file);
  ASSERT_TRUE(launch->WaitFor([&] { return EventsOf(launch->out(), "started", "flaky").size() >= 5; }, seconds(30)))
      << launch->err();
  ASSERT_TRUE(WaitReady(*launch, {"steady"})) << launch->err();
  const std::string err = launch->err();
  const std::vector<json> exits = EventsOf(launch->out(), "exited", "flaky");
  const std::vector<json> starts = EventsOf(launch->out(), "started", "flaky");
  ASSERT_GE(exits.size(), 4u);
  const double expected[] = {0.1, 0.2, 0.4, 0.4};
  for (size_t i = 0; i < 4; ++i) {
    const int pid = exits[i].at("pid").get<int>();
    EXPECT_EQ(exits[i].at("code").get<int>(), 3);
    EXPECT_DOUBLE_EQ(exits[i].at("restart_in_s").get<double>(), expected[i]);
    std::ostringstream line;
    line << "launch: flaky (pid " << pid << ") exited with status 3; restarting in " << expected[i]
         << " s (restart #" << i + 1 << ")";
    EXPECT_TRUE(Contains(err, line.str())) << line.str() << "\n" << err;
    // The restart came no sooner than its back-off after the exit.
    EXPECT_GE(starts[i + 1].at("t_s").get<double>() - exits[i].at("t_s").get<double>(), expected[i] - 1e-6);
    EXPECT_EQ(starts[i + 1].at("restart").get<int>(), static_cast<int>(i + 1));
  }
  EXPECT_TRUE(Contains(err, "[flaky] flaky: exiting with status 3")) << err;  // its own words, prefixed
  EXPECT_TRUE(Contains(err, ") was killed by signal 9 (SIGKILL); restarting in 0.1 s (restart #1)")) << err;
  EXPECT_TRUE(Contains(err, ") exited with status 2: its options are bad (see its messages above), so it waits the "
                            "longest back-off; restarting in 0.4 s (restart #1)"))
      << err;
  EXPECT_EQ(EventsOf(launch->out(), "started", "steady").size(), 1u);
  StopAndCheck(*launch);
}

TEST_F(LaunchCli, SigintStopsEveryChildWithSigtermAndLaunchExitsZero) {
  const fs::path started = dir_ / "started.pids", stopped = dir_ / "stopped.pids";
  std::string text = "services:\n";
  for (const char* name : {"map-store", "landmark-selector", "odometry"}) {
    text += std::string("  - name: ") + name + "\n    options: {started_file: " + started.string() +
            ", stopped_file: " + stopped.string() + "}\n";
  }
  auto launch = Start(Write("three.yaml", text));
  ASSERT_TRUE(WaitReady(*launch, {"map-store", "landmark-selector", "odometry"})) << launch->err();
  const std::vector<int> pids = StopAndCheck(*launch, SIGINT);
  ASSERT_EQ(pids.size(), 3u);
  // Each one stopped itself on the SIGTERM (it wrote its marker), none needed SIGKILL.
  EXPECT_EQ(ReadPids(stopped), std::set<int>(pids.begin(), pids.end()));
  EXPECT_EQ(ReadPids(started), ReadPids(stopped));
  EXPECT_TRUE(Events(launch->out(), "killed").empty()) << launch->out();
  EXPECT_TRUE(Contains(launch->err(), "launch: SIGINT: stopping 3 services")) << launch->err();
  EXPECT_FALSE(fs::exists(dir_ / "run" / "map-store.yaml")) << "launch removes the options files it wrote";
}

TEST_F(LaunchCli, AChildThatIgnoresSigtermIsKilledAfterTheStopTimeout) {
  const fs::path file = Write("stubborn.yaml", R"(
services:
  - name: stubborn
    service: summarizer
    options: {ignore_sigterm: true}
  - name: polite
    service: ingest
)");
  auto launch = Start(file, {"--stop-timeout", "1"});
  ASSERT_TRUE(WaitReady(*launch, {"stubborn", "polite"})) << launch->err();
  const std::vector<int> pids = StopAndCheck(*launch, SIGTERM);
  EXPECT_EQ(pids.size(), 2u);
  const std::string err = launch->err();
  const std::vector<json> stubborn = EventsOf(launch->out(), "started", "stubborn");
  ASSERT_EQ(stubborn.size(), 1u);
  const std::string who = "stubborn (pid " + std::to_string(stubborn[0].at("pid").get<int>()) + ")";
  EXPECT_TRUE(Contains(err, "launch: " + who + " did not stop within 1 s of SIGTERM; sending SIGKILL")) << err;
  EXPECT_TRUE(Contains(err, "launch: " + who + " stopped: it was killed by signal 9 (SIGKILL)")) << err;
  EXPECT_TRUE(EventsOf(launch->out(), "killed", "polite").empty()) << "polite stopped on SIGTERM";
  const std::vector<json> stopping = Events(launch->out(), "stopping"), killed = Events(launch->out(), "killed");
  ASSERT_EQ(stopping.size(), 1u);
  ASSERT_EQ(killed.size(), 1u);
  EXPECT_GE(killed[0].at("t_s").get<double>() - stopping[0].at("t_s").get<double>(), 1.0 - 1e-6);
}

// --map and --set change options over the file's, whether inline or in an options file.
TEST_F(LaunchCli, MapReachesTheOptionsOfEveryMapStoreAndTagReachesEveryChild) {
  Write("opts/store.yaml", "cache_mb: 10\n");
  const fs::path file = Write("map.yaml", R"(
dds: {tag: from-file}
services:
  - name: map-store
    options: {budget: 5, map: overridden.db}
  - name: map-store-2
    service: map-store
    options_file: opts/store.yaml
  - name: odometry
    options: {vehicle: car-1}
)");
  const fs::path map = dir_ / "maps" / "city.db";
  auto launch = Start(file, {"--map", map.string(), "--tag", "t-123", "--set", "map-store.budget=7", "--set",
                             "odometry.rate_hz=50"});
  ASSERT_TRUE(WaitReady(*launch, {"map-store", "map-store-2", "odometry"})) << launch->err();
  const std::string err = launch->err();
  EXPECT_TRUE(Contains(err, "[map-store] option map = " + map.string())) << err;
  EXPECT_TRUE(Contains(err, "[map-store] option budget = 7")) << "--set replaces the file's value\n" << err;
  EXPECT_FALSE(Contains(err, "[map-store] option budget = 5")) << err;
  EXPECT_TRUE(Contains(err, "[map-store-2] option map = " + map.string())) << err;
  EXPECT_TRUE(Contains(err, "[map-store-2] option cache_mb = 10")) << "the options file is kept, map added\n" << err;
  EXPECT_TRUE(Contains(err, "[odometry] option vehicle = car-1")) << err;
  EXPECT_TRUE(Contains(err, "[odometry] option rate_hz = 50")) << "--set adds a key\n" << err;
  EXPECT_FALSE(Contains(err, "[odometry] option map")) << err;
  EXPECT_EQ(Count(err, "tag: t-123 env_tag: t-123"), 3u) << "--tag beats the file's dds.tag\n" << err;
  EXPECT_TRUE(Contains(err, "[odometry] dds: loopback domain_id: 0")) << err;
  StopAndCheck(*launch);
}

TEST_F(LaunchCli, TheTagComesFromTheFlagTheFileTheEnvironmentOrIsPerennial) {
  const auto tag_of = [&](const std::string& file_text, std::vector<std::string> extra, const std::string& env) {
    const CommandResult r = Run(Write("tag.yaml", file_text), std::move(extra), env);
    EXPECT_EQ(r.exit_code, 0) << r.err;
    const json plan = json::parse(r.out, nullptr, false);
    return plan.is_discarded() ? std::string("?") : plan.value("tag", "?");
  };
  const std::string plain = "services: [{name: ingest}]\n", tagged = "dds: {tag: file-tag}\n" + plain;
  EXPECT_EQ(tag_of(plain, {"--dry-run"}, "env -u PERENNIAL_DDS_TAG"), "perennial");
  EXPECT_EQ(tag_of(plain, {"--dry-run"}, "env PERENNIAL_DDS_TAG=env-tag"), "env-tag");
  EXPECT_EQ(tag_of(tagged, {"--dry-run"}, "env PERENNIAL_DDS_TAG=env-tag"), "file-tag");
  EXPECT_EQ(tag_of(tagged, {"--dry-run", "--tag", "flag-tag"}, "env PERENNIAL_DDS_TAG=env-tag"), "flag-tag");
}

// Secured, each child's --dds is a configuration launch writes: the file's profile, then the
// Security element of its identity's folder (a cloud service's kind, a vehicle service's vehicle,
// or the entry's identity); an identity the folder lacks is refused before anything starts.
TEST_F(LaunchCli, SecuredEachServiceGetsTheProfileAndItsIdentitysSecurity) {
  for (const char* id : {"map-store", "car-7", "operator"}) {
    Write(std::string("fleet/identities/") + id + "/security.xml",
          std::string("<CycloneDDS><Domain><Security><!-- ") + id + " --></Security></Domain></CycloneDDS>\n");
  }
  const fs::path file = Write("secured.yaml", R"(
dds: {profile: cloud}
security: {dir: fleet}
services:
  - name: map-store
  - name: pose-solver-7
    service: pose-solver
    options: {vehicle: car-7}
  - name: watcher
    service: odometry
    identity: operator
)");
  const CommandResult r = Run(file, {"--dry-run"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json plan = json::parse(r.out, nullptr, false);
  ASSERT_FALSE(plan.is_discarded()) << r.out;
  EXPECT_EQ(plan.at("security").at("dir"), (dir_ / "fleet").string());
  EXPECT_EQ(plan.at("security").at("identities"),
            (json{{"map-store", "map-store"}, {"pose-solver-7", "car-7"}, {"watcher", "operator"}}));
  const std::string cloud_profile = ReadText(SourceDir() / "deploy" / "cyclonedds" / "cloud.xml");
  for (const json& s : plan.at("services")) {
    const std::string name = s.at("name").get<std::string>();
    const std::vector<std::string> argv = s.at("argv").get<std::vector<std::string>>();
    ASSERT_EQ(argv.at(3), "--dds");
    EXPECT_EQ(argv.at(4), (dir_ / "run" / (name + ".dds.xml")).string());
    const std::string text = plan.at("options_files").value(argv.at(4), "");
    const std::string identity = plan.at("security").at("identities").at(name).get<std::string>();
    EXPECT_EQ(text, cloud_profile + ",\n<CycloneDDS><Domain><Security><!-- " + identity +
                        " --></Security></Domain></CycloneDDS>\n")
        << name;
  }
  // --security beats the file's folder, and names what it lacks.
  const CommandResult other = Run(file, {"--dry-run", "--security", dir_.string()});
  EXPECT_EQ(other.exit_code, 1);
  EXPECT_TRUE(Contains(other.err, "has no identity map-store (map-store), car-7 (pose-solver-7), operator (watcher)"))
      << other.err;
  // Open, the same file's services get the profile's name.
  const CommandResult open = Run(Write("open.yaml", "dds: {profile: cloud}\nservices:\n  - name: map-store\n"),
                                 {"--dry-run"});
  ASSERT_EQ(open.exit_code, 0) << open.err;
  EXPECT_EQ(json::parse(open.out).at("services").at(0).at("argv").at(4), "cloud");
  EXPECT_TRUE(json::parse(open.out).at("security").is_null());
}

struct Refusal {
  const char* test_name;
  const char* launch_file;  // STARTED is replaced by the path of a file every started child writes to
  const char* expected;     // part of the error
  std::vector<std::string> extra;
};

class LaunchRefusal : public LaunchCli, public ::testing::WithParamInterface<Refusal> {};

TEST_P(LaunchRefusal, IsRefusedNamingTheProblemAndStartsNothing) {
  const fs::path started = dir_ / "started.pids";
  std::string text = GetParam().launch_file;
  for (size_t at = text.find("STARTED"); at != std::string::npos; at = text.find("STARTED")) {
    text.replace(at, 7, started.string());
  }
  fs::remove(bin_ / "perennial-pose-solver");  // a service that was not built
  const CommandResult r = Run(Write("bad.yaml", text), GetParam().extra);
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_TRUE(Contains(r.err, "perennial: error: ")) << r.err;
  EXPECT_TRUE(Contains(r.err, GetParam().expected)) << r.err;
  EXPECT_TRUE(Events(r.out, "started").empty()) << r.out;
  EXPECT_FALSE(fs::exists(started)) << "a child was started";
}

INSTANTIATE_TEST_SUITE_P(
    LaunchCli, LaunchRefusal,
    ::testing::Values(
        Refusal{"UnknownTopLevelKey", "servics:\n  - name: map-store\n",
                "bad.yaml: servics is an unknown field"},
        Refusal{"UnknownRestartKey",
                "restart: {max_backof_s: 3}\nservices:\n  - name: map-store\n    options: {started_file: STARTED}\n",
                "bad.yaml: restart.max_backof_s is an unknown field (value '3')"},
        Refusal{"UnknownServiceKey",
                "services:\n  - name: map-store\n    options: {started_file: STARTED}\n  - name: odometry\n"
                "    option: {vehicle: car-1}\n",
                "bad.yaml: services[1].option is an unknown field"},
        Refusal{"UnknownService",
                "services:\n  - name: map-store\n    options: {started_file: STARTED}\n  - name: store-2\n"
                "    service: mapstore\n",
                "bad.yaml: services[1].service = 'mapstore' is not a Perennial service (camera-frontend, "
                "odometry, pose-solver, landmark-selector, map-store, ingest, summarizer)"},
        Refusal{"DuplicateName",
                "services:\n  - name: odometry\n    options: {started_file: STARTED}\n  - name: odometry\n"
                "    options: {started_file: STARTED}\n",
                "bad.yaml: services[1].name = 'odometry' is used twice (also services[0].name)"},
        Refusal{"MissingExecutable",
                "services:\n  - name: map-store\n    options: {started_file: STARTED}\n  - name: solver\n"
                "    service: pose-solver\n",
                "missing service executables: "},
        Refusal{"NoServices", "dds: {profile: loopback}\n", "bad.yaml: services must be a non-empty list"},
        Refusal{"UnknownProfile", "dds: {profile: lan}\nservices:\n  - name: map-store\n",
                "bad.yaml: dds.profile = 'lan' is neither a built-in profile (loopback, vehicle, cloud)"},
        Refusal{"OptionsAndOptionsFile",
                "services:\n  - name: map-store\n    options: {a: 1}\n    options_file: x.yaml\n",
                "bad.yaml: services[0].options_file cannot be given with options"},
        Refusal{"MissingOptionsFile", "services:\n  - name: map-store\n    options_file: nowhere.yaml\n",
                "nowhere.yaml does not exist"},
        Refusal{"BadBackoff", "restart: {initial_backoff_s: 2, max_backoff_s: 1}\nservices:\n  - name: ingest\n",
                "bad.yaml: restart max_backoff_s = 1 must be in [initial_backoff_s = 2, 86400] s"},
        Refusal{"MapWithoutMapStore", "services:\n  - name: odometry\n    options: {started_file: STARTED}\n",
                "has no map-store service to give it to", {"--map", "/tmp/x.db"}},
        Refusal{"SetOfAnUnknownInstance", "services:\n  - name: odometry\n    options: {started_file: STARTED}\n",
                "--set 'ingest.budget=9000': launch file ", {"--set", "ingest.budget=9000"}},
        Refusal{"SetWithoutAKey", "services:\n  - name: odometry\n    options: {started_file: STARTED}\n",
                "--set 'odometry=3' must be NAME.KEY=VALUE", {"--set", "odometry=3"}},
        Refusal{"UnknownSecurityKey", "security: {folder: fleet}\nservices:\n  - name: map-store\n",
                "bad.yaml: security.folder is an unknown field"},
        Refusal{"SecurityFolderAbsent", "security: {dir: nowhere}\nservices:\n  - name: map-store\n",
                "nowhere is not a folder (make it with deploy/security/make-fleet.sh)"},
        Refusal{"SecuredVehicleServiceWithoutAVehicle",
                "services:\n  - name: map-store\n    options: {started_file: STARTED}\n  - name: odometry\n",
                "services[1] (odometry): secured, it needs an identity", {"--security", "."}},
        Refusal{"SecuredDomainAbove230", "dds: {domain_id: 231}\nservices:\n  - name: map-store\n",
                "dds.domain_id 231 cannot run secured", {"--security", "."}}),
    [](const ::testing::TestParamInfo<Refusal>& param) { return std::string(param.param.test_name); });

TEST_F(LaunchCli, TheMeshFilesAreValidAndTheLoopbackMeshRunsAndStops) {
  const fs::path mesh = SourceDir() / "deploy" / "mesh";
  const auto plan_of = [&](const std::string& name) {
    const CommandResult r = Run(mesh / name, {"--dry-run"});
    EXPECT_EQ(r.exit_code, 0) << name << ": " << r.err;
    return json::parse(r.out, nullptr, false);
  };
  const auto names_and_profiles = [](const json& plan) {
    std::set<std::string> out;
    if (plan.is_discarded()) return out;
    for (const json& s : plan.at("services")) {
      const std::vector<std::string> argv = s.at("argv").get<std::vector<std::string>>();
      out.insert(s.at("name").get<std::string>() + " " + argv.at(4));  // argv: exe --name N --dds P ...
    }
    return out;
  };
  EXPECT_EQ(names_and_profiles(plan_of("cloud.yaml")),
            (std::set<std::string>{"map-store cloud", "landmark-selector cloud", "ingest cloud", "summarizer cloud"}));
  EXPECT_EQ(names_and_profiles(plan_of("vehicle.yaml")),
            (std::set<std::string>{"camera-frontend-car-1 vehicle", "odometry-car-1 vehicle",
                                   "pose-solver-car-1 vehicle"}));
  const std::vector<std::string> all = {"map-store",          "landmark-selector",     "ingest",
                                        "summarizer",         "camera-frontend-car-1", "odometry-car-1",
                                        "pose-solver-car-1"};
  std::set<std::string> loopback;
  for (const std::string& n : all) loopback.insert(n + " loopback");
  EXPECT_EQ(names_and_profiles(plan_of("loopback.yaml")), loopback);

  auto launch = Start(mesh / "loopback.yaml", {"--map", (dir_ / "map.db").string()});
  ASSERT_TRUE(WaitReady(*launch, all)) << launch->err();
  for (const char* vehicle_service : {"camera-frontend-car-1", "odometry-car-1", "pose-solver-car-1"}) {
    EXPECT_TRUE(Contains(launch->err(), std::string("[") + vehicle_service + "] option vehicle = car-1"))
        << launch->err();
  }
  EXPECT_EQ(StopAndCheck(*launch).size(), all.size());
}

}  // namespace
}  // namespace perennial::testing
