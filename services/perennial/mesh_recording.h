#pragma once
// What `perennial record` writes into each channel's metadata and `perennial replay` reads back:
// the channel's DDS topic, its type and the partitions its writer published in (a JSON array of
// names; empty: the default partition), next to io::kQosMetadataKey, the topic's QoS class. The
// channel's MCAP topic is the DDS topic, prefixed by the partitions when it has any
// ("vehicle/car-1/perennial/vehicle/features"), so that every vehicle gets channels of its own.
#include <string_view>

namespace perennial::cli {

inline constexpr std::string_view kDdsTopicMetadataKey = "dds.topic";
inline constexpr std::string_view kDdsTypeMetadataKey = "dds.type";
inline constexpr std::string_view kDdsPartitionsMetadataKey = "dds.partitions";

}  // namespace perennial::cli
