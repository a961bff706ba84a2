#include "perennial/dds/topic.h"

#include <dds/ddsi/ddsi_serdata.h>

#include <algorithm>
#include <vector>

#include "perennial/common/error.h"

namespace perennial::dds {
namespace {

using Clock = std::chrono::steady_clock;

dds_duration_t Remaining(Clock::time_point deadline) {
  const auto left = deadline - Clock::now();
  return std::max<dds_duration_t>(
      0, std::chrono::duration_cast<std::chrono::nanoseconds>(left).count());
}

// Waits on `entity`'s status condition until `done()` or `timeout`; `done` reads (and so resets)
// the status.
template <typename Done>
bool WaitForStatus(dds_entity_t participant, dds_entity_t entity, std::uint32_t mask,
                   std::chrono::nanoseconds timeout, Done done) {
  const Clock::time_point deadline = Clock::now() + timeout;
  if (done()) return true;
  Entity waitset(DdsCheck(dds_create_waitset(participant), "dds_create_waitset"));
  DdsCheck(dds_set_status_mask(entity, mask), "dds_set_status_mask");
  DdsCheck(dds_waitset_attach(waitset.handle(), entity, entity), "dds_waitset_attach");
  while (true) {
    const dds_duration_t left = Remaining(deadline);
    DdsCheck(dds_waitset_wait(waitset.handle(), nullptr, 0, left), "dds_waitset_wait");
    if (done()) return true;
    if (left == 0) return false;
  }
}

// The publisher or subscriber that puts a writer or reader of `topic_name` in `partitions`; none
// (the participant's implicit one, in the default partition) without partitions, which a
// per-vehicle topic must have.
Entity PartitionGroup(const Participant& participant, const std::string& topic_name,
                      bool per_vehicle, const Partitions& partitions, bool publisher) {
  if (partitions.empty()) {
    if (per_vehicle) {
      throw InvariantError("topic " + topic_name +
                           " is per vehicle: its readers and writers need vehicle partitions "
                           "(VehiclePartition, AllVehiclesPartition)");
    }
    return Entity();
  }
  std::vector<const char*> names;
  for (const std::string& name : partitions.names) {
    if (publisher && name.find_first_of("*?") != std::string::npos) {
      throw InputError("writer of " + topic_name + ": partition '" + name +
                       "' holds a wildcard (only readers' partitions may)");
    }
    names.push_back(name.c_str());
  }
  Qos qos;
  dds_qset_partition(qos.get(), static_cast<std::uint32_t>(names.size()), names.data());
  return publisher
             ? Entity(DdsCheck(dds_create_publisher(participant.handle(), qos.get(), nullptr),
                               "dds_create_publisher(" + topic_name + ")"))
             : Entity(DdsCheck(dds_create_subscriber(participant.handle(), qos.get(), nullptr),
                               "dds_create_subscriber(" + topic_name + ")"));
}

dds_entity_t ParentOf(const Participant& participant, const Entity& group) {
  return group ? group.handle() : participant.handle();
}

}  // namespace

ReaderBase::ReaderBase(const Participant& participant, dds_entity_t topic,
                       const std::string& topic_name, bool per_vehicle, const Qos& qos,
                       const Partitions& partitions)
    : ReaderBase(participant, Filtered{}, topic, topic_name, per_vehicle, qos, partitions) {}

ReaderBase::ReaderBase(const Participant& participant, const Admission& admission,
                       const std::string& topic_name, bool per_vehicle, const Qos& qos,
                       const Partitions& partitions)
    : ReaderBase(participant, MakeFiltered(participant, admission, topic_name), 0, topic_name,
                 per_vehicle, qos, partitions) {}

ReaderBase::Filtered ReaderBase::MakeFiltered(const Participant& participant,
                                              const Admission& admission,
                                              const std::string& topic_name) {
  Filtered f{std::make_unique<Refusals>(),
             Entity(DdsCheck(dds_create_topic(participant.handle(), admission.descriptor,
                                              topic_name.c_str(), admission.topic_qos->get(), nullptr),
                             "dds_create_topic(" + topic_name + ")"))};
  dds_topic_filter filter{};
  filter.mode = DDS_TOPIC_FILTER_SAMPLE_ARG;
  filter.f.sample_arg = admission.accept;
  filter.arg = f.refusals.get();
  DdsCheck(dds_set_topic_filter_extended(f.topic.handle(), &filter),
           "dds_set_topic_filter_extended(" + topic_name + ")");
  return f;
}

ReaderBase::ReaderBase(const Participant& participant, Filtered filtered, dds_entity_t topic,
                       const std::string& topic_name, bool per_vehicle, const Qos& qos,
                       const Partitions& partitions)
    : refusals_(std::move(filtered.refusals)),
      filtered_topic_(std::move(filtered.topic)),
      subscriber_(
          PartitionGroup(participant, topic_name, per_vehicle, partitions, /*publisher=*/false)),
      reader_(DdsCheck(dds_create_reader(ParentOf(participant, subscriber_),
                                         filtered_topic_ ? filtered_topic_.handle() : topic,
                                         qos.get(), nullptr),
                       "dds_create_reader(" + topic_name + ")")),
      condition_(DdsCheck(dds_create_readcondition(reader_.handle(), DDS_NOT_READ_SAMPLE_STATE |
                                                                         DDS_ANY_VIEW_STATE |
                                                                         DDS_ANY_INSTANCE_STATE),
                          "dds_create_readcondition(" + topic_name + ")")),
      waitset_(DdsCheck(dds_create_waitset(participant.handle()), "dds_create_waitset")) {
  DdsCheck(dds_waitset_attach(waitset_.handle(), condition_.handle(), condition_.handle()),
           "dds_waitset_attach(" + topic_name + ")");
}

void Refusals::Add(const char* why) {
  const std::lock_guard<std::mutex> lock(mutex_);
  ++total_;
  if (count_++ == 0) first_error_ = why;
}

std::uint64_t Refusals::total() {
  const std::lock_guard<std::mutex> lock(mutex_);
  return total_;
}

void Refusals::DrainInto(TakeStats* stats) {
  const std::lock_guard<std::mutex> lock(mutex_);
  if (count_ == 0) return;
  if (stats->rejected == 0) stats->first_error = first_error_;
  stats->rejected += count_;
  count_ = 0;
  first_error_.clear();
}

bool ReaderBase::WaitForData(std::chrono::nanoseconds timeout) const {
  const dds_return_t n = DdsCheck(
      dds_waitset_wait(waitset_.handle(), nullptr, 0, std::max<dds_duration_t>(0, timeout.count())),
      "dds_waitset_wait");
  return n > 0;
}

std::uint32_t ReaderBase::MatchedWriters() const {
  dds_subscription_matched_status_t status;
  DdsCheck(dds_get_subscription_matched_status(reader_.handle(), &status),
           "dds_get_subscription_matched_status");
  return status.current_count;
}

ReaderBase::Losses ReaderBase::DroppedByDds() const {
  dds_sample_lost_status_t lost;
  DdsCheck(dds_get_sample_lost_status(reader_.handle(), &lost), "dds_get_sample_lost_status");
  dds_sample_rejected_status_t rejected;
  DdsCheck(dds_get_sample_rejected_status(reader_.handle(), &rejected),
           "dds_get_sample_rejected_status");
  const std::uint64_t refused = refusals_ ? refusals_->total() : 0;
  const auto lost_count = static_cast<std::uint64_t>(lost.total_count);
  return {lost_count > refused ? lost_count - refused : 0,
          static_cast<std::uint64_t>(rejected.total_count)};
}

bool ReaderBase::WaitForWriters(std::uint32_t count, std::chrono::nanoseconds timeout) const {
  return WaitForStatus(dds_get_participant(reader_.handle()), reader_.handle(),
                       DDS_SUBSCRIPTION_MATCHED_STATUS, timeout,
                       [&] { return MatchedWriters() >= count; });
}

std::vector<std::vector<std::uint8_t>> ReaderBase::TakeSerialized(std::size_t max,
                                                                  TakeStats* stats) {
  std::vector<ddsi_serdata*> serdata(std::max<std::size_t>(max, 1), nullptr);
  std::vector<dds_sample_info_t> infos(serdata.size());
  const auto n = static_cast<std::size_t>(
      DdsCheck(dds_takecdr(reader_.handle(), serdata.data(), static_cast<std::uint32_t>(max),
                           infos.data(), DDS_ANY_STATE),
               "dds_takecdr"));
  std::vector<std::vector<std::uint8_t>> out;
  for (std::size_t i = 0; i < n; ++i) {
    if (infos[i].valid_data) {
      std::vector<std::uint8_t> bytes(ddsi_serdata_size(serdata[i]));
      ddsi_serdata_to_ser(serdata[i], 0, bytes.size(), bytes.data());
      out.push_back(std::move(bytes));
    } else if (stats != nullptr) {
      ++stats->invalid;
    }
    ddsi_serdata_unref(serdata[i]);
  }
  return out;
}

ReaderBase::Loan::Loan(dds_entity_t reader, std::size_t max, bool take)
    : reader_(reader), samples_(std::max<std::size_t>(max, 1), nullptr), infos_(samples_.size()) {
  // A null first pointer asks Cyclone to lend its own buffers (no copy, no allocation here).
  const auto maxs = static_cast<std::uint32_t>(max);
  const dds_return_t n =
      take ? dds_take(reader_, samples_.data(), infos_.data(), samples_.size(), maxs)
           : dds_read(reader_, samples_.data(), infos_.data(), samples_.size(), maxs);
  count_ = static_cast<std::size_t>(DdsCheck(n, take ? "dds_take" : "dds_read"));
}

ReaderBase::Loan::~Loan() {
  if (count_ > 0) dds_return_loan(reader_, samples_.data(), static_cast<int32_t>(count_));
}

WriterBase::WriterBase(const Participant& participant, dds_entity_t topic,
                       const std::string& topic_name, bool per_vehicle, const Qos& qos,
                       const Partitions& partitions)
    : publisher_(
          PartitionGroup(participant, topic_name, per_vehicle, partitions, /*publisher=*/true)),
      writer_(
          DdsCheck(dds_create_writer(ParentOf(participant, publisher_), topic, qos.get(), nullptr),
                   "dds_create_writer(" + topic_name + ")")),
      call_name_("dds_write(" + topic_name + ")") {}

std::uint32_t WriterBase::MatchedReaders() const {
  dds_publication_matched_status_t status;
  DdsCheck(dds_get_publication_matched_status(writer_.handle(), &status),
           "dds_get_publication_matched_status");
  return status.current_count;
}

bool WriterBase::WaitForReaders(std::uint32_t count, std::chrono::nanoseconds timeout) const {
  return WaitForStatus(dds_get_participant(writer_.handle()), writer_.handle(),
                       DDS_PUBLICATION_MATCHED_STATUS, timeout,
                       [&] { return MatchedReaders() >= count; });
}

WaitSet::WaitSet(const Participant& participant)
    : waitset_(DdsCheck(dds_create_waitset(participant.handle()), "dds_create_waitset")) {}

void WaitSet::Attach(const ReaderBase& reader) {
  DdsCheck(dds_waitset_attach(waitset_.handle(), reader.data_condition(), reader.data_condition()),
           "dds_waitset_attach");
}

void WaitSet::Attach(const GuardCondition& guard) {
  DdsCheck(dds_waitset_attach(waitset_.handle(), guard.handle(), guard.handle()), "dds_waitset_attach");
}

GuardCondition::GuardCondition(const Participant& participant)
    : entity_(DdsCheck(dds_create_guardcondition(participant.handle()), "dds_create_guardcondition")) {}

void GuardCondition::Trigger() const {
  DdsCheck(dds_set_guardcondition(entity_.handle(), true), "dds_set_guardcondition");
}

bool GuardCondition::triggered() const {
  bool value = false;
  DdsCheck(dds_read_guardcondition(entity_.handle(), &value), "dds_read_guardcondition");
  return value;
}

std::size_t WaitSet::Wait(std::chrono::nanoseconds timeout) {
  return static_cast<std::size_t>(DdsCheck(
      dds_waitset_wait(waitset_.handle(), nullptr, 0, std::max<dds_duration_t>(0, timeout.count())),
      "dds_waitset_wait"));
}

}  // namespace perennial::dds
