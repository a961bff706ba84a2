#include "supervisor.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/signalfd.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <climits>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <set>

#include "perennial/common/error.h"

extern char** environ;

namespace perennial::launch {
namespace {

constexpr size_t kMaxLineBytes = 64 * 1024;      // a longer line is handed on in pieces
constexpr size_t kDrainLimitBytes = 1024 * 1024;  // what one exiting child may still flush

int64_t SecondsToNs(double s) { return static_cast<int64_t>(std::llround(s * 1e9)); }

// "0.5", "10", "0.25": seconds as a person would write them.
std::string Seconds(double s) {
  char text[32];
  std::snprintf(text, sizeof(text), "%g", s);
  return text;
}

std::string SignalName(int signal) {
  const char* abbrev = sigabbrev_np(signal);
  return abbrev != nullptr ? std::string("SIG") + abbrev : "signal " + std::to_string(signal);
}

std::string ErrnoText(int error) { return std::strerror(error); }

void WriteAll(int fd, std::string_view text) {
  while (!text.empty()) {
    const ssize_t n = ::write(fd, text.data(), text.size());
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return;  // a closed or broken stderr: nothing better to do with the text
    text.remove_prefix(static_cast<size_t>(n));
  }
}

void CloseFd(int* fd) {
  if (*fd >= 0) ::close(*fd);
  *fd = -1;
}

// Between fork and exec only async-signal-safe calls: everything else was prepared before fork.
[[noreturn]] void ExecChild(char* const* argv, char* const* envp, pid_t parent, int out_fd, int err_fd,
                            int report_fd) {
  sigset_t none;
  sigemptyset(&none);
  sigprocmask(SIG_SETMASK, &none, nullptr);
  // Ignored signals survive exec: a supervisor that ignores SIGPIPE must not hand that on.
  struct sigaction default_action {};
  default_action.sa_handler = SIG_DFL;
  for (int s = 1; s < NSIG; ++s) sigaction(s, &default_action, nullptr);
  setpgid(0, 0);
  prctl(PR_SET_PDEATHSIG, SIGTERM);
  if (getppid() != parent) _exit(127);  // the supervisor died before the death signal was armed
  const int null_fd = open("/dev/null", O_RDONLY);
  if (null_fd >= 0 && null_fd != STDIN_FILENO) dup2(null_fd, STDIN_FILENO);
  dup2(out_fd, STDOUT_FILENO);
  dup2(err_fd, STDERR_FILENO);
  execve(argv[0], argv, envp);
  const int error = errno;
  (void)!write(report_fd, &error, sizeof(error));
  _exit(127);
}

// The supervisor's environment with `overrides` (KEY=VALUE) replacing or adding their keys.
std::vector<std::string> MergedEnvironment(const std::vector<std::string>& overrides) {
  std::set<std::string> keys;
  for (const std::string& kv : overrides) keys.insert(kv.substr(0, kv.find('=')));
  std::vector<std::string> env;
  for (char** e = environ; e != nullptr && *e != nullptr; ++e) {
    const std::string kv(*e);
    if (!keys.contains(kv.substr(0, kv.find('=')))) env.push_back(kv);
  }
  env.insert(env.end(), overrides.begin(), overrides.end());
  return env;
}

std::vector<char*> CStrings(std::vector<std::string>& strings) {
  std::vector<char*> out;
  for (std::string& s : strings) out.push_back(s.data());
  out.push_back(nullptr);
  return out;
}

// SIGINT, SIGTERM and SIGCHLD blocked and readable on a descriptor for the object's lifetime.
class SignalFd {
 public:
  SignalFd() {
    sigemptyset(&set_);
    for (int s : {SIGINT, SIGTERM, SIGCHLD}) sigaddset(&set_, s);
    // Blocked before the first child exists, so no SIGCHLD is missed. A SIGCHLD ignored by the
    // caller would make the kernel reap the children itself, and their exit status would be lost.
    struct sigaction action {};
    action.sa_handler = SIG_DFL;
    sigaction(SIGCHLD, &action, &old_chld_);
    action.sa_handler = SIG_IGN;
    sigaction(SIGPIPE, &action, &old_pipe_);
    sigprocmask(SIG_BLOCK, &set_, &old_mask_);
    fd_ = signalfd(-1, &set_, SFD_NONBLOCK | SFD_CLOEXEC);
    if (fd_ < 0) {
      const int error = errno;
      Restore();
      throw Error("signalfd: " + ErrnoText(error));
    }
  }
  ~SignalFd() {
    CloseFd(&fd_);
    Restore();
  }
  SignalFd(const SignalFd&) = delete;
  SignalFd& operator=(const SignalFd&) = delete;

