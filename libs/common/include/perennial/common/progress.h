#pragma once
// Progress of long jobs. Libraries report it to their caller through a ProgressCallback and never
// print; the command-line tools show it on stderr (stdout is kept for machine-readable results)
// with a ProgressPrinter, services log it or leave it unset.
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <string_view>

namespace perennial {

// Progress of a job, called on the thread that runs it. A job is a sequence of steps, one at a
// time; the calls with the same `phase` (a label such as "localize sortie_01.mcap") report one
// step: `done` units of `total` (0 when its size is not known). A step ends when `done` reaches
// a non-zero `total`, or when the next step begins. An empty callback reports nothing.
using ProgressCallback = std::function<void(std::string_view phase, uint64_t done, uint64_t total)>;

// Calls `progress` when it is set.
inline void ReportProgress(const ProgressCallback& progress, std::string_view phase, uint64_t done,
                           uint64_t total) {
  if (progress) progress(phase, done, total);
}

class Progress {
 public:
  // `total` may be 0 when unknown. `enabled` false makes every call a no-op (tests, --quiet).
  Progress(std::string label, uint64_t total, bool enabled = true);
  ~Progress();
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  void Update(uint64_t done);
  void Advance(uint64_t by = 1) { Update(done_ + by); }
  void Finish();

 private:
  void Print(bool final_line);

  std::string label_;
  uint64_t total_;
  uint64_t done_ = 0;
  bool enabled_;
  bool finished_ = false;
  bool printed_ = false;
  bool tty_;
  std::chrono::steady_clock::time_point start_;
  std::chrono::steady_clock::time_point last_print_;
};

// Shows the steps reported to its callback on stderr, one Progress line per step: a step's line
// ends when the step does (see ProgressCallback), or at Finish (or destruction), which a caller
// calls once the job has returned so that its last step is timed right. `enabled` false: a
// callback that shows nothing (--quiet).
class ProgressPrinter {
 public:
  explicit ProgressPrinter(bool enabled = true);
  ~ProgressPrinter();
  ProgressPrinter(const ProgressPrinter&) = delete;
  ProgressPrinter& operator=(const ProgressPrinter&) = delete;

  // Valid while the printer lives; empty when the printer is disabled.
  ProgressCallback Callback();
  void Finish();

 private:
  struct Step;
  void Report(std::string_view phase, uint64_t done, uint64_t total);

  bool enabled_;
  std::unique_ptr<Step> step_;  // the step shown now
};

}  // namespace perennial
