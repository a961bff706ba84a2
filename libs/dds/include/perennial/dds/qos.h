#pragma once
// QoS by topic class, chosen by name and set on the topic (readers and writers inherit it):
//
//   "stream"  high-rate sensor and feature streams: best-effort, keep-last stream_depth, volatile,
//             with a deadline (a silent stream is noticed) and a lifespan (stale samples are
//             dropped rather than delivered late).
//   "integrated"  streams whose every sample counts because a reader integrates them (odometry
//             increments: a lost one bends the prior): reliable, keep-last integrated_depth,
//             volatile, with the stream class's deadline and lifespan. Keep-last, so a writer
//             never blocks on a slow reader (it drops its oldest unacknowledged sample instead),
//             and deep enough for the bursts of a step run; reliable, so a datagram lost to a full
//             socket buffer is repaired. On the vehicle only (the downlink carries none).
//   "state"   latched state (rig descriptions, map versions): reliable, transient-local,
//             keep-last 1 per key, so a late-joining reader gets the newest sample of every key.
//   "queue"   work that must not be lost (sorties, commits): reliable, keep-all, bounded by
//             queue_max_samples; a writer whose readers fall behind blocks for at most
//             queue_max_blocking_ns and then gets DDS_RETCODE_TIMEOUT: the back-pressure signal
//             (Writer::TryWrite returns false).
#include <dds/dds.h>

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

namespace perennial::dds {

struct QosProfileOptions {
  std::int32_t stream_depth = 8;
  // A camera at 10-20 Hz that is silent for a second is down, not jittery.
  std::int64_t stream_deadline_ns = 1'000'000'000;
  // A localization prior older than two seconds misleads more than it helps.
  std::int64_t stream_lifespan_ns = 2'000'000'000;
  // The integrated class's history (writers' and readers'): a pose solver busy with a frame for a
  // few milliseconds finds a step run's burst of increments (~500 samples/s) ahead of it.
  std::int32_t integrated_depth = 64;
  std::int32_t queue_max_samples = 256;
  std::int64_t queue_max_blocking_ns = 100'000'000;
  // How long a reliable state writer may block on a slow reader before giving up.
  std::int64_t state_max_blocking_ns = 1'000'000'000;

  bool Check(std::string* why) const;
};

// An owned dds_qos_t; copyable (deep copy).
class Qos {
 public:
  Qos();
  Qos(const Qos& other);
  Qos& operator=(const Qos& other);
  Qos(Qos&&) noexcept = default;
  Qos& operator=(Qos&&) noexcept = default;
  ~Qos() = default;

  dds_qos_t* get() { return qos_.get(); }
  const dds_qos_t* get() const { return qos_.get(); }

 private:
  struct Deleter {
    void operator()(dds_qos_t* qos) const { dds_delete_qos(qos); }
  };
  std::unique_ptr<dds_qos_t, Deleter> qos_;
};

inline constexpr std::string_view kStreamQos = "stream";
inline constexpr std::string_view kIntegratedQos = "integrated";
inline constexpr std::string_view kStateQos = "state";
inline constexpr std::string_view kQueueQos = "queue";

// "stream", "integrated", "state", "queue".
std::vector<std::string_view> QosProfileNames();

// Throws InputError for an unknown profile name or options that fail Check().
Qos QosForProfile(std::string_view profile, const QosProfileOptions& options = {});

// How many samples per instance the reader of a per-vehicle "state" topic that carries one
// answer per frame (requests, selections, fixes, rigs) keeps. Keep-last 1 is the class's
// history, and a reader's history is shared by every writer of an instance: any other writer's
// sample arriving before the take displaces the valid one. A malformed sample no longer can
// (a typed reader admits only samples it converts, topic.h), but a well-formed one the service
// then refuses still does (another process's answer to an older request, a replayed sample), and
// the vehicle would wait a whole selection timeout for an answer that was delivered
// (bench/malformed measured one play in four before either fix). The writers keep 1 (a late
// joiner and the link get the newest only); these readers take all and use the newest valid
// sample.
inline constexpr std::int32_t kAnswerReaderDepth = 16;

// `base` with history keep-last `depth`.
Qos KeepLast(const Qos& base, std::int32_t depth);

}  // namespace perennial::dds
