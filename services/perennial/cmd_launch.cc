// perennial launch: runs the services a launch file names as child processes (supervisor.h) and
// keeps them running until SIGINT or SIGTERM.
//
// Launch file (YAML, read strictly: an unknown key is an error naming it):
//   dds: {profile: loopback, domain_id: 0, tag: perennial}   # optional; profile: loopback, vehicle,
//                                                            # cloud or a Cyclone DDS *.xml file
//   restart: {initial_backoff_s: 0.5, max_backoff_s: 10, reset_after_s: 30}   # optional
//   security: {dir: fleet}           # optional: run secured with the credentials of
//                                    # deploy/security/make-fleet.sh (relative to the launch file)
//   services:
//     - name: map-store              # instance name, unique in the file ([A-Za-z0-9._-])
//       service: map-store           # executable perennial-<service>; default: the name
//       options: {map: map.db}       # inline options, or
//       # options_file: x.yaml       # relative to the launch file
//       # identity: map-store        # secured: whose credentials; default: a cloud service's kind,
//                                    # a vehicle service's `vehicle` option
//
// `--set NAME.KEY=VALUE` (repeatable) sets option KEY of the instance NAME to VALUE (read as YAML,
// so `--set ingest.budget=9000` gives a number), over the file's options; `--map F` is `--set
// M.map=F` for every map-store instance M.
//
// Each child runs as `<bin-dir>/perennial-<service> --name NAME --dds PROFILE --domain-id N --tag
// TAG [--options FILE]` with PERENNIAL_DDS_TAG=TAG in its environment. Inline options, and options
// that --map changed, are written to <run-dir>/<name>.yaml; an untouched options_file is passed as
// it is, so that a service's complaint names the file the user wrote.
//
// Secured (`security.dir` or `--security DIR`, which beats it), each child's --dds is
// <run-dir>/<name>.dds.xml: the profile's XML followed by DIR/identities/<identity>/security.xml
// (Cyclone reads a comma-separated list of sources, later ones adding to earlier ones), so the
// profile keeps deciding the network and the folder only adds who the service is.
//
// Output: the children's stdout and stderr go, line by line and prefixed "[name] ", to launch's
// stderr, with launch's own "launch: ..." messages; stdout carries one JSON object per line and
// event (started, spawn_failed, exited, stopping, killed, abandoned, stopped), for tools and tests.
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "commands.h"
#include "perennial/common/error.h"
#include "perennial/common/yaml_fields.h"
#include "perennial/dds/domain.h"
#include "supervisor.h"

