#pragma once
// Typed topics, writers and readers over the Cyclone DDS C API, partitions, and bounded waits.
//
//   Participant participant(domain);
//   Topic topic(participant, topics::kMapVersion);     // name and QoS from topics.h
//   Writer<msg::MapVersion> writer(participant, topic);
//   Reader<msg::MapVersion> reader(participant, topic);
//   writer.Write(version);                        // validates, then dds_write
//   if (reader.WaitForData(100ms)) for (auto& v : reader.Take()) ...
//
//   Topic pose(participant, topics::kPoseEstimate);    // per vehicle
//   Writer<msg::PoseEstimate> out(participant, pose, VehiclePartition("v7"));
//   Reader<msg::PoseEstimate> all(participant, pose, AllVehiclesPartition());
//
// Readers and writers take the topic's QoS unless given their own. Every wait is bounded by a
// timeout; nothing here sleeps.
#include <dds/dds.h>

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "perennial/dds/domain.h"
#include "perennial/dds/entity.h"
#include "perennial/dds/error.h"
#include "perennial/dds/qos.h"
#include "perennial/dds/traits.h"

namespace perennial::dds {

// What a topic of the mesh is: its name, its QoS class (a profile of qos.h) and whether it lives
// in each vehicle's partition (per_vehicle) or in the default one. The mesh's table of them is
// perennial/dds/topics.h.
template <TopicType T>
struct TopicSpec {
  std::string_view name;
  std::string_view qos;
  bool per_vehicle = false;
};

// The DDS partitions of a writer's publisher or a reader's subscriber. A writer and a reader
// match only when they share one; no names is the default partition "". A reader's names may
// hold the wildcards '*' and '?' ("vehicle/*" matches every vehicle); a writer's may not: a
// sample goes to the partitions it names, never to every vehicle's readers by accident (and
// DDS does not match a wildcard against another wildcard).
struct Partitions {
  std::vector<std::string> names;
  bool empty() const { return names.empty(); }
};

template <TopicType T>
class Topic {
 public:
  // The topic of `spec`, with the QoS of its class.
  Topic(const Participant& participant, const TopicSpec<T>& spec,
        const QosProfileOptions& options = {})
      : Topic(participant, std::string(spec.name), spec.qos, options) {
    per_vehicle_ = spec.per_vehicle;
  }
  // `profile` is a QoS profile name (qos.h).
  Topic(const Participant& participant, std::string name, std::string_view profile,
        const QosProfileOptions& options = {})
      : Topic(participant, std::move(name), QosForProfile(profile, options)) {}
  Topic(const Participant& participant, std::string name, Qos qos)
      : name_(std::move(name)), qos_(std::move(qos)) {
    entity_ = Entity(DdsCheck(dds_create_topic(participant.handle(), TopicTraits<T>::Descriptor(),
                                               name_.c_str(), qos_.get(), nullptr),
                              "dds_create_topic(" + name_ + ")"));
  }

  const std::string& name() const { return name_; }
  const Qos& qos() const { return qos_; }
  // Readers and writers of a per-vehicle topic must be given partitions.
  bool per_vehicle() const { return per_vehicle_; }
  dds_entity_t handle() const { return entity_.handle(); }

 private:
  std::string name_;
  Qos qos_;
  bool per_vehicle_ = false;
  Entity entity_;
};

// What a Take/Read left out: samples without data (dispose/unregister notices) and samples that
// failed conversion or validation (a bad message is counted and skipped, never thrown).
struct TakeStats {
  std::size_t invalid = 0;
  std::size_t rejected = 0;
  std::string first_error;
};

// A typed reader's admission check: samples its conversion refuses are counted here by the
// topic filter, in Cyclone's delivery path, and never enter the reader's history.
class Refusals {
 public:
  void Add(const char* why);
  // Moves the count (and the first error, when `stats` has none yet) into `stats`.
  void DrainInto(TakeStats* stats);
  // Every refusal since the reader was made.
  std::uint64_t total();

 private:
  std::mutex mutex_;
  std::size_t count_ = 0;
  std::uint64_t total_ = 0;
  std::string first_error_;
};

// The untyped part of a reader.
class ReaderBase {
 public:
  // Waits at most `timeout` for a sample that has not been read or taken yet.
  bool WaitForData(std::chrono::nanoseconds timeout) const;
  // Waits at most `timeout` until at least `count` writers match; returns whether they did.
  bool WaitForWriters(std::uint32_t count, std::chrono::nanoseconds timeout) const;
  std::uint32_t MatchedWriters() const;
  // Samples Cyclone dropped before any take, since the reader was made: `lost` in transit (a
  // best-effort sample whose fragments did not all arrive, a gap in a writer's sequence; Cyclone
  // counts the samples a topic filter drops as lost too, so the admission's refusals, which are
  // counted as rejected, are left out) and `rejected` for the reader's resource limits. A
  // keep-last history that overwrites a sample not yet taken counts in neither: a stream that
  // must not lose samples shows that as a gap of its own (the odometry increments' stamps).
  struct Losses {
    std::uint64_t lost = 0;
    std::uint64_t rejected = 0;
  };
  Losses DroppedByDds() const;

