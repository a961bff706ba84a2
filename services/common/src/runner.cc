#include "perennial/service/runner.h"

#include <pthread.h>
#include <signal.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <thread>

#include "perennial/common/error.h"
#include "perennial/dds/error.h"

namespace perennial::service {
namespace {

using Clock = std::chrono::steady_clock;

int64_t SteadyNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch()).count();
}

std::string ReadFile(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError("cannot read " + path);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// SIGINT and SIGTERM are blocked in every thread (Cyclone's included, which inherit the mask) and
// taken by one thread with sigwait, which sets the flag and triggers the loop's guard condition:
// the loop wakes at once, and nothing runs in a signal handler.
class SignalWatch {
 public:
  explicit SignalWatch(dds_entity_t guard) : guard_(guard) {
    thread_ = std::thread([this] {
      sigset_t set;
      sigemptyset(&set);
      sigaddset(&set, SIGINT);
      sigaddset(&set, SIGTERM);
      int signal = 0;
      if (sigwait(&set, &signal) == 0) {
        signal_ = signal;
        dds_set_guardcondition(guard_, true);
      }
    });
    thread_.detach();  // blocked in sigwait until a signal comes; ends with the process
  }
  bool stopped() const { return signal_.load() != 0; }
  int signal() const { return signal_.load(); }

  static void BlockSignals() {
    sigset_t set;
    sigemptyset(&set);
    sigaddset(&set, SIGINT);
    sigaddset(&set, SIGTERM);
    pthread_sigmask(SIG_BLOCK, &set, nullptr);
  }

 private:
  dds_entity_t guard_;
  std::atomic<int> signal_{0};
  std::thread thread_;
};

}  // namespace

YAML::Node LoadOptionsFile(const std::string& path) {
  const std::string text = ReadFile(path);
  try {
    return YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw InputError("options " + path + ": not valid YAML: " + e.what());
  }
}

int ServiceMain(int argc, char** argv, std::string_view kind, const NodeFactory& make) {
  const std::string kind_name(kind);
  CLI::App app{"Perennial service " + kind_name};
  std::string name = kind_name, options_file, dds_profile = "loopback";
  const char* env_tag = std::getenv("PERENNIAL_DDS_TAG");
  std::string tag = env_tag != nullptr ? env_tag : "";
  uint32_t domain_id = 0;
  double status_period_s = 1.0;
  app.add_option("--name", name, "instance name, unique on the domain")->capture_default_str();
  app.add_option("--options", options_file, "options file (YAML); absent: the defaults");
  app.add_option("--dds", dds_profile, "Cyclone DDS profile (loopback, vehicle, cloud) or an XML file")
      ->capture_default_str();
  app.add_option("--domain-id", domain_id, "DDS domain id")->capture_default_str();
  app.add_option("--tag", tag, "Discovery/Tag: only peers with the same tag are seen (default $PERENNIAL_DDS_TAG)");
  app.add_option("--status-period", status_period_s, "seconds between status publications")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }

  SignalWatch::BlockSignals();
  std::unique_ptr<Node> node;
  try {
    dds::DomainOptions domain_options;
    domain_options.domain_id = domain_id;
    domain_options.tag = tag;
    domain_options.config = dds_profile.ends_with(".xml") ? ReadFile(dds_profile) : dds_profile;
    const dds::Domain domain(domain_options);
    const dds::Participant participant(domain);
    node = make(participant, name);
    const YAML::Node options = options_file.empty() ? YAML::Node() : LoadOptionsFile(options_file);
    std::string error;
    if (!node->Configure(options, options_file.empty() ? "options of " + name : "options " + options_file, &error)) {
      std::fprintf(stderr, "%s: configure failed: %s\n", name.c_str(), error.c_str());
      return 2;
    }
    std::printf("# %s (%s), effective options:\n%s\n", name.c_str(), kind_name.c_str(),
                node->EffectiveOptions().c_str());
    std::fflush(stdout);
    if (!node->Activate(&error)) {
      std::fprintf(stderr, "%s: activate failed: %s\n", name.c_str(), error.c_str());
      node->Shutdown();
      return 2;
    }

    const dds::Entity waitset(dds::DdsCheck(dds_create_waitset(participant.handle()), "dds_create_waitset"));
    const dds::Entity guard(dds::DdsCheck(dds_create_guardcondition(participant.handle()), "dds_create_guardcondition"));
    dds::DdsCheck(dds_waitset_attach(waitset.handle(), guard.handle(), 0), "dds_waitset_attach(guard)");
    for (const dds::ReaderBase* reader : node->readers()) {
      dds::DdsCheck(dds_waitset_attach(waitset.handle(), reader->data_condition(), reader->data_condition()),
                    "dds_waitset_attach(reader)");
    }
    SignalWatch signals(guard.handle());
    const int64_t period_ns = static_cast<int64_t>(status_period_s * 1e9);
    int64_t next_status = SteadyNs();
    while (!signals.stopped()) {
      // Bounded: Tick needs to run even when nothing arrives (a timeout of the service).
      dds::DdsCheck(dds_waitset_wait(waitset.handle(), nullptr, 0, DDS_MSECS(20)), "dds_waitset_wait");
      if (signals.stopped()) break;
      while (node->SpinOnce() > 0) {
      }
      const int64_t now = SteadyNs();
      node->Tick(now);
      if (now >= next_status || node->status_requested()) {
        node->PublishStatus(now);
        next_status = now + period_ns;
      }
    }
    std::fprintf(stderr, "%s: signal %d, shutting down\n", name.c_str(), signals.signal());
    node->Shutdown();
    node->PublishStatus(SteadyNs());
    node.reset();
  } catch (const std::exception& e) {  // perennial::Error, or a library's (DDS, SQLite, YAML)
    std::fprintf(stderr, "%s: error: %s\n", name.c_str(), e.what());
    return 1;
  }
  return 0;
}

}  // namespace perennial::service
