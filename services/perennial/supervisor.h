#pragma once
// Process supervision for `perennial launch`: a set of child processes kept running, restarted
// with back-off when they die, and stopped together (SIGTERM, then SIGKILL after a bound).
//
// Two layers, so that the policy is testable without processes and without a clock:
//   - Supervisor: the state machine. It is told the time and what happened (a child ended, a stop
//     was asked for) and acts through a ProcessControl (spawn, signal). It reads no clock, never
//     blocks and never waits; NextDeadline() says when it next needs Tick().
//   - LocalProcesses + RunSupervisor: the POSIX side. Children are forked and exec'ed in their own
//     process group with stdout and stderr on pipes (each line is handed on with the child's
//     name); SIGINT, SIGTERM and SIGCHLD are taken from a signalfd, and one poll() waits for
//     output, a signal or the supervisor's next deadline: no sleeping, no polling loop.
// Nothing here knows DDS or the services: cmd_launch.cc turns a launch file into ChildSpecs.
#include <poll.h>

#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace perennial::launch {

// The service executables' contract: exit status 2 means the options are bad. Restarting such a
// child at once would only fail again, so it waits the longest back-off.
inline constexpr int kBadOptionsExitCode = 2;

struct RestartPolicy {
  double initial_backoff_s = 0.5;  // delay before the first restart
  double max_backoff_s = 10.0;     // the delay doubles up to this; also the delay after bad options
  double reset_after_s = 30.0;     // a child that stayed up this long starts over from initial_backoff_s
  // False, with the field and value in *why, when the policy is unusable.
  bool Check(std::string* why) const;
};

struct StopPolicy {
  double timeout_s = 10.0;    // from SIGTERM to SIGKILL for a child that is still running
  double kill_grace_s = 5.0;  // from SIGKILL to giving up on a child that is not reaped yet
  // A second stop request sooner than this after the first is the same request: tools such as
  // timeout(1) signal both the process and its group, and that must not skip the SIGTERM.
  double repeat_guard_s = 1.0;
  bool Check(std::string* why) const;
  // The longest a stop can take (what a service manager's stop timeout must exceed).
  double BoundS() const { return timeout_s + kill_grace_s; }
};

// How a process ended, from waitpid's status.
struct ExitStatus {
  bool signaled = false;
  int value = 0;  // the exit code, or the signal number when signaled

  static ExitStatus FromWaitStatus(int wait_status);
  bool bad_options() const { return !signaled && value == kBadOptionsExitCode; }
  // "exited with status 3", "was killed by signal 9 (SIGKILL)".
  std::string Describe() const;
};

struct ChildSpec {
  std::string name;               // unique among the children; prefixes its output lines
  std::vector<std::string> argv;  // argv[0] is the executable's path
  std::vector<std::string> env;   // KEY=VALUE, set on top of the supervisor's own environment
};

enum class EventKind {
  kStarted,      // a child runs (pid, restart: 0 for the first start)
  kSpawnFailed,  // it could not be started (error); retried like an exit
  kExited,       // a child ended (status; restart_in_s unless the supervisor is stopping)
  kStopping,     // a stop began (signal that asked for it, count of children signalled)
  kKilled,       // SIGKILL sent to a child (signal != 0: a second stop request, not the timeout)
  kAbandoned,    // a SIGKILLed child was still not reaped after the grace period
  kStopped,      // every child is gone (or abandoned)
};

struct Event {
  EventKind kind = EventKind::kStarted;
  int64_t stamp_ns = 0;  // the supervisor's time of the event
  std::string name;      // the child; empty for kStopping and kStopped
  int pid = -1;
  ExitStatus status;                   // kExited
  std::string error;                   // kSpawnFailed
  int restart = 0;                     // the restart this start is, or the one now scheduled
  std::optional<double> restart_in_s;  // kExited, kSpawnFailed: the back-off (none while stopping)
  int signal = 0;                      // kStopping, kKilled
  size_t count = 0;                    // kStopping: children signalled; kStopped: children abandoned
  double timeout_s = 0.0;              // kStopping, kKilled, kAbandoned: the bound that applied
};

// The line `perennial launch` prints on stderr for an event, e.g. "launch: map-store (pid 12)
// exited with status 3; restarting in 0.5 s (restart #1)".
std::string Describe(const Event& event);

// What the Supervisor needs of the operating system; tests give it a fake.
class ProcessControl {
 public:
  virtual ~ProcessControl() = default;
  // Starts a child and returns its pid, or -1 with the reason in *error (nothing left running).
  virtual int Spawn(const ChildSpec& spec, std::string* error) = 0;
  virtual void Signal(int pid, int signal) = 0;
};

class Supervisor {
 public:
  using EventSink = std::function<void(const Event&)>;

  // `control` must outlive the supervisor. Child names must be unique (InvariantError otherwise).
  Supervisor(std::vector<ChildSpec> children, RestartPolicy restart, StopPolicy stop, ProcessControl* control,
             EventSink on_event);

