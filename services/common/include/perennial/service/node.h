#pragma once
// One service of the mesh: a thin adapter that binds typed topics to library calls, with a
// lifecycle (rclcpp's: unconfigured -> inactive -> active -> finalized) and the counters every
// service reports in its status.
//
// The same Node runs
//   - as its own process (runner.h: options file, signals, a waitset loop),
//   - several in one process (tests: each has its own participant or shares one),
//   - stepped (replay tests): the caller writes inputs, waits until they have arrived, and calls
//     SpinOnce(). SpinOnce reads no clock and never blocks: what has arrived decides what it does.
//     Time-driven work (a timeout, a retry) happens only in Tick(now), which the runner calls and
//     a stepped test calls only when it wants to.
//
// A bad message never brings a service down: a sample that does not decode or validate, or that
// the library refuses (an InputError), is counted as rejected, logged the first time its kind
// occurs, and the service goes on.
#include <cstdint>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "perennial/common/yaml_fields.h"
#include "perennial/dds/domain.h"
#include "perennial/dds/topic.h"
#include "perennial/msg/messages_service.h"

namespace perennial::service {

// The lifecycle's states are those the status carries (msg::LifecycleStateName names them).
using LifecycleState = msg::LifecycleState;

struct Counters {
  uint64_t samples_in = 0;
  uint64_t samples_out = 0;
  uint64_t samples_rejected = 0;
  uint64_t errors = 0;
  std::string last_error;
};

class Node {
 public:
  // `kind` is the service ("landmark-selector"), `name` the instance, unique on the domain
  // ("landmark-selector/1"). The participant must outlive the node.
  Node(std::string kind, std::string name, const dds::Participant& participant);
  virtual ~Node();
  Node(const Node&) = delete;
  Node& operator=(const Node&) = delete;

  // Lifecycle transitions. Each returns false, with the reason in *error, when it fails; a
  // failed Configure leaves the node unconfigured (bad options name the file and field), a failed
  // Activate leaves it inactive. Transitions from the wrong state fail too.
  bool Configure(const YAML::Node& options, const std::string& subject, std::string* error);
  bool Activate(std::string* error);
  bool Deactivate(std::string* error);
  // From any state: deactivates if active, flushes, and finalizes. Idempotent.
  void Shutdown();

  // Handles what has arrived; does nothing unless active. Returns the samples handled.
  size_t SpinOnce();
  // Time-driven work (timeouts, retries); `now_ns` is steady time. Default: nothing.
  virtual void Tick(int64_t now_ns);

  // Publishes the status (latched, and the writer asserts liveliness) with this stamp.
  void PublishStatus(int64_t stamp_ns);
  // The service changed something a peer waits to see in its status (RequestStatus): the runner
  // publishes at once instead of at the next period.
  bool status_requested() const { return status_requested_; }

  // The options in effect after Configure, as YAML (printed at start).
  virtual std::string EffectiveOptions() const = 0;
  // Service-specific counters for the status (a JSON object).
  virtual nlohmann::json Detail() const;

  LifecycleState state() const { return state_; }
  const std::string& kind() const { return kind_; }
  const std::string& name() const { return name_; }
  const Counters& counters() const { return counters_; }
  // The readers whose data should wake the runner (valid after Configure).
  const std::vector<const dds::ReaderBase*>& readers() const { return readers_; }

 protected:
  // Reads the options (throw InputError for bad ones: fields.Fail) and creates readers and
  // writers (Watch the readers).
  virtual void OnConfigure(YamlFields& options) = 0;
  virtual void OnActivate() {}
  virtual void OnDeactivate() {}
  // Commits or flushes what must not be lost.
  virtual void OnShutdown() {}
  virtual size_t OnSpin() = 0;

  const dds::Participant& participant() const { return participant_; }
  void Watch(const dds::ReaderBase& reader) { readers_.push_back(&reader); }
  void CountIn(uint64_t n = 1) { counters_.samples_in += n; }
  void CountOut(uint64_t n = 1) { counters_.samples_out += n; }
  void RequestStatus() { status_requested_ = true; }
  // A refused sample: counted, and logged on stderr the first time `what` occurs.
  void Reject(std::string_view what, const std::string& why);
  // A failure of the service's own work (not the input's fault): counted and logged.
  void CountError(const std::string& why);

  // Takes every sample of `reader` and hands each to `handle`; samples that fail to convert,
  // and those `handle` refuses with InputError, are rejected under `what`. Returns how many
  // were taken.
  template <typename T, typename Fn>
  size_t TakeEach(dds::Reader<T>& reader, std::string_view what, Fn&& handle) {
    size_t n = 0;
    for (;;) {
      dds::TakeStats stats;
      std::vector<T> samples = reader.Take(64, &stats);
      if (stats.rejected > 0) {
        // Malformed (the reader's admission refused it) apart from well-formed but refused by
        // `handle`: a valid-looking sample the service refused is the one to look into.
        counters_.samples_in += stats.rejected;
        const std::string kind = std::string(what) + " (malformed)";
        for (size_t i = 0; i < stats.rejected; ++i) Reject(kind, "does not validate: " + stats.first_error);
      }
      if (samples.empty() && stats.rejected == 0 && stats.invalid == 0) break;
      for (T& sample : samples) {
        ++n;
        CountIn();
        try {
          handle(sample);
        } catch (const InputError& e) {
          Reject(what, e.what());
        }
      }
    }
    return n;
  }

 private:
  std::string kind_;
  std::string name_;
  const dds::Participant& participant_;
  LifecycleState state_ = LifecycleState::kUnconfigured;
  Counters counters_;
  bool status_requested_ = false;
  std::map<std::string, uint64_t, std::less<>> rejected_by_kind_;
  std::vector<const dds::ReaderBase*> readers_;
  struct StatusWriter;
  std::unique_ptr<StatusWriter> status_;
};

}  // namespace perennial::service
