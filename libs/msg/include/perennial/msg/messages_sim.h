#pragma once
// Domain mirrors of idl/perennial/msg/sim.idl: the simulator's ground-truth keypoint
// associations, with the same Validate/Encode/Decode contract as messages.h.
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "perennial/msg/messages.h"

namespace perennial::msg {

// landmark_ids[i] is the world landmark of keypoint i of the CameraFeatures with the same
// camera_index, or kClutterLandmark; every id is >= kClutterLandmark.
struct CameraAssociations {
  static constexpr std::int64_t kClutterLandmark = -1;
  std::uint32_t camera_index = 0;
  std::vector<std::int64_t> landmark_ids;
  std::size_t count() const { return landmark_ids.size(); }
  friend bool operator==(const CameraAssociations&, const CameraAssociations&) = default;
};

// Parallel to the FeatureFrame with the same vehicle_id, frame_index and stamp; camera_index
// values are unique.
struct FeatureAssociations {
  Header header;
  std::string vehicle_id;
  std::uint64_t frame_index = 0;
  std::vector<CameraAssociations> cameras;
  friend bool operator==(const FeatureAssociations&, const FeatureAssociations&) = default;
};

PERENNIAL_MSG_MESSAGE(CameraAssociations, "perennial/msg/sim.idl");
PERENNIAL_MSG_MESSAGE(FeatureAssociations, "perennial/msg/sim.idl");

void Validate(const CameraAssociations& message);
void Validate(const FeatureAssociations& message);
std::vector<std::uint8_t> Encode(const CameraAssociations& message);
std::vector<std::uint8_t> Encode(const FeatureAssociations& message);

// Throws InputError when `associations` does not describe `frame` keypoint for keypoint (vehicle,
// frame index, stamp, cameras and counts must agree).
void CheckParallel(const FeatureFrame& frame, const FeatureAssociations& associations);

}  // namespace perennial::msg
