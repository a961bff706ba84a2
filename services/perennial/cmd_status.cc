// perennial status [--wait SECONDS] [--launch FILE]: every service seen on the domain, as JSON.
#include <chrono>
#include <map>
#include <memory>
#include <set>

#include <yaml-cpp/yaml.h>

#include "commands.h"
#include "perennial/common/error.h"
#include "perennial/dds/topics.h"

namespace perennial::cli {
namespace {

using Clock = std::chrono::steady_clock;

struct StatusArgs {
  double wait_s = 0.0;
  std::string launch;
  MeshArgs mesh;
  double listen_s = 1.5;
};

// The instance names a launch file starts.
std::set<std::string> LaunchNames(const std::string& path) {
  YAML::Node doc;
  try {
    doc = YAML::LoadFile(path);
  } catch (const YAML::Exception& e) {
    throw InputError("launch file " + path + ": " + e.what());
  }
  std::set<std::string> names;
  for (const YAML::Node& s : doc["services"]) names.insert(s["name"].as<std::string>());
  if (names.empty()) throw InputError("launch file " + path + " names no service");
  return names;
}

void Run(const StatusArgs& args) {
  const dds::Domain domain(MeshDomainOptions(args.mesh));
  const dds::Participant participant(domain);
  const dds::Topic<msg::ServiceStatus> topic(participant, dds::topics::kServiceStatus);
  dds::Reader<msg::ServiceStatus> reader(participant, topic);
  const std::set<std::string> expected = args.launch.empty() ? std::set<std::string>{} : LaunchNames(args.launch);

  // Latched statuses arrive shortly after discovery; --wait keeps listening until every service
  // of the launch file is active.
  const auto listen = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(args.listen_s));
  const auto wait = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(args.wait_s));
  const Clock::time_point start = Clock::now();
  std::map<std::string, msg::ServiceStatus> seen;
  const auto all_active = [&] {
    if (expected.empty()) return false;
    for (const std::string& name : expected) {
      const auto it = seen.find(name);
      if (it == seen.end() || it->second.state != msg::LifecycleState::kActive) return false;
    }
    return true;
  };
  for (;;) {
    for (msg::ServiceStatus& s : reader.Take()) seen[s.name] = std::move(s);
    const Clock::time_point now = Clock::now();
    if (all_active()) break;
    if (args.wait_s > 0.0 ? now - start >= wait : now - start >= listen) break;
    reader.WaitForData(std::chrono::milliseconds(100));
  }
  nlohmann::json services = nlohmann::json::array();
  for (const auto& [name, s] : seen) {
    nlohmann::json detail = nlohmann::json::parse(s.detail_json, nullptr, false);
    services.push_back({{"name", name},
                        {"service", s.service},
                        {"host", s.host},
                        {"pid", s.pid},
                        {"state", msg::LifecycleStateName(s.state)},
                        {"samples_in", s.samples_in},
                        {"samples_out", s.samples_out},
                        {"samples_rejected", s.samples_rejected},
                        {"errors", s.errors},
                        {"last_error", s.last_error},
                        {"detail", detail.is_discarded() ? nlohmann::json() : detail}});
  }
  nlohmann::json doc = {{"services", services}};
  if (!expected.empty()) {
    nlohmann::json missing = nlohmann::json::array();
    for (const std::string& name : expected) {
      const auto it = seen.find(name);
      if (it == seen.end() || it->second.state != msg::LifecycleState::kActive) missing.push_back(name);
    }
    doc["not_active"] = missing;
  }
  PrintJson(doc);
  if (args.wait_s > 0.0 && !all_active()) {
    throw InputError("not every service of " + args.launch + " became active within " +
                     std::to_string(args.wait_s) + " s");
  }
}

}  // namespace

void RegisterStatusCommands(CLI::App& app) {
  auto args = std::make_shared<StatusArgs>();
  CLI::App* cmd = app.add_subcommand("status", "Every service seen on the domain (name, host, pid, state, counters) as JSON");
  cmd->add_option("--wait", args->wait_s,
                  "Wait up to this many seconds until every service of --launch is active (exit 1 if not)");
  cmd->add_option("--launch", args->launch, "The launch file whose services --wait waits for")
      ->check(CLI::ExistingFile);
  cmd->add_option("--listen", args->listen_s, "Without --wait: how long to listen for statuses")->capture_default_str();
  AddMeshOptions(cmd, &args->mesh);
  cmd->callback([args] {
    if (args->wait_s > 0.0 && args->launch.empty()) throw InputError("--wait needs --launch FILE");
    Run(*args);
  });
}

}  // namespace perennial::cli
