#include "perennial/dds/qos.h"

#include "perennial/common/error.h"

namespace perennial::dds {

bool QosProfileOptions::Check(std::string* why) const {
  const auto fail = [why](const std::string& reason) {
    if (why != nullptr) *why = reason;
    return false;
  };
  if (stream_depth < 1) return fail("stream_depth must be at least 1");
  if (stream_deadline_ns <= 0) return fail("stream_deadline_ns must be positive");
  if (stream_lifespan_ns <= 0) return fail("stream_lifespan_ns must be positive");
  if (integrated_depth < 1) return fail("integrated_depth must be at least 1");
  if (queue_max_samples < 1) return fail("queue_max_samples must be at least 1");
  if (queue_max_blocking_ns < 0) return fail("queue_max_blocking_ns must not be negative");
  if (state_max_blocking_ns < 0) return fail("state_max_blocking_ns must not be negative");
  return true;
}

Qos::Qos() : qos_(dds_create_qos()) {}

Qos::Qos(const Qos& other) : qos_(dds_create_qos()) { dds_copy_qos(qos_.get(), other.get()); }

Qos& Qos::operator=(const Qos& other) {
  if (this != &other) dds_copy_qos(qos_.get(), other.get());
  return *this;
}

Qos KeepLast(const Qos& base, std::int32_t depth) {
  if (depth < 1) throw InputError("history depth must be at least 1, got " + std::to_string(depth));
  Qos qos(base);
  dds_qset_history(qos.get(), DDS_HISTORY_KEEP_LAST, depth);
  return qos;
}

std::vector<std::string_view> QosProfileNames() {
  return {kStreamQos, kIntegratedQos, kStateQos, kQueueQos};
}

Qos QosForProfile(std::string_view profile, const QosProfileOptions& options) {
  std::string why;
  if (!options.Check(&why)) throw InputError("QoS profile options: " + why);
  Qos qos;
  dds_qos_t* q = qos.get();
  if (profile == kStreamQos) {
    dds_qset_reliability(q, DDS_RELIABILITY_BEST_EFFORT, 0);
    dds_qset_history(q, DDS_HISTORY_KEEP_LAST, options.stream_depth);
    dds_qset_durability(q, DDS_DURABILITY_VOLATILE);
    dds_qset_deadline(q, options.stream_deadline_ns);
    dds_qset_lifespan(q, options.stream_lifespan_ns);
  } else if (profile == kIntegratedQos) {
    dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, options.state_max_blocking_ns);
    dds_qset_history(q, DDS_HISTORY_KEEP_LAST, options.integrated_depth);
    dds_qset_durability(q, DDS_DURABILITY_VOLATILE);
    dds_qset_deadline(q, options.stream_deadline_ns);
    dds_qset_lifespan(q, options.stream_lifespan_ns);
  } else if (profile == kStateQos) {
    dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, options.state_max_blocking_ns);
    dds_qset_durability(q, DDS_DURABILITY_TRANSIENT_LOCAL);
    dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 1);
  } else if (profile == kQueueQos) {
    dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, options.queue_max_blocking_ns);
    dds_qset_durability(q, DDS_DURABILITY_VOLATILE);
    dds_qset_history(q, DDS_HISTORY_KEEP_ALL, 0);
    // Per instance as many as in total: a queue is usually one instance (one worker's inbox).
    dds_qset_resource_limits(q, options.queue_max_samples, DDS_LENGTH_UNLIMITED,
                             options.queue_max_samples);
  } else {
    throw InputError("QoS profile '" + std::string(profile) +
                     "' is not one of stream, integrated, state, queue");
  }
  return qos;
}

}  // namespace perennial::dds
