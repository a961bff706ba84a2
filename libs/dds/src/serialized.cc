#include "perennial/dds/serialized.h"

#include <dds/ddsi/ddsi_serdata.h>
#include <unistd.h>

#include <algorithm>
#include <cstring>

#include "perennial/common/error.h"

namespace perennial::dds {
namespace {

// "perennial::msg::Image" -> "perennial_msg_Image": DDS topic names take no ':'.
std::string TopicSafe(std::string_view type_name) {
  std::string out;
  for (std::size_t i = 0; i < type_name.size(); ++i) {
    if (type_name.compare(i, 2, "::") == 0) {
      out += '_';
      ++i;
    } else {
      out += type_name[i];
    }
  }
  return out;
}

// Writes a zeroed sample of `descriptor` on a private topic and takes it back serialized: its
// serdata names the domain's sertype of that type. A zeroed C sample is valid for every type of
// idl/ (null strings serialize as empty, zero-length sequences, enums whose first value is 0).
// Returns the private topic, which keeps the sertype alive, and the sertype.
std::pair<Entity, const ddsi_sertype*> BootstrapSertype(dds_entity_t participant,
                                                        const dds_topic_descriptor_t* descriptor,
                                                        std::string_view type_name) {
  const std::string name = "perennial/internal/sertype/" + TopicSafe(type_name);
  Entity topic(DdsCheck(dds_create_topic(participant, descriptor, name.c_str(), nullptr, nullptr),
                        "dds_create_topic(" + name + ")"));
  // A partition of this process only: no other participant ever matches the private endpoints.
  const std::string partition = "perennial-internal-" + std::to_string(::getpid());
  const char* partitions[] = {partition.c_str()};
  Qos group;
  dds_qset_partition(group.get(), 1, partitions);
  Qos qos;
  dds_qset_reliability(qos.get(), DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
  dds_qset_history(qos.get(), DDS_HISTORY_KEEP_LAST, 1);
  const Entity publisher(
      DdsCheck(dds_create_publisher(participant, group.get(), nullptr), "dds_create_publisher"));
  const Entity subscriber(
      DdsCheck(dds_create_subscriber(participant, group.get(), nullptr), "dds_create_subscriber"));
  const Entity writer(DdsCheck(dds_create_writer(publisher.handle(), topic.handle(), qos.get(), nullptr),
                               "dds_create_writer(" + name + ")"));
  const Entity reader(DdsCheck(dds_create_reader(subscriber.handle(), topic.handle(), qos.get(), nullptr),
                               "dds_create_reader(" + name + ")"));
  void* sample = dds_alloc(descriptor->m_size);
  std::memset(sample, 0, descriptor->m_size);
  const dds_return_t written = dds_write(writer.handle(), sample);
  dds_free(sample);
  DdsCheck(written, "dds_write(" + name + ")");
  // Local delivery is synchronous: the sample is in the reader when dds_write returns.
  ddsi_serdata* serdata = nullptr;
  dds_sample_info_t info;
  const dds_return_t n =
      DdsCheck(dds_takecdr(reader.handle(), &serdata, 1, &info, DDS_ANY_STATE), "dds_takecdr(" + name + ")");
  if (n != 1 || serdata == nullptr) {
    throw InvariantError("sertype of " + std::string(type_name) + ": the private sample did not come back");
  }
  const ddsi_sertype* sertype = serdata->type;
  ddsi_serdata_unref(serdata);
  return {std::move(topic), sertype};
}

}  // namespace

std::optional<TopicInfo> FindTopic(std::string_view name) {
  for (const TopicInfo& info : AllTopics()) {
    if (info.name == name) return info;
  }
  return std::nullopt;
}

AnyTopic::AnyTopic(const Participant& participant, const TopicInfo& info, const QosProfileOptions& options)
    : AnyTopic(participant, info, info.qos, options) {}

AnyTopic::AnyTopic(const Participant& participant, const TopicInfo& info, std::string_view profile,
                   const QosProfileOptions& options)
    : info_(info), name_(info.name), qos_(QosForProfile(profile, options)) {
  if (info.descriptor == nullptr) throw InvariantError("topic " + name_ + " has no type descriptor");
  entity_ = Entity(DdsCheck(dds_create_topic(participant.handle(), info.descriptor(), name_.c_str(), qos_.get(), nullptr),
                            "dds_create_topic(" + name_ + ")"));
}

SerializedReader::SerializedReader(const Participant& participant, const AnyTopic& topic,
                                   const Partitions& partitions)
    : SerializedReader(participant, topic, partitions, topic.qos()) {}

SerializedReader::SerializedReader(const Participant& participant, const AnyTopic& topic,
                                   const Partitions& partitions, const Qos& qos)
    : ReaderBase(participant, topic.handle(), topic.name(), topic.info().per_vehicle, qos, partitions) {}

std::vector<SerializedSample> SerializedReader::TakeSamples(std::size_t max, TakeStats* stats) {
  std::vector<ddsi_serdata*> serdata(std::max<std::size_t>(max, 1), nullptr);
  std::vector<dds_sample_info_t> infos(serdata.size());
  const auto n = static_cast<std::size_t>(
      DdsCheck(dds_takecdr(handle(), serdata.data(), static_cast<std::uint32_t>(serdata.size()), infos.data(),
                           DDS_ANY_STATE),
               "dds_takecdr"));
  std::vector<SerializedSample> out;
  out.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    if (infos[i].valid_data) {
      SerializedSample sample;
      sample.cdr.resize(ddsi_serdata_size(serdata[i]));
      ddsi_serdata_to_ser(serdata[i], 0, sample.cdr.size(), sample.cdr.data());
      sample.publication = infos[i].publication_handle;
      sample.source_timestamp_ns = infos[i].source_timestamp;
      out.push_back(std::move(sample));
    } else if (stats != nullptr) {
      ++stats->invalid;
    }
    ddsi_serdata_unref(serdata[i]);
  }
  return out;
}

std::vector<std::string> SerializedReader::PublicationPartitions(dds_instance_handle_t publication) const {
  dds_builtintopic_endpoint_t* endpoint = dds_get_matched_publication_data(handle(), publication);
  if (endpoint == nullptr) {
    throw DdsError(DDS_RETCODE_NOT_FOUND, "dds_get_matched_publication_data", "the writer is not matched");
  }
  std::vector<std::string> names;
  uint32_t n = 0;
  char** ps = nullptr;
  if (endpoint->qos != nullptr && dds_qget_partition(endpoint->qos, &n, &ps)) {
    for (uint32_t i = 0; i < n; ++i) {
      if (ps[i][0] != '\0') names.emplace_back(ps[i]);  // "" is the default partition
      dds_free(ps[i]);
    }
    dds_free(ps);
  }
  dds_builtintopic_free_endpoint(endpoint);
  return names;
}

SerializedWriter::SerializedWriter(const Participant& participant, const AnyTopic& topic,
                                   const Partitions& partitions)
    : SerializedWriter(participant, topic, partitions, topic.qos()) {}

SerializedWriter::SerializedWriter(const Participant& participant, const AnyTopic& topic,
                                   const Partitions& partitions, const Qos& qos)
    : WriterBase(participant, topic.handle(), topic.name(), topic.info().per_vehicle, qos, partitions),
      topic_name_(topic.name()),
      type_name_(topic.info().type_name) {
  auto [bootstrap, sertype] = BootstrapSertype(participant.handle(), topic.info().descriptor(), type_name_);
  bootstrap_topic_ = std::move(bootstrap);
  sertype_ = sertype;
}

dds_return_t SerializedWriter::WriteOnce(std::span<const std::uint8_t> cdr) {
  // The encapsulation header alone is 4 bytes; Cyclone reads it before validating the rest.
  if (cdr.size() < 4) {
    throw InputError(topic_name_ + ": " + std::to_string(cdr.size()) + " bytes are not a CDR sample of " +
                     type_name_);
  }
  ddsrt_iovec_t iov;
  iov.iov_base = const_cast<std::uint8_t*>(cdr.data());  // read only: from_ser_iov copies
  iov.iov_len = static_cast<ddsrt_iov_len_t>(cdr.size());
  ddsi_serdata* serdata = ddsi_serdata_from_ser_iov(sertype_, SDK_DATA, 1, &iov, cdr.size());
  if (serdata == nullptr) {
    throw InputError(topic_name_ + ": " + std::to_string(cdr.size()) + " bytes do not validate as a " +
                     type_name_ + " (truncated, or of another type)");
  }
  return dds_writecdr(handle(), serdata);  // takes the serdata's reference in every case
}

void SerializedWriter::Write(std::span<const std::uint8_t> cdr) {
  DdsCheck(WriteOnce(cdr), "dds_writecdr(" + topic_name_ + ")");
}

bool SerializedWriter::TryWrite(std::span<const std::uint8_t> cdr) {
  const dds_return_t ret = WriteOnce(cdr);
  if (ret == DDS_RETCODE_TIMEOUT) return false;
  DdsCheck(ret, "dds_writecdr(" + topic_name_ + ")");
  return true;
}

}  // namespace perennial::dds