  int fd() const { return fd_; }
  // The signals that arrived since the last call, in order.
  std::vector<int> Take() {
    std::vector<int> signals;
    signalfd_siginfo info{};
    while (::read(fd_, &info, sizeof(info)) == static_cast<ssize_t>(sizeof(info))) {
      signals.push_back(static_cast<int>(info.ssi_signo));
    }
    return signals;
  }

 private:
  void Restore() {
    sigprocmask(SIG_SETMASK, &old_mask_, nullptr);
    sigaction(SIGCHLD, &old_chld_, nullptr);
    sigaction(SIGPIPE, &old_pipe_, nullptr);
  }

  sigset_t set_{};
  sigset_t old_mask_{};
  struct sigaction old_chld_ {};
  struct sigaction old_pipe_ {};
  int fd_ = -1;
};

}  // namespace

bool RestartPolicy::Check(std::string* why) const {
  const auto fail = [why](const std::string& text) {
    if (why != nullptr) *why = text;
    return false;
  };
  if (!(initial_backoff_s >= 0.01 && initial_backoff_s <= 3600.0)) {
    return fail("initial_backoff_s = " + Seconds(initial_backoff_s) + " must be in [0.01, 3600] s");
  }
  if (!(max_backoff_s >= initial_backoff_s && max_backoff_s <= 86400.0)) {
    return fail("max_backoff_s = " + Seconds(max_backoff_s) + " must be in [initial_backoff_s = " +
                Seconds(initial_backoff_s) + ", 86400] s");
  }
  if (!(reset_after_s >= 0.0 && reset_after_s <= 86400.0)) {
    return fail("reset_after_s = " + Seconds(reset_after_s) + " must be in [0, 86400] s");
  }
  return true;
}

bool StopPolicy::Check(std::string* why) const {
  const auto fail = [why](const char* field, double value) {
    if (why != nullptr) *why = std::string(field) + " = " + Seconds(value) + " must be in (0, 3600] s";
    return false;
  };
  const auto in_range = [](double s) { return s > 0.0 && s <= 3600.0; };
  if (!in_range(timeout_s)) return fail("timeout_s", timeout_s);
  if (!in_range(kill_grace_s)) return fail("kill_grace_s", kill_grace_s);
  if (repeat_guard_s != 0.0 && !in_range(repeat_guard_s)) return fail("repeat_guard_s", repeat_guard_s);
  return true;
}

ExitStatus ExitStatus::FromWaitStatus(int wait_status) {
  if (WIFSIGNALED(wait_status)) return {true, WTERMSIG(wait_status)};
  return {false, WIFEXITED(wait_status) ? WEXITSTATUS(wait_status) : -1};
}

std::string ExitStatus::Describe() const {
  if (signaled) return "was killed by signal " + std::to_string(value) + " (" + SignalName(value) + ")";
  return "exited with status " + std::to_string(value);
}

std::string Describe(const Event& e) {
  const std::string who = e.name + " (pid " + std::to_string(e.pid) + ")";
  const std::string restart = e.restart_in_s ? "; restarting in " + Seconds(*e.restart_in_s) + " s (restart #" +
                                                   std::to_string(e.restart) + ")"
                                             : "";
  switch (e.kind) {
    case EventKind::kStarted:
      return e.restart == 0 ? "launch: started " + who
                            : "launch: restarted " + who + " (restart #" + std::to_string(e.restart) + ")";
    case EventKind::kSpawnFailed:
      return "launch: could not start " + e.name + ": " + e.error + restart;
    case EventKind::kExited:
      if (!e.restart_in_s) return "launch: " + who + " stopped: it " + e.status.Describe();
      if (e.status.bad_options()) {
        return "launch: " + who + " " + e.status.Describe() + ": its options are bad (see its messages above), " +
               "so it waits the longest back-off" + restart;
      }
      return "launch: " + who + " " + e.status.Describe() + restart;
    case EventKind::kStopping:
      return "launch: " + (e.signal != 0 ? SignalName(e.signal) + ": " : std::string()) + "stopping " +
             std::to_string(e.count) + " service" + (e.count == 1 ? "" : "s") +
             " (SIGTERM, then SIGKILL to those still running after " + Seconds(e.timeout_s) + " s)";
    case EventKind::kKilled:
      if (e.signal != 0) return "launch: second " + SignalName(e.signal) + ": sending SIGKILL to " + who;
      return "launch: " + who + " did not stop within " + Seconds(e.timeout_s) + " s of SIGTERM; sending SIGKILL";
    case EventKind::kAbandoned:
      return "launch: " + who + " was still not reaped " + Seconds(e.timeout_s) +
             " s after SIGKILL; giving up on it";
    case EventKind::kStopped:
      return e.count == 0 ? "launch: every service stopped"
                          : "launch: stopped, but " + std::to_string(e.count) + " service" +
                                (e.count == 1 ? " is" : "s are") + " not reaped";
  }
  return "launch: ?";
}

// ---- Supervisor -------------------------------------------------------------------------------

Supervisor::Supervisor(std::vector<ChildSpec> children, RestartPolicy restart, StopPolicy stop,
                       ProcessControl* control, EventSink on_event)
    : restart_(restart), stop_(stop), control_(control), on_event_(std::move(on_event)) {
  std::string why;
  perennial::Check(restart_.Check(&why), "Supervisor: restart policy: " + why);
  perennial::Check(stop_.Check(&why), "Supervisor: stop policy: " + why);
  perennial::Check(control_ != nullptr, "Supervisor: no ProcessControl");
  std::set<std::string> names;
  for (ChildSpec& spec : children) {
    perennial::Check(!spec.argv.empty(), "Supervisor: child '" + spec.name + "' has no executable");
    perennial::Check(names.insert(spec.name).second, "Supervisor: child name '" + spec.name + "' is used twice");
    Child child;
    child.spec = std::move(spec);
    child.backoff_s = restart_.initial_backoff_s;
    children_.push_back(std::move(child));
  }
}

void Supervisor::Emit(Event event, int64_t now_ns) const {
  event.stamp_ns = now_ns;
  if (on_event_) on_event_(event);
}

void Supervisor::Start(int64_t now_ns) {
  for (Child& child : children_) {
    if (child.phase == Phase::kIdle && !stopping_) Launch(child, now_ns);
  }
}

void Supervisor::Launch(Child& child, int64_t now_ns) {
  std::string error;
  const int pid = control_->Spawn(child.spec, &error);
  if (pid > 0) {
    child.phase = Phase::kRunning;
    child.pid = pid;
    child.started_ns = now_ns;
    child.killed = false;
    Event e{.kind = EventKind::kStarted, .name = child.spec.name, .pid = pid, .restart = child.restarts};
    Emit(std::move(e), now_ns);
    return;
  }
  Event e{.kind = EventKind::kSpawnFailed, .name = child.spec.name, .error = error};
  ScheduleRestart(child, now_ns, 0, false, &e);
  Emit(std::move(e), now_ns);
}

void Supervisor::ScheduleRestart(Child& child, int64_t now_ns, int64_t uptime_ns, bool bad_options, Event* event) {
  if (uptime_ns >= SecondsToNs(restart_.reset_after_s)) child.backoff_s = restart_.initial_backoff_s;
  const double delay_s = bad_options ? restart_.max_backoff_s : child.backoff_s;
  child.backoff_s = std::min(2.0 * delay_s, restart_.max_backoff_s);
  child.phase = Phase::kWaiting;
  child.pid = -1;
  child.restart_at_ns = now_ns + SecondsToNs(delay_s);
  event->restart = ++child.restarts;
  event->restart_in_s = delay_s;
}

bool Supervisor::OnExit(int pid, int wait_status, int64_t now_ns) {
  const auto it = std::find_if(children_.begin(), children_.end(),
                               [pid](const Child& c) { return c.phase == Phase::kRunning && c.pid == pid; });
  if (it == children_.end()) return false;
  Child& child = *it;
  Event e{.kind = EventKind::kExited, .name = child.spec.name, .pid = pid,
          .status = ExitStatus::FromWaitStatus(wait_status)};
  if (stopping_) {
    child.phase = Phase::kDone;
    child.pid = -1;
    Emit(std::move(e), now_ns);
    MaybeReportStopped(now_ns);
    return true;
  }
  ScheduleRestart(child, now_ns, now_ns - child.started_ns, e.status.bad_options(), &e);
  Emit(std::move(e), now_ns);
  return true;
}

void Supervisor::Kill(Child& child, int64_t now_ns, int signal) {
  control_->Signal(child.pid, SIGKILL);
  child.killed = true;
  if (!any_killed_) give_up_at_ns_ = now_ns + SecondsToNs(stop_.kill_grace_s);
  any_killed_ = true;
  Emit(Event{.kind = EventKind::kKilled, .name = child.spec.name, .pid = child.pid, .signal = signal,
             .timeout_s = stop_.timeout_s},
       now_ns);
}

void Supervisor::Stop(int64_t now_ns, int signal) {
  if (stopping_) {
    if (now_ns - stop_began_ns_ < SecondsToNs(stop_.repeat_guard_s)) return;
    for (Child& child : children_) {
      if (child.phase == Phase::kRunning && !child.killed) Kill(child, now_ns, signal != 0 ? signal : SIGTERM);
    }
    return;
  }
  stopping_ = true;
  stop_began_ns_ = now_ns;
  kill_at_ns_ = now_ns + SecondsToNs(stop_.timeout_s);
  size_t running = 0;
  for (const Child& child : children_) running += child.phase == Phase::kRunning ? 1 : 0;
  Emit(Event{.kind = EventKind::kStopping, .signal = signal, .count = running, .timeout_s = stop_.timeout_s},
       now_ns);
  for (Child& child : children_) {
    if (child.phase == Phase::kRunning) {
      control_->Signal(child.pid, SIGTERM);
    } else {
      child.phase = Phase::kDone;  // a pending restart is dropped
    }
  }
  MaybeReportStopped(now_ns);
}

void Supervisor::Tick(int64_t now_ns) {
  if (!stopping_) {
    for (Child& child : children_) {
      if (child.phase == Phase::kWaiting && child.restart_at_ns <= now_ns) Launch(child, now_ns);
    }
    return;
  }
  if (now_ns >= kill_at_ns_) {
    for (Child& child : children_) {
      if (child.phase == Phase::kRunning && !child.killed) Kill(child, now_ns, 0);
    }
  }
  if (any_killed_ && now_ns >= give_up_at_ns_) {
    for (Child& child : children_) {
      if (child.phase != Phase::kRunning) continue;
      Emit(Event{.kind = EventKind::kAbandoned, .name = child.spec.name, .pid = child.pid,
                 .timeout_s = stop_.kill_grace_s},
           now_ns);
      child.phase = Phase::kDone;
      ++abandoned_;
    }
  }
  MaybeReportStopped(now_ns);
}

void Supervisor::MaybeReportStopped(int64_t now_ns) {
  if (stopped_reported_ || !finished()) return;
  stopped_reported_ = true;
  Emit(Event{.kind = EventKind::kStopped, .count = abandoned_}, now_ns);
}

std::optional<int64_t> Supervisor::NextDeadline() const {
  std::optional<int64_t> next;
  const auto earliest = [&next](int64_t t) { next = next ? std::min(*next, t) : t; };
  for (const Child& child : children_) {
    if (!stopping_ && child.phase == Phase::kWaiting) earliest(child.restart_at_ns);
    if (stopping_ && child.phase == Phase::kRunning) earliest(child.killed ? give_up_at_ns_ : kill_at_ns_);
  }
  return next;
}

bool Supervisor::finished() const {
  return stopping_ && std::none_of(children_.begin(), children_.end(),
                                   [](const Child& c) { return c.phase == Phase::kRunning; });
}

std::vector<int> Supervisor::RunningPids() const {
  std::vector<int> pids;
  for (const Child& child : children_) {
    if (child.phase == Phase::kRunning) pids.push_back(child.pid);
  }
  return pids;
}

// ---- LocalProcesses ---------------------------------------------------------------------------

void PrefixToStderr(const std::string& name, std::string_view line) {
  std::string text;
  text.reserve(name.size() + line.size() + 4);
  text.append("[").append(name).append("] ").append(line).append("\n");
  WriteAll(STDERR_FILENO, text);
}

LocalProcesses::LocalProcesses(OutputSink sink) : sink_(std::move(sink)) {}

LocalProcesses::~LocalProcesses() {
  for (auto& [pid, proc] : procs_) {
    CloseFd(&proc.out.fd);
    CloseFd(&proc.err.fd);
  }
}

int LocalProcesses::Spawn(const ChildSpec& spec, std::string* error) {
  perennial::Check(!spec.argv.empty(), "LocalProcesses::Spawn: no executable for " + spec.name);
  std::vector<std::string> args = spec.argv;
  std::vector<std::string> env = MergedEnvironment(spec.env);
  const std::vector<char*> argv = CStrings(args);
  const std::vector<char*> envp = CStrings(env);
  // Every descriptor is close-on-exec, so a child holds only its own three.
  int out[2] = {-1, -1}, err[2] = {-1, -1}, report[2] = {-1, -1};
  const auto close_all = [&] {
    for (int* fd : {&out[0], &out[1], &err[0], &err[1], &report[0], &report[1]}) CloseFd(fd);
  };
  if (pipe2(out, O_CLOEXEC) != 0 || pipe2(err, O_CLOEXEC) != 0 || pipe2(report, O_CLOEXEC) != 0) {
    *error = "pipe: " + ErrnoText(errno);
    close_all();
    return -1;
  }
  const pid_t parent = getpid();
  const pid_t pid = fork();
  if (pid < 0) {
    *error = "fork: " + ErrnoText(errno);
    close_all();
    return -1;
  }
  if (pid == 0) ExecChild(argv.data(), envp.data(), parent, out[1], err[1], report[1]);
  setpgid(pid, pid);  // the child does it too; whichever comes first, signals find the group
  CloseFd(&out[1]);
  CloseFd(&err[1]);
  CloseFd(&report[1]);
  int exec_errno = 0;
  ssize_t n = 0;
  do {
    n = ::read(report[0], &exec_errno, sizeof(exec_errno));
  } while (n < 0 && errno == EINTR);
  CloseFd(&report[0]);
  if (n > 0) {
    waitpid(pid, nullptr, 0);
    *error = "cannot execute " + spec.argv[0] + ": " + ErrnoText(exec_errno);
    close_all();
    return -1;
  }
  fcntl(out[0], F_SETFL, O_NONBLOCK);
  fcntl(err[0], F_SETFL, O_NONBLOCK);
  Proc& proc = procs_[pid];
  proc.name = spec.name;
  proc.out.fd = out[0];
  proc.err.fd = err[0];
  return pid;
}

void LocalProcesses::Signal(int pid, int signal) {
  if (pid <= 0) return;
  if (::kill(-pid, signal) != 0) ::kill(pid, signal);
}

void LocalProcesses::AddPollFds(std::vector<pollfd>* fds) const {
  for (const auto& [pid, proc] : procs_) {
    for (const Stream* s : {&proc.out, &proc.err}) {
      if (s->fd >= 0) fds->push_back(pollfd{.fd = s->fd, .events = POLLIN, .revents = 0});
    }
  }
}

void LocalProcesses::Close(const std::string& name, Stream& stream) {
  if (!stream.partial.empty()) sink_(name, stream.partial);
  stream.partial.clear();
  CloseFd(&stream.fd);
}

void LocalProcesses::Drain(const std::string& name, Stream& stream, size_t limit) {
  char buffer[8192];
  size_t total = 0;
  while (stream.fd >= 0 && total < limit) {
    const ssize_t n = ::read(stream.fd, buffer, sizeof(buffer));
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) return;
    if (n <= 0) {
      Close(name, stream);
      return;
    }
    total += static_cast<size_t>(n);
    stream.partial.append(buffer, static_cast<size_t>(n));
    size_t begin = 0;
    for (size_t nl = stream.partial.find('\n'); nl != std::string::npos; nl = stream.partial.find('\n', begin)) {
      sink_(name, std::string_view(stream.partial).substr(begin, nl - begin));
      begin = nl + 1;
    }
    stream.partial.erase(0, begin);
    if (stream.partial.size() >= kMaxLineBytes) {
      sink_(name, stream.partial);
      stream.partial.clear();
    }
  }
}

