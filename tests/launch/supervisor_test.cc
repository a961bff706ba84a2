// The supervision policy of `perennial launch` stepped with a fake clock and fake processes
// (Supervisor), and the POSIX layer (LocalProcesses) on small shell children.
#include "supervisor.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <map>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "perennial/common/error.h"

namespace perennial::launch {
namespace {

constexpr int64_t kS = 1'000'000'000;

int Exited(int code) { return W_EXITCODE(code, 0); }
int Killed(int signal) { return W_EXITCODE(0, signal); }

class FakeProcesses : public ProcessControl {
 public:
  int Spawn(const ChildSpec& spec, std::string* error) override {
    if (failing.contains(spec.name)) {
      *error = "cannot execute " + spec.argv[0] + ": No such file or directory";
      return -1;
    }
    spawned.push_back(spec.name);
    pids[spec.name] = next_pid;
    return next_pid++;
  }
  void Signal(int pid, int signal) override { signals.emplace_back(pid, signal); }

  std::set<std::string> failing;
  std::vector<std::string> spawned;
  std::map<std::string, int> pids;  // the newest pid of each child
  std::vector<std::pair<int, int>> signals;
  int next_pid = 100;
};

class SupervisorTest : public ::testing::Test {
 protected:
  Supervisor Make(std::vector<std::string> names) {
    std::vector<ChildSpec> children;
    for (const std::string& n : names) children.push_back({.name = n, .argv = {"/bin/" + n}});
    return Supervisor(std::move(children), restart_, stop_, &processes_, [this](const Event& e) {
      events_.push_back(e);
      lines_.push_back(Describe(e));
    });
  }
  const Event& Last() const { return events_.back(); }

