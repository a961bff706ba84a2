// A stand-in for a service executable, for the tests of `perennial launch`: it takes the command
// line of the service contract (--name, --options, --dds, --domain-id, --tag, --status-period),
// prints its effective options to stdout like a service, and then does what its options file
// tells it. The tests link it as <bin-dir>/perennial-<service> in a folder of their own, so the
// real services are never shadowed.
//
// Options (all optional; any other key, such as map or vehicle, is printed and otherwise ignored):
//   exit_code: N         exit with status N, after exit_after_s
//   kill_signal: K       die by signal K, after exit_after_s
//   exit_after_s: S      when to do one of the above (default: at once)
//   ignore_sigterm: true SIGTERM and SIGINT are ignored; only SIGKILL ends it
//   started_file: PATH   its pid is appended to PATH once it is ready (after "NAME: ready")
//   stopped_file: PATH   its pid is appended to PATH after a clean stop (SIGTERM or SIGINT)
// Without exit_code or kill_signal it runs until SIGTERM or SIGINT and exits 0.
#include <signal.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <string>
#include <string_view>

namespace {

void AppendPid(const std::string& path) {
  if (path.empty()) return;
  std::ofstream(path, std::ios::app) << ::getpid() << "\n";
}

}  // namespace

int main(int argc, char** argv) {
  std::string name = "stand-in", options_file, dds, domain_id, tag, status_period;
  for (int i = 1; i < argc; ++i) {
    const std::string_view arg = argv[i];
    std::string* value = arg == "--name"            ? &name
                         : arg == "--options"       ? &options_file
                         : arg == "--dds"           ? &dds
                         : arg == "--domain-id"     ? &domain_id
                         : arg == "--tag"           ? &tag
                         : arg == "--status-period" ? &status_period
                                                    : nullptr;
    if (value == nullptr || i + 1 == argc) {
      std::fprintf(stderr, "%s: bad argument %s\n", name.c_str(), argv[i]);
      return 2;
    }
    *value = argv[++i];
  }
  YAML::Node options;
  try {
    if (!options_file.empty()) options = YAML::LoadFile(options_file);
  } catch (const YAML::Exception& e) {
    std::fprintf(stderr, "%s: options %s: %s\n", name.c_str(), options_file.c_str(), e.what());
    return 2;
  }
  const auto get = [&options](const char* key, const std::string& fallback) {
    return options.IsMap() && options[key] ? options[key].as<std::string>() : fallback;
  };
  // One line per option, whatever the file's style, so that tests can look for one.
  const char* env_tag = std::getenv("PERENNIAL_DDS_TAG");
  std::cout << "# " << name << " (" << argv[0] << "), effective options:\n";
  if (options.IsMap()) {
    for (const auto& kv : options) std::cout << "option " << kv.first.Scalar() << " = " << YAML::Dump(kv.second) << "\n";
  }
  std::cout << "dds: " << dds << " domain_id: " << domain_id << " tag: " << tag
            << " env_tag: " << (env_tag != nullptr ? env_tag : "") << std::endl;

  // Blocked before anything can signal it, so a stop is always seen by sigtimedwait below.
  sigset_t stop;
  sigemptyset(&stop);
  sigaddset(&stop, SIGTERM);
  sigaddset(&stop, SIGINT);
  const bool ignore = get("ignore_sigterm", "false") == "true";
  if (ignore) {
    signal(SIGTERM, SIG_IGN);
    signal(SIGINT, SIG_IGN);
  } else {
    sigprocmask(SIG_BLOCK, &stop, nullptr);
  }
  // From here on its signals are as asked: a test may stop it.
  std::cout << name << ": ready" << std::endl;
  AppendPid(get("started_file", ""));

  const int exit_code = std::stoi(get("exit_code", "-1"));
  const int kill_signal = std::stoi(get("kill_signal", "0"));
  const bool ends_itself = exit_code >= 0 || kill_signal > 0;
  if (ignore && !ends_itself) {
    for (;;) pause();  // until SIGKILL
  }
  const double after_s = std::stod(get("exit_after_s", "0"));
  timespec timeout{static_cast<time_t>(after_s), static_cast<long>(std::fmod(after_s, 1.0) * 1e9)};
  const int signal_number = ends_itself ? sigtimedwait(&stop, nullptr, &timeout) : sigwaitinfo(&stop, nullptr);
  if (signal_number > 0) {
    std::cout << name << ": signal " << signal_number << ", stopping" << std::endl;
    AppendPid(get("stopped_file", ""));
    return 0;
  }
  if (kill_signal > 0) {
    std::cerr << name << ": dying by signal " << kill_signal << std::endl;
    signal(kill_signal, SIG_DFL);
    sigprocmask(SIG_UNBLOCK, &stop, nullptr);
    raise(kill_signal);
  }
  std::cerr << name << ": exiting with status " << exit_code << std::endl;
  return exit_code;
}