void LocalProcesses::ReadOutput() {
  for (auto& [pid, proc] : procs_) {
    Drain(proc.name, proc.out, kDrainLimitBytes);
    Drain(proc.name, proc.err, kDrainLimitBytes);
  }
}

std::vector<std::pair<int, int>> LocalProcesses::Reap() {
  std::vector<std::pair<int, int>> ended;
  for (auto it = procs_.begin(); it != procs_.end();) {
    int status = 0;
    if (waitpid(it->first, &status, WNOHANG) != it->first) {
      ++it;
      continue;
    }
    // The last words of a child come before the news of its exit.
    Proc& proc = it->second;
    for (Stream* s : {&proc.out, &proc.err}) {
      Drain(proc.name, *s, kDrainLimitBytes);
      Close(proc.name, *s);  // a helper that inherited the pipe may hold it open: do not wait for it
    }
    ended.emplace_back(it->first, status);
    it = procs_.erase(it);
  }
  return ended;
}

// ---- the loop ---------------------------------------------------------------------------------

int64_t SteadyNowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

bool RunSupervisor(Supervisor& supervisor, LocalProcesses& processes) {
  SignalFd signals;
  supervisor.Start(SteadyNowNs());
  std::vector<pollfd> fds;
  while (!supervisor.finished()) {
    fds.assign(1, pollfd{.fd = signals.fd(), .events = POLLIN, .revents = 0});
    processes.AddPollFds(&fds);
    int timeout_ms = -1;
    if (const std::optional<int64_t> deadline = supervisor.NextDeadline()) {
      // Rounded up: waking before the deadline would only loop back here.
      const int64_t wait_ns = std::max<int64_t>(0, *deadline - SteadyNowNs());
      timeout_ms = static_cast<int>(std::min<int64_t>((wait_ns + 999999) / 1000000, INT_MAX));
    }
    if (::poll(fds.data(), fds.size(), timeout_ms) < 0 && errno != EINTR) {
      throw Error("launch: poll: " + ErrnoText(errno));
    }
    for (const int signal : signals.Take()) {
      if (signal != SIGCHLD) supervisor.Stop(SteadyNowNs(), signal);
    }
    processes.ReadOutput();
    for (const auto& [pid, status] : processes.Reap()) supervisor.OnExit(pid, status, SteadyNowNs());
    supervisor.Tick(SteadyNowNs());
  }
  return supervisor.clean();
}

}  // namespace perennial::launch
