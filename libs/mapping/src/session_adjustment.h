#pragma once
// The bundle adjustment of a rich session against a fixed map (AdjustmentOptions in
// map_update.h), and the re-check of its observations afterwards. Private to the mapping library.
#include <vector>

#include "perennial/geometry/camera_rig.h"
#include "perennial/map/map.h"
#include "perennial/map/map_store.h"
#include "perennial/mapping/map_update.h"
#include "perennial/msg/messages.h"

namespace perennial::mapping {

// Refines the vertex poses and the new landmarks' positions of `input` in place. Observations of
// existing landmarks (LandmarkRef::Existing) read their positions from `map` and hold them fixed.
// When no observation of an existing landmark is present, the first vertex is held fixed instead
// (the gauge). `odometry` may be empty. Throws InputError when an existing landmark is not in
// `map` or an observation's camera is outside the rig.
AdjustmentSummary AdjustSession(const geometry::CameraRig& rig, const map::Map& map,
                                const std::vector<msg::WheelOdometry>& odometry,
                                const AdjustmentOptions& options, map::RichSessionInput* input);

// Drops the observations whose reprojection error at the current poses exceeds
// `triangulation.max_reprojection_px` or whose point lies outside its depth bounds, then the new
// landmarks with fewer than 2 observations left (and their observations), renumbering the rest.
// Adds the counts to `summary`.
void RecheckSession(const geometry::CameraRig& rig, const map::Map& map, const TriangulationOptions& triangulation,
                    map::RichSessionInput* input, AdjustmentSummary* summary);

}  // namespace perennial::mapping
