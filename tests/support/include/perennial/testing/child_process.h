#pragma once
// A process a test runs in the background (here: `perennial launch`), with its stdout and stderr
// collected while the test waits, with a deadline, for a condition on them or for its exit. The
// waits block in poll() on the pipes and on a pidfd, so nothing sleeps and nothing waits forever.
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/syscall.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <functional>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

extern char** environ;

namespace perennial::testing {

class ChildProcess {
 public:
  using Clock = std::chrono::steady_clock;

  explicit ChildProcess(std::vector<std::string> argv) {
    int out[2], err[2];
    if (pipe2(out, O_CLOEXEC) != 0 || pipe2(err, O_CLOEXEC) != 0) throw std::runtime_error("pipe2");
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_adddup2(&actions, out[1], STDOUT_FILENO);
    posix_spawn_file_actions_adddup2(&actions, err[1], STDERR_FILENO);
    std::vector<char*> args;
    for (std::string& a : argv) args.push_back(a.data());
    args.push_back(nullptr);
    const int rc = posix_spawn(&pid_, args[0], &actions, nullptr, args.data(), environ);
    posix_spawn_file_actions_destroy(&actions);
    ::close(out[1]);
    ::close(err[1]);
    out_fd_ = out[0];
    err_fd_ = err[0];
    if (rc != 0) throw std::runtime_error("posix_spawn " + argv[0] + " failed");
    pidfd_ = static_cast<int>(::syscall(SYS_pidfd_open, pid_, 0));
    if (pidfd_ < 0) throw std::runtime_error("pidfd_open failed");
  }

  ~ChildProcess() {
    if (!status_) {
      ::kill(pid_, SIGKILL);  // a failed test must not leave it running
      ::waitpid(pid_, nullptr, 0);
    }
    for (int fd : {out_fd_, err_fd_, pidfd_}) {
      if (fd >= 0) ::close(fd);
    }
  }
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  pid_t pid() const { return pid_; }
  const std::string& out() const { return out_; }
  const std::string& err() const { return err_; }
  void Signal(int signal) const { ::kill(pid_, signal); }

  // Reads its output until `done()` holds or `timeout` has passed; returns done().
  bool WaitFor(const std::function<bool()>& done, std::chrono::milliseconds timeout) {
    const Clock::time_point deadline = Clock::now() + timeout;
    while (!done()) {
      if (!Pump(deadline)) return done();
    }
    return true;
  }

  // Waits at most `timeout` for it to exit; its exit code (-signal when a signal ended it).
  std::optional<int> WaitExit(std::chrono::milliseconds timeout) {
    const Clock::time_point deadline = Clock::now() + timeout;
    while (!status_ && Pump(deadline)) {
    }
    // After the exit: what is left in the pipes.
    while (status_ && (out_fd_ >= 0 || err_fd_ >= 0) && Pump(Clock::now() + std::chrono::seconds(5))) {
    }
    if (!status_) return std::nullopt;
    return WIFEXITED(*status_) ? WEXITSTATUS(*status_) : -WTERMSIG(*status_);
  }

 private:
  // One poll() on the pipes and the pidfd, bounded by the deadline; false when it has passed or
  // nothing is left to wait for.
  bool Pump(Clock::time_point deadline) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count();
    if (left < 0) return false;
    std::vector<pollfd> fds;
    for (int fd : {out_fd_, err_fd_}) {
      if (fd >= 0) fds.push_back({fd, POLLIN, 0});
    }
    if (!status_) fds.push_back({pidfd_, POLLIN, 0});
    if (fds.empty()) return false;
    if (::poll(fds.data(), fds.size(), static_cast<int>(left) + 1) <= 0) return Clock::now() < deadline;
    Read(&out_fd_, &out_);
    Read(&err_fd_, &err_);
    if (!status_) {
      int status = 0;
      if (::waitpid(pid_, &status, WNOHANG) == pid_) status_ = status;
    }
    return true;
  }

  static void Read(int* fd, std::string* into) {
    if (*fd < 0) return;
    pollfd p{*fd, POLLIN, 0};
    if (::poll(&p, 1, 0) <= 0) return;
    char buffer[65536];
    const ssize_t n = ::read(*fd, buffer, sizeof(buffer));
    if (n > 0) {
      into->append(buffer, static_cast<size_t>(n));
    } else if (n == 0 || errno != EINTR) {
      ::close(*fd);
      *fd = -1;
    }
  }

  pid_t pid_ = -1;
  int out_fd_ = -1;
  int err_fd_ = -1;
  int pidfd_ = -1;
  std::optional<int> status_;
  std::string out_;
  std::string err_;
};

}  // namespace perennial::testing
