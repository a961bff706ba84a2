#pragma once
// The mesh's services as background processes of a test: spawned with their options, output to
// files in the test's folder, stopped with SIGTERM (then SIGKILL after a bound) by pid.
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

extern char** environ;

namespace perennial::testing {

class ServiceProcess {
 public:
  // Runs build/bin/perennial-<service> --name NAME --options DIR/NAME.yaml --tag TAG with the
  // options text written to that file; stdout and stderr go to DIR/NAME.log.
  ServiceProcess(const std::filesystem::path& bin_dir, const std::string& service, const std::string& name,
                 const std::string& options, const std::string& tag, const std::filesystem::path& dir)
      : name_(name), log_(dir / (name + ".log")) {
    const std::filesystem::path options_file = dir / (name + ".yaml");
    std::ofstream(options_file) << options << "\n";
    std::vector<std::string> argv = {(bin_dir / ("perennial-" + service)).string(), "--name", name, "--options",
                                     options_file.string(), "--tag", tag, "--status-period", "0.2"};
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, log_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_adddup2(&actions, STDOUT_FILENO, STDERR_FILENO);
    std::vector<char*> args;
    for (std::string& a : argv) args.push_back(a.data());
    args.push_back(nullptr);
    const int rc = posix_spawn(&pid_, args[0], &actions, nullptr, args.data(), environ);
    posix_spawn_file_actions_destroy(&actions);
    if (rc != 0) throw std::runtime_error("cannot start " + argv[0]);
  }
  ~ServiceProcess() { Stop(); }
  ServiceProcess(const ServiceProcess&) = delete;
  ServiceProcess& operator=(const ServiceProcess&) = delete;

  pid_t pid() const { return pid_; }
  std::string Log() const {
    std::ifstream in(log_);
    return std::string(std::istreambuf_iterator<char>(in), {});
  }
  // Still running?
  bool Alive() {
    if (exited_) return false;
    int status = 0;
    if (::waitpid(pid_, &status, WNOHANG) == pid_) {
      exited_ = true;
      status_ = status;
    }
    return !exited_;
  }
  // SIGTERM, then SIGKILL when it has not exited within `bound`; returns its exit code (-signal).
  int Stop(std::chrono::milliseconds bound = std::chrono::seconds(10)) {
    if (!exited_) {
      ::kill(pid_, SIGTERM);
      const auto deadline = std::chrono::steady_clock::now() + bound;
      while (Alive() && std::chrono::steady_clock::now() < deadline) {
        // waitpid with a timeout: the child's exit is all there is to wait for here.
        ::usleep(10000);
      }
      if (Alive()) {
        ::kill(pid_, SIGKILL);
        ::waitpid(pid_, &status_, 0);
        exited_ = true;
      }
    }
    return WIFEXITED(status_) ? WEXITSTATUS(status_) : -WTERMSIG(status_);
  }
  void Kill() {
    if (exited_) return;
    ::kill(pid_, SIGKILL);
    ::waitpid(pid_, &status_, 0);
    exited_ = true;
  }

 private:
  std::string name_;
  std::filesystem::path log_;
  pid_t pid_ = -1;
  bool exited_ = false;
  int status_ = 0;
};

}  // namespace perennial::testing