  // Takes up to `max` samples as the serialized bytes Cyclone received (CDR with encapsulation
  // header, exactly what perennial::msg::Encode produces for the same sample): the recorder's
  // path to MCAP without a decode/encode round trip.
  std::vector<std::vector<std::uint8_t>> TakeSerialized(std::size_t max = 64,
                                                        TakeStats* stats = nullptr);

  dds_entity_t handle() const { return reader_.handle(); }
  // Triggers while the reader holds samples not yet read or taken (for WaitSet::Attach).
  dds_entity_t data_condition() const { return condition_.handle(); }

 protected:
  // Throws InvariantError for a per-vehicle topic without partitions.
  ReaderBase(const Participant& participant, dds_entity_t topic, const std::string& topic_name,
             bool per_vehicle, const Qos& qos, const Partitions& partitions);

  // A reader that admits only the samples `accept` takes (called with the C sample and
  // `refusals`, from Cyclone's delivery threads): it reads through a topic entity of its own,
  // made from `descriptor` with `topic_qos`, carrying the filter (Cyclone filters per topic
  // entity, before a sample is stored: a refused sample takes no place in the history).
  using AcceptFn = bool (*)(const void* sample, void* refusals);
  struct Admission {
    const dds_topic_descriptor_t* descriptor = nullptr;
    const Qos* topic_qos = nullptr;
    AcceptFn accept = nullptr;
  };
  ReaderBase(const Participant& participant, const Admission& admission,
             const std::string& topic_name, bool per_vehicle, const Qos& qos,
             const Partitions& partitions);
  // What the admission refused since the last call (nothing for a reader without one).
  void DrainRefusals(TakeStats* stats) {
    if (refusals_) refusals_->DrainInto(stats);
  }

  // dds_take / dds_read with a loan into `samples`; returns the count. The caller converts and
  // then calls ReturnLoan (Loan does both in order).
  class Loan {
   public:
    Loan(dds_entity_t reader, std::size_t max, bool take);
    ~Loan();
    Loan(const Loan&) = delete;
    Loan& operator=(const Loan&) = delete;
    std::size_t size() const { return count_; }
    const void* sample(std::size_t i) const { return samples_[i]; }
    bool valid(std::size_t i) const { return infos_[i].valid_data; }

   private:
    dds_entity_t reader_;
    std::vector<void*> samples_;
    std::vector<dds_sample_info_t> infos_;
    std::size_t count_ = 0;
  };

 private:
  // An admission's counter (its address is the filter's argument, so it stays put when the
  // reader moves) and the topic entity that carries the filter; empty without one.
  struct Filtered {
    std::unique_ptr<Refusals> refusals;
    Entity topic;
  };
  static Filtered MakeFiltered(const Participant& participant, const Admission& admission,
                               const std::string& topic_name);
  // Reads `filtered.topic` when it has one, else `topic`.
  ReaderBase(const Participant& participant, Filtered filtered, dds_entity_t topic,
             const std::string& topic_name, bool per_vehicle, const Qos& qos,
             const Partitions& partitions);

  // The filtered topic must outlive the reader (members are destroyed in reverse order).
  std::unique_ptr<Refusals> refusals_;
  Entity filtered_topic_;
  Entity subscriber_;  // only with partitions; before reader_, which it owns
  Entity reader_;
  Entity condition_;
  Entity waitset_;
};

template <TopicType T>
class Reader : public ReaderBase {
 public:
  using CType = typename TopicTraits<T>::CType;

  // In the default partition, with the topic's QoS unless given one.
  Reader(const Participant& participant, const Topic<T>& topic)
      : Reader(participant, topic, Partitions{}, topic.qos()) {}
  Reader(const Participant& participant, const Topic<T>& topic, const Qos& qos)
      : Reader(participant, topic, Partitions{}, qos) {}
  // In `partitions` (wildcards allowed).
  Reader(const Participant& participant, const Topic<T>& topic, const Partitions& partitions)
      : Reader(participant, topic, partitions, topic.qos()) {}
  // Every typed reader admits only the samples FromC takes: a malformed sample (another
  // implementation's, a faulty or hostile writer's) is counted as rejected at the next Take and
  // never displaces a valid sample of a keep-last history (bench/malformed found plays that
  // lost a valid selection, estimate or frame that way).
  Reader(const Participant& participant, const Topic<T>& topic, const Partitions& partitions,
         const Qos& qos)
      : ReaderBase(participant, Admission{TopicTraits<T>::Descriptor(), &topic.qos(), &Accept},
                   topic.name(), topic.per_vehicle(), qos, partitions) {}