namespace perennial::cli {
namespace {

namespace fs = std::filesystem;

constexpr std::array<std::string_view, 7> kServices = {"camera-frontend", "odometry", "pose-solver",
                                                       "landmark-selector", "map-store", "ingest",
                                                       "summarizer"};
constexpr std::array<std::string_view, 3> kBuiltInProfiles = {"loopback", "vehicle", "cloud"};
constexpr std::array<std::string_view, 3> kVehicleServices = {"camera-frontend", "odometry", "pose-solver"};
constexpr const char* kDefaultTag = "perennial";

struct LaunchArgs {
  std::string file;
  std::string map;
  std::vector<std::string> sets;  // NAME.KEY=VALUE
  std::string tag;
  std::string security;  // a make-fleet.sh folder; beats the file's security.dir
  std::string bin_dir;
  std::string run_dir;
  double stop_timeout_s = launch::StopPolicy{}.timeout_s;
  bool dry_run = false;
};

struct ServiceEntry {
  std::string name;
  std::string service;
  std::string field;         // "services[2]", for messages
  YAML::Node options;        // a mapping; null when the entry has no options
  std::string options_file;  // absolute; empty unless given
  std::string identity;      // empty: derived when secured (IdentityOf)
};

struct LaunchFile {
  fs::path path;
  std::string dds_profile = "loopback";
  int domain_id = 0;
  std::string tag;  // empty: not in the file
  std::string security_dir;  // absolute; empty: not secured by the file
  launch::RestartPolicy restart;
  std::vector<ServiceEntry> services;
};

template <size_t N>
std::string JoinNames(const std::array<std::string_view, N>& names) {
  std::string text;
  for (std::string_view n : names) text += (text.empty() ? "" : ", ") + std::string(n);
  return text;
}

template <size_t N>
bool Contains(const std::array<std::string_view, N>& names, const std::string& name) {
  return std::find(names.begin(), names.end(), name) != names.end();
}

// Names become file names and prefixes, and tags go into Cyclone's XML: keep both plain.
bool IsPlainName(const std::string& text) {
  if (text.empty() || text.front() == '.' || text.size() > 64) return false;
  return std::all_of(text.begin(), text.end(),
                     [](char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == '.'; });
}

YAML::Node LoadYaml(const fs::path& path, const std::string& subject) {
  std::ifstream in(path);
  if (!in) throw InputError(subject + ": cannot read " + path.string());
  try {
    return YAML::Load(in);
  } catch (const YAML::Exception& e) {
    throw InputError(subject + ": not valid YAML: " + e.what());
  }
}

ServiceEntry ReadService(const YAML::Node& node, size_t index, const fs::path& base, const std::string& subject) {
  ServiceEntry s;
  s.field = "services[" + std::to_string(index) + "]";
  YamlFields f(node, s.field, subject);
  f.GetString("name", &s.name);
  f.GetString("service", &s.service);
  const YAML::Node* options = f.Find("options");
  f.GetString("options_file", &s.options_file);
  f.GetString("identity", &s.identity);
  f.Finish();
  if (s.name.empty()) f.Fail(f.Path("name"), "is required (the instance name)");
  if (!IsPlainName(s.name)) {
    f.Fail(f.Path("name"), "= '" + s.name + "' must be 1 to 64 letters, digits, '-', '_' or '.', not starting with '.'");
  }
  if (f.Find("identity") != nullptr && !IsPlainName(s.identity)) {
    f.Fail(f.Path("identity"), "= '" + s.identity + "' must be 1 to 64 letters, digits, '-', '_' or '.'");
  }
  if (s.service.empty()) s.service = s.name;
  if (!Contains(kServices, s.service)) {
    f.Fail(f.Path("service"), "= '" + s.service + "' is not a Perennial service (" + JoinNames(kServices) + ")");
  }
  if (options != nullptr && !s.options_file.empty()) {
    f.Fail(f.Path("options_file"), "cannot be given with options: choose one");
  }
  if (options != nullptr) {
    if (!options->IsNull() && !options->IsMap()) {
      f.Fail(f.Path("options"), "must be a mapping of the service's options, not " + DescribeYaml(*options));
    }
    s.options = options->IsMap() ? YAML::Clone(*options) : YAML::Node(YAML::NodeType::Map);
  }
  if (!s.options_file.empty()) {
    s.options_file = fs::absolute(base / s.options_file).lexically_normal().string();
    if (!fs::is_regular_file(s.options_file)) f.Fail(f.Path("options_file"), s.options_file + " does not exist");
    const YAML::Node loaded = LoadYaml(s.options_file, subject + ": " + f.Path("options_file"));
    if (!loaded.IsNull() && !loaded.IsMap()) {
      f.Fail(f.Path("options_file"), s.options_file + " must hold a mapping of options, not " + DescribeYaml(loaded));
    }
  }
  return s;
}

LaunchFile ReadLaunchFile(const fs::path& path) {
  LaunchFile lf;
  lf.path = fs::absolute(path).lexically_normal();
  const std::string subject = "launch file " + path.string();
  if (!fs::is_regular_file(lf.path)) throw InputError(subject + ": no such file");
  const fs::path base = lf.path.parent_path();
  const YAML::Node doc = LoadYaml(lf.path, subject);
  YamlFields top(doc, "", subject);
  YamlSection(top, "dds", nullptr, [&](YamlFields& f) {
    f.GetString("profile", &lf.dds_profile);
    f.GetInt("domain_id", 0, 232, &lf.domain_id);
    f.GetString("tag", &lf.tag);
    if (f.Find("tag") != nullptr && !IsPlainName(lf.tag)) {
      f.Fail(f.Path("tag"), "= '" + lf.tag + "' must be 1 to 64 letters, digits, '-', '_' or '.'");
    }
    if (lf.dds_profile.ends_with(".xml")) {
      lf.dds_profile = fs::absolute(base / lf.dds_profile).lexically_normal().string();
      if (!fs::is_regular_file(lf.dds_profile)) f.Fail(f.Path("profile"), lf.dds_profile + " does not exist");
    } else if (!Contains(kBuiltInProfiles, lf.dds_profile)) {
      f.Fail(f.Path("profile"), "= '" + lf.dds_profile + "' is neither a built-in profile (" +
                                    JoinNames(kBuiltInProfiles) + ") nor a Cyclone DDS file (*.xml)");
    }
  });
  YamlSection(top, "security", nullptr, [&](YamlFields& f) {
    f.GetString("dir", &lf.security_dir);
    f.Finish();  // a misspelt key is the likelier mistake than a missing dir: name it first
    if (lf.security_dir.empty()) f.Fail(f.Path("dir"), "is required (a folder made by deploy/security/make-fleet.sh)");
    lf.security_dir = fs::absolute(base / lf.security_dir).lexically_normal().string();
  });
  YamlSection(top, "restart", nullptr, [&](YamlFields& f) {
    f.GetNumber("initial_backoff_s", 0.0, 1e9, &lf.restart.initial_backoff_s);
    f.GetNumber("max_backoff_s", 0.0, 1e9, &lf.restart.max_backoff_s);
    f.GetNumber("reset_after_s", 0.0, 1e9, &lf.restart.reset_after_s);
    std::string why;
    if (!lf.restart.Check(&why)) f.Fail("restart", why);
  });
  const YAML::Node* services = top.Find("services");
  top.Finish();
  if (services == nullptr || !services->IsSequence() || services->size() == 0) {
    top.Fail("services", "must be a non-empty list of services, not " +
                             (services == nullptr ? std::string("absent") : DescribeYaml(*services)));
  }
  for (size_t i = 0; i < services->size(); ++i) {
    ServiceEntry s = ReadService((*services)[i], i, base, subject);
    for (const ServiceEntry& other : lf.services) {
      if (other.name == s.name) {
        top.Fail(s.field + ".name", "= '" + s.name + "' is used twice (also " + other.field + ".name)");
      }
    }
    lf.services.push_back(std::move(s));
  }
  return lf;
}

// What launch will run: one child per service, and the options (and DDS) files it writes for them.
struct Plan {
  std::string tag;
  std::string security_dir;                                 // empty: open
  std::vector<std::pair<std::string, std::string>> identities;  // name, identity (secured)
  std::vector<launch::ChildSpec> children;
  std::vector<std::pair<fs::path, std::string>> files;  // path, YAML text
};

fs::path DefaultBinDir() {
  std::error_code ec;
  const fs::path self = fs::read_symlink("/proc/self/exe", ec);
  if (ec) throw Error("launch: cannot find the perennial executable (/proc/self/exe): " + ec.message());
  return self.parent_path();
}

fs::path DefaultRunDir() {
  // systemd's RuntimeDirectory= (see deploy/systemd/perennial-launch@.service).
  if (const char* dir = std::getenv("RUNTIME_DIRECTORY"); dir != nullptr && *dir != '\0') return dir;
  return fs::temp_directory_path() / ("perennial-launch-" + std::to_string(::getpid()));
}

std::string ChooseTag(const LaunchArgs& a, const LaunchFile& lf) {
  if (!a.tag.empty()) {
    if (!IsPlainName(a.tag)) throw InputError("--tag '" + a.tag + "' must be 1 to 64 letters, digits, '-', '_' or '.'");
    return a.tag;
  }
  if (!lf.tag.empty()) return lf.tag;
  const char* env = std::getenv("PERENNIAL_DDS_TAG");
  if (env != nullptr && *env != '\0') {
    if (!IsPlainName(env)) throw InputError(std::string("PERENNIAL_DDS_TAG '") + env + "' is not a plain name");
    return env;
  }
  return kDefaultTag;
}

// One --set: the instance, the option and its value.
struct OptionOverride {
  std::string name;
  std::string key;
  YAML::Node value;
};

OptionOverride ParseSet(const std::string& text, const LaunchFile& lf) {
  const size_t dot = text.find('.'), eq = text.find('=');
  if (dot == std::string::npos || eq == std::string::npos || dot == 0 || eq < dot + 2) {
    throw InputError("--set '" + text + "' must be NAME.KEY=VALUE (NAME an instance of the launch file)");
  }
  OptionOverride o{text.substr(0, dot), text.substr(dot + 1, eq - dot - 1), {}};
  const bool known = std::any_of(lf.services.begin(), lf.services.end(),
                                 [&](const ServiceEntry& s) { return s.name == o.name; });
  if (!known) throw InputError("--set '" + text + "': launch file " + lf.path.string() + " has no service named " + o.name);
  try {
    o.value = YAML::Load(text.substr(eq + 1));
  } catch (const YAML::Exception& e) {
    throw InputError("--set '" + text + "': the value is not valid YAML: " + e.what());
  }
  return o;
}

std::string ReadText(const fs::path& path, const std::string& subject) {
  std::ifstream in(path);
  if (!in) throw InputError(subject + ": cannot read " + path.string());
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

// Whose credentials a service instance runs with: the file's identity, else a cloud service's
// kind (one identity per cloud service), else a vehicle service's `vehicle` option (the
// vehicle's services share its identity, whose grant is its partition).
std::string IdentityOf(const ServiceEntry& s, const YAML::Node& options, const LaunchFile& lf) {
  if (!s.identity.empty()) return s.identity;
  if (!Contains(kVehicleServices, s.service)) return s.service;
  YAML::Node effective = options;
  if (!effective.IsMap() && !s.options_file.empty()) effective = LoadYaml(s.options_file, "options " + s.options_file);
  const YAML::Node vehicle = effective.IsMap() ? effective["vehicle"] : YAML::Node();
  if (!vehicle || !vehicle.IsScalar() || !IsPlainName(vehicle.Scalar())) {
    throw InputError("launch file " + lf.path.string() + ": " + s.field + " (" + s.name +
                     "): secured, it needs an identity: give it identity: or a vehicle option naming its vehicle");
  }
  return vehicle.Scalar();
}

// The configuration a secured child gets: the profile, then the identity's Security element.
std::string SecuredConfig(const LaunchFile& lf, const fs::path& security_xml) {
  const std::string profile = lf.dds_profile.ends_with(".xml") ? ReadText(lf.dds_profile, "dds.profile")
                                                               : std::string(dds::BuiltinConfig(lf.dds_profile));
  return profile + ",\n" + ReadText(security_xml, "security");
}

Plan MakePlan(const LaunchArgs& a, const LaunchFile& lf, const fs::path& bin_dir, const fs::path& run_dir) {
  Plan plan;
  plan.tag = ChooseTag(a, lf);
  plan.security_dir = !a.security.empty() ? fs::absolute(a.security).lexically_normal().string() : lf.security_dir;
  if (!plan.security_dir.empty() && !fs::is_directory(plan.security_dir)) {
    throw InputError((a.security.empty() ? "launch file " + a.file + ": security.dir " : std::string("--security ")) +
                     plan.security_dir + " is not a folder (make it with deploy/security/make-fleet.sh)");
  }
  // The grants' domain range (make-fleet.sh): Cyclone's permissions parser refuses ids above 230.
  if (!plan.security_dir.empty() && lf.domain_id > 230) {
    throw InputError("launch file " + a.file + ": dds.domain_id " + std::to_string(lf.domain_id) +
                     " cannot run secured: DDS Security grants cover domains 0 to 230");
  }
  std::string missing_identities;
  std::vector<OptionOverride> overrides;
  for (const std::string& text : a.sets) overrides.push_back(ParseSet(text, lf));
  std::string missing;
  bool map_used = false;
  for (const ServiceEntry& s : lf.services) {
    const fs::path exe = bin_dir / ("perennial-" + s.service);
    if (::access(exe.c_str(), X_OK) != 0 || fs::is_directory(exe)) {
      missing += (missing.empty() ? "" : ", ") + exe.string() + " (" + s.name + ")";
    }
    launch::ChildSpec child{.name = s.name,
                            .argv = {exe.string(), "--name", s.name, "--dds", lf.dds_profile, "--domain-id",
                                     std::to_string(lf.domain_id), "--tag", plan.tag},
                            .env = {"PERENNIAL_DDS_TAG=" + plan.tag}};
    YAML::Node options = s.options.IsMap() ? YAML::Clone(s.options) : YAML::Node();
    // Options changed on the command line: the file's options (inline or from options_file) with
    // those keys replaced, written for the child like inline options.
    const auto changed = [&]() -> YAML::Node& {
      if (!options.IsMap() && !s.options_file.empty()) options = LoadYaml(s.options_file, "options " + s.options_file);
      if (!options.IsMap()) options = YAML::Node(YAML::NodeType::Map);
      return options;
    };
    if (!a.map.empty() && s.service == "map-store") {
      changed()["map"] = fs::absolute(a.map).lexically_normal().string();
      map_used = true;
    }
    for (const OptionOverride& o : overrides) {
      if (o.name == s.name) changed()[o.key] = o.value;
    }
    if (!plan.security_dir.empty()) {
      const std::string identity = IdentityOf(s, options, lf);
      const fs::path security_xml = fs::path(plan.security_dir) / "identities" / identity / "security.xml";
      if (!fs::is_regular_file(security_xml)) {
        missing_identities += (missing_identities.empty() ? "" : ", ") + identity + " (" + s.name + ")";
      } else {
        const fs::path file = run_dir / (s.name + ".dds.xml");
        plan.files.emplace_back(file, SecuredConfig(lf, security_xml));
        child.argv[4] = file.string();  // --dds
      }
      plan.identities.emplace_back(s.name, identity);
    }
    if (options.IsMap()) {
      const fs::path file = run_dir / (s.name + ".yaml");
      YAML::Emitter out;
      out << options;
      plan.files.emplace_back(file, "# " + s.name + " (" + s.service + "), written by perennial launch from " +
                                        lf.path.string() + "\n" + out.c_str() + "\n");
      child.argv.insert(child.argv.end(), {"--options", file.string()});
    } else if (!s.options_file.empty()) {
      child.argv.insert(child.argv.end(), {"--options", s.options_file});
    }
    plan.children.push_back(std::move(child));
  }
  if (!missing_identities.empty()) {
    throw InputError("security folder " + plan.security_dir + " has no identity " + missing_identities +
                     " (deploy/security/make-fleet.sh --out " + plan.security_dir +
                     " makes the cloud identities; with --no-cloud --vehicle ID it adds a vehicle)");
  }
  if (!missing.empty()) {
    throw InputError("launch file " + a.file + ": missing service executables: " + missing +
                     " (build them, or name their folder with --bin-dir)");
  }
  if (!a.map.empty() && !map_used) {
    throw InputError("--map " + a.map + ": launch file " + a.file + " has no map-store service to give it to");
  }
  return plan;
}

nlohmann::json EventJson(const launch::Event& e, int64_t start_ns) {
  using launch::EventKind;
  // In EventKind's order.
  static constexpr std::array<const char*, 7> kNames = {"started", "spawn_failed", "exited", "stopping",
                                                        "killed", "abandoned", "stopped"};
  nlohmann::json j = {{"event", kNames[static_cast<size_t>(e.kind)]},
                      {"t_s", static_cast<double>(e.stamp_ns - start_ns) * 1e-9}};
  if (!e.name.empty()) j["name"] = e.name;
  if (e.pid > 0) j["pid"] = e.pid;
  switch (e.kind) {
    case EventKind::kStarted:
      j["restart"] = e.restart;
      break;
    case EventKind::kExited:
      j[e.status.signaled ? "signal" : "code"] = e.status.value;
      j["bad_options"] = e.status.bad_options();
      [[fallthrough]];
    case EventKind::kSpawnFailed:
      if (!e.error.empty()) j["error"] = e.error;
      j["restart_in_s"] = e.restart_in_s ? nlohmann::json(*e.restart_in_s) : nlohmann::json();
      j["restart"] = e.restart_in_s ? nlohmann::json(e.restart) : nlohmann::json();
      break;
    case EventKind::kStopping:
      j["signal"] = e.signal;
      j["services"] = e.count;
      j["timeout_s"] = e.timeout_s;
      break;
    case EventKind::kStopped:
      j["clean"] = e.count == 0;
      break;
    case EventKind::kKilled:
    case EventKind::kAbandoned:
      break;
  }
  return j;
}

nlohmann::json PlanJson(const LaunchFile& lf, const Plan& plan, const launch::StopPolicy& stop) {
  nlohmann::json services = nlohmann::json::array();
  for (const launch::ChildSpec& c : plan.children) services.push_back({{"name", c.name}, {"argv", c.argv}});
  nlohmann::json security;  // null: open
  if (!plan.security_dir.empty()) {
    nlohmann::json identities = nlohmann::json::object();
    for (const auto& [name, identity] : plan.identities) identities[name] = identity;
    security = {{"dir", plan.security_dir}, {"identities", identities}};
  }
  nlohmann::json files = nlohmann::json::object();
  for (const auto& [path, text] : plan.files) files[path.string()] = text;
  return {{"file", lf.path.string()},
          {"tag", plan.tag},
          {"dds", {{"profile", lf.dds_profile}, {"domain_id", lf.domain_id}}},
          {"security", security},
          {"restart",
           {{"initial_backoff_s", lf.restart.initial_backoff_s},
            {"max_backoff_s", lf.restart.max_backoff_s},
            {"reset_after_s", lf.restart.reset_after_s}}},
          {"stop_timeout_s", stop.timeout_s},
          {"services", services},
          {"options_files", files}};
}

void RunLaunch(const LaunchArgs& a) {
  launch::StopPolicy stop;
  stop.timeout_s = a.stop_timeout_s;
  if (!stop.Check(nullptr)) {
    std::ostringstream text;
    text << "--stop-timeout " << a.stop_timeout_s << " must be in (0, 3600] seconds";
    throw InputError(text.str());
  }
  const LaunchFile lf = ReadLaunchFile(a.file);
  const fs::path bin_dir = a.bin_dir.empty() ? DefaultBinDir() : fs::absolute(a.bin_dir);
  const fs::path run_dir = a.run_dir.empty() ? DefaultRunDir() : fs::absolute(a.run_dir);
  const Plan plan = MakePlan(a, lf, bin_dir, run_dir);
  if (a.dry_run) {
    PrintJson(PlanJson(lf, plan, stop));
    return;
  }

  const bool made_run_dir = fs::create_directories(run_dir);
  for (const auto& [path, text] : plan.files) {
    std::ofstream out(path);
    out << text;
    if (!out.flush()) throw Error("launch: cannot write " + path.string());
  }
  const int64_t start_ns = launch::SteadyNowNs();
  launch::LocalProcesses processes;
  launch::Supervisor supervisor(plan.children, lf.restart, stop, &processes, [start_ns](const launch::Event& e) {
    std::cerr << launch::Describe(e) << '\n';
    std::cout << EventJson(e, start_ns).dump() << std::endl;
  });
  const bool clean = launch::RunSupervisor(supervisor, processes);
  std::error_code ec;
  for (const auto& [path, text] : plan.files) fs::remove(path, ec);
  if (made_run_dir) fs::remove(run_dir, ec);  // only if empty: someone else's files stay
  if (!clean) throw Error("launch: some services could not be reaped after SIGKILL (see above)");
}

}  // namespace

void RegisterLaunchCommands(CLI::App& app) {
  auto a = std::make_shared<LaunchArgs>();
  CLI::App* cmd = app.add_subcommand(
      "launch",
      "Run the services of a launch file as child processes: restart those that die (with back-off), "
      "stop them all on SIGINT/SIGTERM (SIGKILL after --stop-timeout). Their output goes to stderr "
      "prefixed with their names; stdout has one JSON line per start, exit and stop event");
  cmd->add_option("file", a->file, "launch file (YAML; see deploy/mesh/README.md)")->required();
  cmd->add_option("--map", a->map, "map store file: sets the `map` option of the map-store service(s)");
  cmd->add_option("--set", a->sets,
                  "NAME.KEY=VALUE: set option KEY of the service instance NAME (VALUE read as YAML), over the "
                  "launch file's; repeatable");
  cmd->add_option("--tag", a->tag,
                  "DDS discovery tag of every service (default: the file's dds.tag, else $PERENNIAL_DDS_TAG, "
                  "else perennial)");
  cmd->add_option("--security", a->security,
                  "run secured with the DDS Security credentials in DIR (made by deploy/security/make-fleet.sh): "
                  "each service with its identity's (default: the file's security.dir)");
  cmd->add_option("--bin-dir", a->bin_dir,
                  "folder of the perennial-<service> executables (default: the folder of this perennial)");
  cmd->add_option("--run-dir", a->run_dir,
                  "folder for the options files written for the services (default: $RUNTIME_DIRECTORY, "
                  "else a temporary folder)");
  cmd->add_option("--stop-timeout", a->stop_timeout_s, "seconds from SIGTERM to SIGKILL when stopping")
      ->capture_default_str();
  cmd->add_flag("--dry-run", a->dry_run, "check everything and print the plan as JSON; start nothing");
  cmd->callback([a] { RunLaunch(*a); });
}

}  // namespace perennial::cli
