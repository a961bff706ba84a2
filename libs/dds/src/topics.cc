#include "perennial/dds/topics.h"

#include <array>
#include <string>

#include "perennial/common/error.h"

namespace perennial::dds {
namespace {

constexpr std::string_view kVehiclePrefix = "vehicle/";

template <TopicType T>
constexpr TopicInfo Info(const TopicSpec<T>& spec) {
  return {spec.name,        msg::MessageTraits<T>::kTypeName, spec.qos,
          spec.per_vehicle, msg::MessageTraits<T>::kIdlFile, &TopicTraits<T>::Descriptor};
}

constexpr auto kTable = std::apply(
    [](const auto&... spec) { return std::array<TopicInfo, sizeof...(spec)>{Info(spec)...}; },
    topics::kAllTopicSpecs);

}  // namespace

std::span<const TopicInfo> AllTopics() { return kTable; }

Partitions VehiclePartition(std::string_view vehicle_id) {
  if (vehicle_id.empty()) throw InputError("vehicle partition: the vehicle id is empty");
  if (vehicle_id.find_first_of("*?\\") != std::string_view::npos) {
    throw InputError("vehicle partition: vehicle id '" + std::string(vehicle_id) +
                     "' holds a wildcard or escape character (*, ?, \\)");
  }
  return Partitions{{std::string(kVehiclePrefix) + std::string(vehicle_id)}};
}

Partitions VehiclePartitions(std::span<const std::string> vehicle_ids) {
  Partitions out;
  for (const std::string& id : vehicle_ids) out.names.push_back(VehiclePartition(id).names[0]);
  return out;
}

Partitions AllVehiclesPartition() { return Partitions{{std::string(kVehiclePrefix) + "*"}}; }

std::size_t WireBytesEstimate(std::size_t payload_bytes) {
  constexpr std::size_t kFragment = 1344;
  constexpr std::size_t kPerDatagram = 28 + 20 + 36 + 12;
  const std::size_t datagrams = payload_bytes <= kFragment ? 1 : (payload_bytes + kFragment - 1) / kFragment;
  return payload_bytes + datagrams * kPerDatagram;
}

}  // namespace perennial::dds
