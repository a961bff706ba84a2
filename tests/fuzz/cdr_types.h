#pragma once
// The message types that fuzz_cdr decodes, in the order of its first input byte (fuzz_cdr.cc)
// and of the seeds that fuzz_make_seeds writes for it. Appending keeps existing corpora valid.
#include <tuple>

#include "perennial/msg/messages.h"
#include "perennial/msg/messages_localization.h"
#include "perennial/msg/messages_map.h"
#include "perennial/msg/messages_service.h"
#include "perennial/msg/messages_sim.h"
#include "perennial/msg/messages_upload.h"
#include "perennial/msg/messages_vehicle.h"

namespace perennial::fuzz {

using CdrTypes = std::tuple<
    msg::PoseStamped, msg::Image, msg::Imu, msg::WheelOdometry, msg::CameraDescription,
    msg::RigDescription, msg::CameraFeatures, msg::FeatureFrame, msg::MapVersion,
    msg::LocalizationRequest, msg::LandmarkSelection, msg::PoseEstimate, msg::VehicleLink,
    msg::CommitRequest, msg::CommitResult, msg::MapRequest, msg::MapChunk, msg::SummarizeRequest,
    msg::SummarizeResult, msg::SortieChunk, msg::UploadStatus, msg::ServiceStatus,
    msg::CameraAssociations, msg::FeatureAssociations>;

inline constexpr size_t kCdrTypeCount = std::tuple_size_v<CdrTypes>;
// The selector after the message types: msg::UnpackIds (packed id lists inside messages).
inline constexpr size_t kPackedIdsSelector = kCdrTypeCount;

}  // namespace perennial::fuzz
