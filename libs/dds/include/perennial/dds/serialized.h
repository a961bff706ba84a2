#pragma once
// Topics of the mesh's table carried as serialized samples, without their C++ type: the path of
// the recorder (`perennial record`: raw CDR from dds_takecdr into MCAP) and of the replayer
// (`perennial replay`: the recorded bytes back through dds_writecdr), so a recording is the wire
// and a replay puts the wire back, byte for byte, with no decode/encode round trip.
//
//   AnyTopic topic(participant, *FindTopic("perennial/vehicle/features"));
//   SerializedReader in(participant, topic, AllVehiclesPartition());
//   for (SerializedSample& s : in.TakeSamples()) ... s.cdr, in.PublicationPartitions(s.publication)
//   SerializedWriter out(participant, topic, VehiclePartition("car-1"));
//   out.Write(cdr);                                   // exactly these bytes go on the wire
//
// The bytes are CDR with their 4-byte encapsulation header, as ReaderBase::TakeSerialized returns
// them and perennial::msg::Encode produces them. dds_writecdr stamps the current time as the
// sample's source timestamp; the messages carry their own stamp_ns, which is what the mesh uses.
#include <dds/dds.h>

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "perennial/dds/topic.h"
#include "perennial/dds/topics.h"

struct ddsi_sertype;

namespace perennial::dds {

// The row of AllTopics() named `name`; nullopt when the mesh has no such topic.
std::optional<TopicInfo> FindTopic(std::string_view name);

// A topic of the table, untyped. Its type is the one the table gives (TopicInfo::descriptor).
class AnyTopic {
 public:
  // With the QoS of the topic's class.
  AnyTopic(const Participant& participant, const TopicInfo& info,
           const QosProfileOptions& options = {});
  // With the QoS of `profile` (a class of qos.h: a recording names the class it was made with).
  AnyTopic(const Participant& participant, const TopicInfo& info, std::string_view profile,
           const QosProfileOptions& options = {});

  const TopicInfo& info() const { return info_; }
  const std::string& name() const { return name_; }
  const Qos& qos() const { return qos_; }
  dds_entity_t handle() const { return entity_.handle(); }

 private:
  TopicInfo info_;
  std::string name_;
  Qos qos_;
  Entity entity_;
};

// One sample as it came: its bytes, the writer that sent it (an instance handle of the reader's
// matched publications) and the source timestamp that writer's dds_write stamped.
struct SerializedSample {
  std::vector<std::uint8_t> cdr;
  dds_instance_handle_t publication = 0;
  std::int64_t source_timestamp_ns = 0;
};

class SerializedReader : public ReaderBase {
 public:
  // Throws like Reader<T> (a per-vehicle topic needs partitions).
  SerializedReader(const Participant& participant, const AnyTopic& topic,
                   const Partitions& partitions);
  SerializedReader(const Participant& participant, const AnyTopic& topic,
                   const Partitions& partitions, const Qos& qos);

  // Removes up to `max` samples; samples without data (dispose/unregister notices) are counted
  // in stats->invalid and left out.
  std::vector<SerializedSample> TakeSamples(std::size_t max = 64, TakeStats* stats = nullptr);

  // The partitions of the matched writer `publication` (empty: the default partition). Throws
  // DdsError when it is not (or no longer) matched.
  std::vector<std::string> PublicationPartitions(dds_instance_handle_t publication) const;
};

class SerializedWriter : public WriterBase {
 public:
  // Throws like Writer<T> (partitions without wildcards; a per-vehicle topic needs them).
  SerializedWriter(const Participant& participant, const AnyTopic& topic,
                   const Partitions& partitions);
  SerializedWriter(const Participant& participant, const AnyTopic& topic,
                   const Partitions& partitions, const Qos& qos);

  // Publishes `cdr` as it is. Throws InputError when the bytes are not a sample of the topic's
  // type (Cyclone validates them against the type before sending), DdsError for any failure,
  // including a back-pressure timeout of a "queue" topic.
  void Write(std::span<const std::uint8_t> cdr);
  // Returns false when a reliable writer stayed blocked for max_blocking_time; throws like Write
  // otherwise.
  bool TryWrite(std::span<const std::uint8_t> cdr);

 private:
  dds_return_t WriteOnce(std::span<const std::uint8_t> cdr);

  std::string topic_name_;
  std::string type_name_;
  // Cyclone 0.10 has no call that returns a writer's sertype; a private topic of the same type
  // yields one (the domain shares one sertype per type) and keeps it alive while it exists.
  Entity bootstrap_topic_;
  const ddsi_sertype* sertype_ = nullptr;
};

}  // namespace perennial::dds