  // Removes up to `max` samples from the reader.
  std::vector<T> Take(std::size_t max = 64, TakeStats* stats = nullptr) {
    return Collect(max, /*take=*/true, stats);
  }
  // Returns up to `max` samples and leaves them in the reader (marked read).
  std::vector<T> Read(std::size_t max = 64, TakeStats* stats = nullptr) {
    return Collect(max, /*take=*/false, stats);
  }

 private:
  // The admission (Cyclone calls it with a sample it deserialized; it must not throw).
  static bool Accept(const void* sample, void* refusals) {
    try {
      (void)TopicTraits<T>::FromC(*static_cast<const CType*>(sample));
      return true;
    } catch (const std::exception& e) {
      static_cast<Refusals*>(refusals)->Add(e.what());
    } catch (...) {
      static_cast<Refusals*>(refusals)->Add("an exception that is not a std::exception");
    }
    return false;
  }

  std::vector<T> Collect(std::size_t max, bool take, TakeStats* stats) {
    TakeStats local;
    TakeStats& s = stats != nullptr ? *stats : local;
    DrainRefusals(&s);
    std::vector<T> out;
    const Loan loan(handle(), max, take);
    out.reserve(loan.size());
    for (std::size_t i = 0; i < loan.size(); ++i) {
      if (!loan.valid(i)) {
        ++s.invalid;
        continue;
      }
      try {
        out.push_back(TopicTraits<T>::FromC(*static_cast<const CType*>(loan.sample(i))));
      } catch (const InputError& e) {
        if (s.rejected++ == 0) s.first_error = e.what();
      }
    }
    return out;
  }
};

// The untyped part of a writer.
class WriterBase {
 public:
  // Waits at most `timeout` until at least `count` readers match; returns whether they did.
  bool WaitForReaders(std::uint32_t count, std::chrono::nanoseconds timeout) const;
  std::uint32_t MatchedReaders() const;
  dds_entity_t handle() const { return writer_.handle(); }

 protected:
  // Throws InvariantError for a per-vehicle topic without partitions, InputError for a partition
  // name with a wildcard.
  WriterBase(const Participant& participant, dds_entity_t topic, const std::string& topic_name,
             bool per_vehicle, const Qos& qos, const Partitions& partitions);
  const std::string& call_name() const { return call_name_; }

 private:
  Entity publisher_;  // only with partitions; before writer_, which it owns
  Entity writer_;
  std::string call_name_;
};

template <TopicType T>
class Writer : public WriterBase {
 public:
  using CType = typename TopicTraits<T>::CType;

  // In the default partition, with the topic's QoS unless given one.
  Writer(const Participant& participant, const Topic<T>& topic)
      : Writer(participant, topic, Partitions{}, topic.qos()) {}
  Writer(const Participant& participant, const Topic<T>& topic, const Qos& qos)
      : Writer(participant, topic, Partitions{}, qos) {}
  // In `partitions` (no wildcards).
  Writer(const Participant& participant, const Topic<T>& topic, const Partitions& partitions)
      : Writer(participant, topic, partitions, topic.qos()) {}
  Writer(const Participant& participant, const Topic<T>& topic, const Partitions& partitions,
         const Qos& qos)
      : WriterBase(participant, topic.handle(), topic.name(), topic.per_vehicle(), qos,
                   partitions) {}

  // Throws InputError for an invalid message and DdsError for any failure, including a
  // back-pressure timeout of a "queue" topic.
  void Write(const T& value) { DdsCheck(WriteOnce(value), call_name()); }

  // Returns false when a reliable writer stayed blocked for max_blocking_time (the readers are
  // behind: back off and retry later); throws like Write otherwise.
  bool TryWrite(const T& value) {
    const dds_return_t ret = WriteOnce(value);
    if (ret == DDS_RETCODE_TIMEOUT) return false;
    DdsCheck(ret, call_name());
    return true;
  }

 private:
  dds_return_t WriteOnce(const T& value) {
    msg::Validate(value);
    BorrowArena arena;
    CType sample{};
    TopicTraits<T>::ToC(value, &sample, &arena);
    return dds_write(handle(), &sample);
  }
};

// A condition the application triggers (e.g. on a signal) to wake a WaitSet. Trigger() may be
// called from any thread.
class GuardCondition {
 public:
  explicit GuardCondition(const Participant& participant);
  void Trigger() const;
  bool triggered() const;
  dds_entity_t handle() const { return entity_.handle(); }

 private:
  Entity entity_;
};

// Waits on several readers at once.
class WaitSet {
 public:
  explicit WaitSet(const Participant& participant);
  // The reader must outlive its attachment (DDS detaches a deleted reader by itself).
  void Attach(const ReaderBase& reader);
  void Attach(const GuardCondition& guard);
  // Blocks at most `timeout`; returns how many attached readers have unread data (0: timeout).
  std::size_t Wait(std::chrono::nanoseconds timeout);

 private:
  Entity waitset_;
};

}  // namespace perennial::dds
