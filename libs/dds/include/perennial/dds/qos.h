#pragma once
// QoS by topic class, chosen by name and set on the topic (readers and writers inherit it):
//
//   "stream"  high-rate sensor and feature streams: best-effort, keep-last stream_depth, volatile,
//             with a deadline (a silent stream is noticed) and a lifespan (stale samples are
//             dropped rather than delivered late).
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
inline constexpr std::string_view kStateQos = "state";
inline constexpr std::string_view kQueueQos = "queue";

// "stream", "state", "queue".
std::vector<std::string_view> QosProfileNames();

// Throws InputError for an unknown profile name or options that fail Check().
Qos QosForProfile(std::string_view profile, const QosProfileOptions& options = {});

// How many samples per instance the reader of a per-vehicle "state" topic that carries one
// answer per frame (requests, selections, fixes, rigs) keeps. Keep-last 1 is the class's
// history, and a reader's history is shared by every writer of an instance: any other writer's
// sample (a faulty or malformed one, which the reader then refuses) arriving before the take
// displaces the valid one, and the vehicle waits a whole selection timeout for an answer that
// was delivered (bench/malformed measured it: one play in four lost a selection to the stream).
// The writers keep 1 (a late joiner and the link get the newest only); these readers take all
// and use the newest valid sample.
inline constexpr std::int32_t kAnswerReaderDepth = 16;

// How many samples the readers that integrate a stream (the odometry service's wheel odometry,
// the pose solver's odometry) keep, over the stream class's 8: each sample counts (a lost one
// bends the prior), and a faulty writer of the same instance adds its samples to the history
// between two takes. bench/malformed replays malformed odometry at the rate of a recorded
// `play --step` run (~500 samples/s in bursts) and measured a play whose prior lost a sample at
// depth 8: a pose solver busy with a frame for ~5 ms then finds ~12 of them ahead of the valid
// ones.
inline constexpr std::int32_t kIntegratedStreamReaderDepth = 64;

// `base` with history keep-last `depth`.
Qos KeepLast(const Qos& base, std::int32_t depth);

}  // namespace perennial::dds
