#pragma once
// The loop's exchange as topic messages (idl/perennial/msg/localization.idl): the one place where
// SelectionRequest, Selection and IterationResult meet LocalizationRequest, LandmarkSelection and
// PoseEstimate. The conversions are exact (doubles and bytes copied, ids as their values), so an
// iteration stepped over DDS gives the poses of the same iteration stepped in one process.
//
// From*: throw InputError when the message does not validate (msg::Validate) or does not fit the
// domain type (a position that is not finite, a set whose sizes do not add up).
#include <string>

#include "perennial/localization/landmark_selector.h"
#include "perennial/localization/pose_tracker.h"
#include "perennial/msg/messages_localization.h"

namespace perennial::localization {

msg::LocalizationRequest ToMessage(const SelectionRequest& request, const std::string& vehicle_id);
SelectionRequest FromMessage(const msg::LocalizationRequest& message);

// A selection goes down as its cache update (Selection::update; `landmarks` stays behind, the
// vehicle's DownlinkReceiver makes it from its cache). ToMessage throws InputError for a record
// whose position is not exact in float32 (DownlinkPosition).
msg::LandmarkSelection ToMessage(const Selection& selection, const std::string& vehicle_id, int64_t stamp_ns);
// The selection with its update and without landmarks (DownlinkReceiver::Receive fills them).
Selection FromMessage(const msg::LandmarkSelection& message);

msg::PoseEstimate ToMessage(const IterationResult& result, const std::string& vehicle_id);
// What a pose estimate tells of its iteration (no keypoint observations: they stay on the vehicle).
IterationResult FromMessage(const msg::PoseEstimate& message);

msg::LandmarkSet ToMessage(const LandmarkSet& set);
LandmarkSet FromMessage(const msg::LandmarkSet& message);

}  // namespace perennial::localization