  RestartPolicy restart_{.initial_backoff_s = 0.5, .max_backoff_s = 4.0, .reset_after_s = 30.0};
  StopPolicy stop_{.timeout_s = 10.0, .kill_grace_s = 5.0, .repeat_guard_s = 1.0};
  FakeProcesses processes_;
  std::vector<Event> events_;
  std::vector<std::string> lines_;
};

TEST_F(SupervisorTest, PoliciesRefuseUnusableValues) {
  std::string why;
  EXPECT_TRUE(RestartPolicy{}.Check(&why));
  EXPECT_FALSE((RestartPolicy{.initial_backoff_s = 0.0}).Check(&why));
  EXPECT_NE(why.find("initial_backoff_s = 0"), std::string::npos) << why;
  EXPECT_FALSE((RestartPolicy{.initial_backoff_s = 2.0, .max_backoff_s = 1.0}).Check(&why));
  EXPECT_NE(why.find("max_backoff_s = 1"), std::string::npos) << why;
  EXPECT_FALSE((RestartPolicy{.reset_after_s = -1.0}).Check(&why));
  EXPECT_TRUE(StopPolicy{}.Check(&why));
  EXPECT_FALSE((StopPolicy{.timeout_s = 0.0}).Check(&why));
  EXPECT_THROW(Make({"a", "a"}), InvariantError);
}

TEST_F(SupervisorTest, ADyingChildIsRestartedWithABackoffThatDoublesUpToTheMaximum) {
  Supervisor s = Make({"a"});
  s.Start(0);
  ASSERT_EQ(processes_.spawned.size(), 1u);
  EXPECT_EQ(lines_.back(), "launch: started a (pid 100)");
  EXPECT_FALSE(s.NextDeadline());  // nothing to do until something happens

  int64_t now = 0;
  int pid = 100;
  for (const double expected : {0.5, 1.0, 2.0, 4.0, 4.0}) {
    now += kS;  // up for one second: far from reset_after_s
    ASSERT_TRUE(s.OnExit(pid, Exited(3), now));
    ASSERT_EQ(Last().kind, EventKind::kExited);
    ASSERT_TRUE(Last().restart_in_s);
    EXPECT_DOUBLE_EQ(*Last().restart_in_s, expected);
    const int n = Last().restart;
    char line[160];
    std::snprintf(line, sizeof(line), "launch: a (pid %d) exited with status 3; restarting in %g s (restart #%d)",
                  pid, expected, n);
    EXPECT_EQ(lines_.back(), line);
    const int64_t due = now + static_cast<int64_t>(expected * kS);
    ASSERT_EQ(s.NextDeadline(), due);
    s.Tick(due - 1);
    EXPECT_EQ(processes_.spawned.size(), static_cast<size_t>(n));  // not yet
    now = due;
    s.Tick(now);
    ASSERT_EQ(processes_.spawned.size(), static_cast<size_t>(n + 1));
    pid = processes_.pids["a"];
    EXPECT_EQ(lines_.back(), "launch: restarted a (pid " + std::to_string(pid) + ") (restart #" + std::to_string(n) + ")");
  }
}

TEST_F(SupervisorTest, TheBackoffStartsOverAfterTheChildStayedUp) {
  Supervisor s = Make({"a"});
  s.Start(0);
  s.OnExit(100, Exited(1), kS);  // 0.5 s
  s.Tick(2 * kS);
  s.OnExit(101, Exited(1), 3 * kS);  // 1 s
  EXPECT_DOUBLE_EQ(*Last().restart_in_s, 1.0);
  s.Tick(4 * kS);
  s.OnExit(102, Exited(1), 4 * kS + 30 * kS);  // up for reset_after_s
  EXPECT_DOUBLE_EQ(*Last().restart_in_s, 0.5);
  EXPECT_EQ(Last().restart, 3);  // restarts keep counting
}

TEST_F(SupervisorTest, BadOptionsWaitTheLongestBackoffAndSaySo) {
  Supervisor s = Make({"a"});
  s.Start(0);
  s.OnExit(100, Exited(kBadOptionsExitCode), kS);
  EXPECT_TRUE(Last().status.bad_options());
  EXPECT_DOUBLE_EQ(*Last().restart_in_s, 4.0);
  EXPECT_EQ(lines_.back(),
            "launch: a (pid 100) exited with status 2: its options are bad (see its messages above), so it waits the "
            "longest back-off; restarting in 4 s (restart #1)");
  s.Tick(5 * kS);
  s.OnExit(101, Exited(1), 6 * kS);  // and stays at the maximum until it runs for reset_after_s
  EXPECT_DOUBLE_EQ(*Last().restart_in_s, 4.0);
}

TEST_F(SupervisorTest, ADeathBySignalIsNamed) {
  Supervisor s = Make({"a"});
  s.Start(0);
  s.OnExit(100, Killed(SIGKILL), kS);
  EXPECT_EQ(lines_.back(), "launch: a (pid 100) was killed by signal 9 (SIGKILL); restarting in 0.5 s (restart #1)");
  EXPECT_FALSE(s.OnExit(100, Exited(0), kS)) << "no longer running";
  EXPECT_FALSE(s.OnExit(4242, Exited(0), kS)) << "not a child";
}

TEST_F(SupervisorTest, AChildThatCannotBeStartedIsRetriedWithBackoff) {
  processes_.failing.insert("b");
  Supervisor s = Make({"a", "b"});
  s.Start(0);
  EXPECT_EQ(processes_.spawned, std::vector<std::string>{"a"});
  ASSERT_EQ(Last().kind, EventKind::kSpawnFailed);
  EXPECT_EQ(lines_.back(),
            "launch: could not start b: cannot execute /bin/b: No such file or directory; restarting in 0.5 s "
            "(restart #1)");
  processes_.failing.clear();
  s.Tick(kS / 2);
  EXPECT_EQ(processes_.spawned, (std::vector<std::string>{"a", "b"}));
}

TEST_F(SupervisorTest, StopSendsSigtermThenSigkillAfterTheTimeout) {
  Supervisor s = Make({"a", "b", "c"});
  s.Start(0);
  s.OnExit(102, Exited(1), kS);  // c waits for its restart
  s.Stop(2 * kS, SIGINT);
  EXPECT_EQ(lines_.back(),
            "launch: SIGINT: stopping 2 services (SIGTERM, then SIGKILL to those still running after 10 s)");
  EXPECT_EQ(processes_.signals, (std::vector<std::pair<int, int>>{{100, SIGTERM}, {101, SIGTERM}}));
  EXPECT_EQ(s.NextDeadline(), 12 * kS);
  s.Tick(5 * kS);
  EXPECT_EQ(processes_.spawned.size(), 3u) << "a pending restart is dropped by the stop";

  EXPECT_TRUE(s.OnExit(100, Exited(0), 3 * kS));
  EXPECT_EQ(lines_.back(), "launch: a (pid 100) stopped: it exited with status 0");
  EXPECT_FALSE(s.finished());
  s.Tick(12 * kS - 1);
  EXPECT_EQ(processes_.signals.size(), 2u);
  s.Tick(12 * kS);
  ASSERT_EQ(processes_.signals.size(), 3u);
  EXPECT_EQ(processes_.signals.back(), std::make_pair(101, SIGKILL));
  EXPECT_EQ(lines_.back(), "launch: b (pid 101) did not stop within 10 s of SIGTERM; sending SIGKILL");
  EXPECT_EQ(s.NextDeadline(), 17 * kS);  // the kill grace
  s.OnExit(101, Killed(SIGKILL), 12 * kS);
  EXPECT_TRUE(s.finished());
  EXPECT_TRUE(s.clean());
  EXPECT_EQ(lines_.back(), "launch: every service stopped");
  EXPECT_FALSE(s.NextDeadline());
}

TEST_F(SupervisorTest, ASecondStopRequestKillsAtOnceButNotAnEchoOfTheFirst) {
  Supervisor s = Make({"a"});
  s.Start(0);
  s.Stop(kS, SIGTERM);
  s.Stop(kS + kS / 2, SIGTERM);  // within the repeat guard: the same request
  EXPECT_EQ(processes_.signals.size(), 1u);
  s.Stop(3 * kS, SIGINT);
  EXPECT_EQ(processes_.signals.back(), std::make_pair(100, SIGKILL));
  EXPECT_EQ(lines_.back(), "launch: second SIGINT: sending SIGKILL to a (pid 100)");
}

TEST_F(SupervisorTest, AChildThatIsNotReapedAfterSigkillIsGivenUpOn) {
  Supervisor s = Make({"a"});
  s.Start(0);
  s.Stop(0, SIGTERM);
  s.Tick(10 * kS);
  s.Tick(15 * kS);
  EXPECT_TRUE(s.finished());
  EXPECT_FALSE(s.clean());
  EXPECT_EQ(lines_[lines_.size() - 2], "launch: a (pid 100) was still not reaped 5 s after SIGKILL; giving up on it");
  EXPECT_EQ(lines_.back(), "launch: stopped, but 1 service is not reaped");
}

TEST_F(SupervisorTest, AStopWithNothingRunningFinishesAtOnce) {
  processes_.failing.insert("a");
  Supervisor s = Make({"a"});
  s.Start(0);
  s.Stop(0, SIGINT);
  EXPECT_TRUE(s.clean());
  EXPECT_TRUE(processes_.signals.empty());
}

// ---- LocalProcesses on real (shell) children ----------------------------------------------------

struct Ran {
  std::vector<std::pair<std::string, std::string>> lines;
  std::map<int, int> status;  // pid -> waitpid status
};

// Runs the children of `specs` to their end (bounded), collecting their output.
Ran RunToEnd(const std::vector<ChildSpec>& specs) {
  Ran ran;
  LocalProcesses processes([&ran](const std::string& name, std::string_view line) {
    ran.lines.emplace_back(name, std::string(line));
  });
  std::vector<int> pids;
  for (const ChildSpec& spec : specs) {
    std::string error;
    const int pid = processes.Spawn(spec, &error);
    EXPECT_GT(pid, 0) << error;
    pids.push_back(pid);
  }
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (ran.status.size() < pids.size() && std::chrono::steady_clock::now() < deadline) {
    std::vector<pollfd> fds;
    processes.AddPollFds(&fds);
    if (fds.empty()) {
      // Every pipe is at its end, so the children are ending: wait for one without reaping it
      // (Reap() does that).
      for (int pid : pids) {
        siginfo_t info{};
        if (!ran.status.contains(pid)) waitid(P_PID, static_cast<id_t>(pid), &info, WEXITED | WNOWAIT);
      }
    } else {
      poll(fds.data(), fds.size(), 1000);
      processes.ReadOutput();
    }
    for (const auto& [pid, status] : processes.Reap()) ran.status[pid] = status;
  }
  return ran;
}

TEST(LocalProcesses, OutputIsHandedOnLineByLineAndTheExitStatusIsReaped) {
  const Ran ran = RunToEnd({{.name = "talker",
                             .argv = {"/bin/sh", "-c", "echo one; printf 'two\\nthr'; echo ee >&2; exit 3"}}});
  ASSERT_EQ(ran.status.size(), 1u);
  EXPECT_EQ(ExitStatus::FromWaitStatus(ran.status.begin()->second).Describe(), "exited with status 3");
  std::vector<std::string> out;
  for (const auto& [name, line] : ran.lines) {
    EXPECT_EQ(name, "talker");
    out.push_back(line);
  }
  std::sort(out.begin(), out.end());  // stdout and stderr are two pipes: their order is not kept
  EXPECT_EQ(out, (std::vector<std::string>{"ee", "one", "thr", "two"}));
}

TEST(LocalProcesses, AChildGetsItsEnvironmentAndDefaultSignalsWhateverTheParentBlocks) {
  sigset_t term, old;
  sigemptyset(&term);
  sigaddset(&term, SIGTERM);
  sigprocmask(SIG_BLOCK, &term, &old);  // as RunSupervisor does: it must not reach the child
  const Ran ran = RunToEnd({{.name = "env", .argv = {"/bin/sh", "-c", "echo \"$PERENNIAL_X\""},
                             .env = {"PERENNIAL_X=from-launch"}},
                            {.name = "term", .argv = {"/bin/sh", "-c", "kill -TERM $$; echo survived"}}});
  sigprocmask(SIG_SETMASK, &old, nullptr);
  ASSERT_EQ(ran.status.size(), 2u);
  std::vector<std::string> kinds;
  for (const auto& [pid, status] : ran.status) kinds.push_back(ExitStatus::FromWaitStatus(status).Describe());
  std::sort(kinds.begin(), kinds.end());
  EXPECT_EQ(kinds, (std::vector<std::string>{"exited with status 0", "was killed by signal 15 (SIGTERM)"}));
  EXPECT_EQ(ran.lines, (std::vector<std::pair<std::string, std::string>>{{"env", "from-launch"}}));
}

TEST(LocalProcesses, AnExecutableThatCannotRunIsReportedBySpawn) {
  LocalProcesses processes([](const std::string&, std::string_view) {});
  std::string error;
  EXPECT_EQ(processes.Spawn({.name = "ghost", .argv = {"/nonexistent/perennial-ghost"}}, &error), -1);
  EXPECT_EQ(error, "cannot execute /nonexistent/perennial-ghost: No such file or directory");
}

}  // namespace
}  // namespace perennial::launch
