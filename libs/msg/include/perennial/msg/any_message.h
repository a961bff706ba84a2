#pragma once
// Every message type of perennial::msg by its IDL name (MessageTraits<T>::kTypeName), for code
// that holds a sample's bytes and only the name of its type: a recording's channel, a fuzz input.
#include <array>
#include <cstdint>
#include <span>
#include <string_view>
#include <tuple>

#include "perennial/msg/messages.h"
#include "perennial/msg/messages_localization.h"
#include "perennial/msg/messages_map.h"
#include "perennial/msg/messages_service.h"
#include "perennial/msg/messages_sim.h"
#include "perennial/msg/messages_upload.h"
#include "perennial/msg/messages_vehicle.h"

namespace perennial::msg {

// Every type declared with PERENNIAL_MSG_MESSAGE. The order is kept: fuzz_cdr's corpora select a
// type by its index here (tests/fuzz/cdr_types.h), so a new type is appended.
using AllMessageTypes =
    std::tuple<PoseStamped, Image, Imu, WheelOdometry, CameraDescription, RigDescription, CameraFeatures, FeatureFrame,
               MapVersion, LocalizationRequest, LandmarkSelection, PoseEstimate, VehicleLink, CommitRequest,
               CommitResult, MapRequest, MapChunk, SummarizeRequest, SummarizeResult, SortieChunk, UploadStatus,
               ServiceStatus, CameraAssociations, FeatureAssociations>;

// Their IDL names, in that order.
inline constexpr auto kAllMessageTypeNames = []<typename... T>(std::tuple<T...>*) {
  return std::array<std::string_view, sizeof...(T)>{MessageTraits<T>::kTypeName...};
}(static_cast<AllMessageTypes*>(nullptr));

// Whether `type_name` names a message type ("perennial::msg::FeatureFrame").
bool IsMessageType(std::string_view type_name);

// Decodes `bytes` as the message type named `type_name` and drops the value: throws what
// Decode<T> throws (InputError for bytes that do not decode or do not validate), NotFoundError
// for a name that is no message type.
void DecodeAs(std::string_view type_name, std::span<const std::uint8_t> bytes);

}  // namespace perennial::msg
