#include "perennial/msg/any_message.h"

#include <string>
#include <tuple>

#include "perennial/common/error.h"
#include "perennial/msg/messages.h"
#include "perennial/msg/messages_localization.h"
#include "perennial/msg/messages_map.h"
#include "perennial/msg/messages_service.h"
#include "perennial/msg/messages_sim.h"
#include "perennial/msg/messages_upload.h"
#include "perennial/msg/messages_vehicle.h"

namespace perennial::msg {
namespace {

// Every type declared with PERENNIAL_MSG_MESSAGE.
using AllMessages =
    std::tuple<PoseStamped, Image, Imu, WheelOdometry, CameraDescription, RigDescription, CameraFeatures, FeatureFrame,
               MapVersion, LocalizationRequest, LandmarkSelection, PoseEstimate, VehicleLink, CommitRequest,
               CommitResult, MapRequest, MapChunk, SummarizeRequest, SummarizeResult, SortieChunk, UploadStatus,
               ServiceStatus, CameraAssociations, FeatureAssociations>;

// Calls f.template operator()<T>() for the type T named `name`; false when none is.
template <typename F, size_t I = 0>
bool Visit(std::string_view name, F&& f) {
  if constexpr (I == std::tuple_size_v<AllMessages>) {
    return false;
  } else {
    using T = std::tuple_element_t<I, AllMessages>;
    if (MessageTraits<T>::kTypeName == name) {
      f.template operator()<T>();
      return true;
    }
    return Visit<F, I + 1>(name, std::forward<F>(f));
  }
}

}  // namespace

bool IsMessageType(std::string_view type_name) {
  return Visit(type_name, []<typename T>() {});
}

void DecodeAs(std::string_view type_name, std::span<const std::uint8_t> bytes) {
  const bool known = Visit(type_name, [bytes]<typename T>() { (void)Decode<T>(bytes); });
  if (!known) throw NotFoundError("'" + std::string(type_name) + "' is not a message type of perennial::msg");
}

}  // namespace perennial::msg
