#include "perennial/common/progress.h"

#include <unistd.h>

#include <cstdio>

namespace perennial {

Progress::Progress(std::string label, uint64_t total, bool enabled)
    : label_(std::move(label)),
      total_(total),
      enabled_(enabled),
      tty_(isatty(STDERR_FILENO) != 0),
      start_(std::chrono::steady_clock::now()),
      last_print_(start_) {}

Progress::~Progress() { Finish(); }

void Progress::Update(uint64_t done) {
  done_ = done;
  if (!enabled_ || finished_) return;
  const auto now = std::chrono::steady_clock::now();
  // Terminals refresh often; logs (CI) get a line every few seconds so they stay readable. The
  // first line comes at once: a log shows what runs now, not only what has finished (a hung
  // step, or what a killed process was doing: bench/chaos reads it).
  const auto period = tty_ ? std::chrono::milliseconds(200) : std::chrono::milliseconds(3000);
  if (!printed_ || now - last_print_ >= period) {
    printed_ = true;
    last_print_ = now;
    Print(false);
  }
}

void Progress::Finish() {
  if (!enabled_ || finished_) return;
  finished_ = true;
  Print(true);
}

void Progress::Print(bool final_line) {
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  const char* end = final_line ? "\n" : (tty_ ? "\r" : "\n");
  if (total_ > 0) {
    std::fprintf(stderr, "%s: %llu/%llu (%.0f%%) %.1f s%s", label_.c_str(),
                 static_cast<unsigned long long>(done_), static_cast<unsigned long long>(total_),
                 100.0 * static_cast<double>(done_) / static_cast<double>(total_), seconds, end);
  } else {
    std::fprintf(stderr, "%s: %llu %.1f s%s", label_.c_str(),
                 static_cast<unsigned long long>(done_), seconds, end);
  }
  std::fflush(stderr);
}

struct ProgressPrinter::Step {
  std::string phase;
  uint64_t total;
  Progress progress;
  Step(std::string_view name, uint64_t size) : phase(name), total(size), progress(phase, size) {}
};

ProgressPrinter::ProgressPrinter(bool enabled) : enabled_(enabled) {}

ProgressPrinter::~ProgressPrinter() { Finish(); }

ProgressCallback ProgressPrinter::Callback() {
  if (!enabled_) return {};
  return [this](std::string_view phase, uint64_t done, uint64_t total) { Report(phase, done, total); };
}

void ProgressPrinter::Finish() { step_.reset(); }

void ProgressPrinter::Report(std::string_view phase, uint64_t done, uint64_t total) {
  if (step_ == nullptr || step_->phase != phase) step_ = std::make_unique<Step>(phase, total);
  step_->progress.Update(done);
  // The step is over: its final line now, and a later call of the same phase is a new step.
  if (step_->total > 0 && done >= step_->total) step_.reset();
}

}  // namespace perennial
