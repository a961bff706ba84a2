#pragma once
// Conversion of the recorded rig description (RigDescription on /rig) to the geometry
// library's CameraRig, the one place where the wire's camera models meet the geometry's.
#include <string>
#include <string_view>

#include "perennial/geometry/camera_rig.h"
#include "perennial/msg/messages.h"

namespace perennial::msg {

// Cameras in message order (camera i of the rig is camera_index i of the FeatureFrames).
// CameraModel::kPinholeRadtan becomes geometry::CameraModel::kRadialTangential. Throws
// InputError naming the camera when the message does not validate or a camera's parameters do
// not make a valid geometry::Camera.
geometry::CameraRig RigFromMessage(const RigDescription& rig);

// The rig's layout without its calibration values: "name WxH model" per camera in rig order,
// joined by ", ". Vehicles of one fleet share a layout while their calibrations differ a little;
// a map records the layout of the rigs that built it (session condition kRigCondition) so that a
// sortie of another kind of rig is refused instead of silently failing to localize.
std::string RigLayout(const RigDescription& rig);
inline constexpr std::string_view kRigCondition = "rig";

}  // namespace perennial::msg