  // Starts every child.
  void Start(int64_t now_ns);
  // Child `pid` ended with waitpid status `wait_status` (the caller reaped it). Returns false for a
  // pid that is not one of the running children.
  bool OnExit(int pid, int wait_status, int64_t now_ns);
  // Begins the stop: SIGTERM to every running child, pending restarts dropped. A second call
  // while stopping (after the repeat guard) SIGKILLs the children still running: an impatient
  // operator's second Ctrl-C.
  void Stop(int64_t now_ns, int signal = 0);
  // Time-driven work: restarts that are due; while stopping, SIGKILL after the stop timeout and
  // giving up after the kill grace.
  void Tick(int64_t now_ns);

  // When Tick() must run next; nullopt when only an exit or a stop request can change anything.
  std::optional<int64_t> NextDeadline() const;
  bool stopping() const { return stopping_; }
  // Stopping, and no child left running.
  bool finished() const;
  // Finished without abandoning a child.
  bool clean() const { return finished() && abandoned_ == 0; }
  std::vector<int> RunningPids() const;

 private:
  enum class Phase { kIdle, kRunning, kWaiting, kDone };
  struct Child {
    ChildSpec spec;
    Phase phase = Phase::kIdle;
    int pid = -1;
    int64_t started_ns = 0;
    int64_t restart_at_ns = 0;
    double backoff_s = 0.0;  // the delay of the next ordinary restart
    int restarts = 0;        // restarts scheduled so far
    bool killed = false;
  };

  void Launch(Child& child, int64_t now_ns);
  // Schedules the next start of `child` after a run of `uptime_ns` (0: it never ran); fills in the
  // event's restart fields.
  void ScheduleRestart(Child& child, int64_t now_ns, int64_t uptime_ns, bool bad_options, Event* event);
  void Kill(Child& child, int64_t now_ns, int signal);
  void MaybeReportStopped(int64_t now_ns);
  void Emit(Event event, int64_t now_ns) const;

  std::vector<Child> children_;
  RestartPolicy restart_;
  StopPolicy stop_;
  ProcessControl* control_;
  EventSink on_event_;
  bool stopping_ = false;
  bool stopped_reported_ = false;
  int64_t stop_began_ns_ = 0;
  int64_t kill_at_ns_ = 0;     // stop timeout: SIGKILL from then on
  int64_t give_up_at_ns_ = 0;  // set by the first SIGKILL
  bool any_killed_ = false;
  size_t abandoned_ = 0;
};

// One line of a child's output, without its newline.
using OutputSink = std::function<void(const std::string& name, std::string_view line)>;

// Writes "[name] line\n" on stderr with one write(), so lines of different children never mix.
void PrefixToStderr(const std::string& name, std::string_view line);

// Children as real processes. Each runs in its own process group (a terminal's Ctrl-C reaches
// only the supervisor, which then stops them in order), with stdin on /dev/null, stdout and stderr
// on pipes read by ReadOutput(), every signal at its default and unblocked, and a parent-death
// signal (SIGTERM), so that children do not outlive a supervisor that was SIGKILLed.
class LocalProcesses final : public ProcessControl {
 public:
  explicit LocalProcesses(OutputSink sink = PrefixToStderr);
  ~LocalProcesses() override;  // closes the pipes; stopping the children is the Supervisor's job
  LocalProcesses(const LocalProcesses&) = delete;
  LocalProcesses& operator=(const LocalProcesses&) = delete;

  // Exec failures (no such file, not executable) come back here, not as an exit status 127.
  int Spawn(const ChildSpec& spec, std::string* error) override;
  // To the child's process group (its helpers too), or to the child if it left its group.
  void Signal(int pid, int signal) override;

  // Appends the open output pipes, for poll().
  void AddPollFds(std::vector<pollfd>* fds) const;
  // Hands on every complete line that can be read without blocking.
  void ReadOutput();
  // Reaps the children that have ended, after handing on the rest of their output; returns their
  // pids with their waitpid statuses.
  std::vector<std::pair<int, int>> Reap();

 private:
  struct Stream {
    int fd = -1;
    std::string partial;  // a line still without its newline
  };
  struct Proc {
    std::string name;
    Stream out;
    Stream err;
  };
  // Reads `stream` until it would block (or `limit` bytes); closes it at end of file.
  void Drain(const std::string& name, Stream& stream, size_t limit);
  void Close(const std::string& name, Stream& stream);

  OutputSink sink_;
  std::map<int, Proc> procs_;
};

// Runs `supervisor` (whose ProcessControl is `processes`) until it has finished: starts the
// children, restarts those that die, and stops them all on SIGINT or SIGTERM. While it runs those
// signals and SIGCHLD are blocked and read from a signalfd (nothing runs in a signal handler), and
// SIGPIPE is ignored (a closed reader of the output must not kill the supervisor of live
// children); the caller's mask and dispositions are restored after. Returns supervisor.clean().
bool RunSupervisor(Supervisor& supervisor, LocalProcesses& processes);

// The steady clock in nanoseconds (the time base of the Supervisor in RunSupervisor).
int64_t SteadyNowNs();

}  // namespace perennial::launch
