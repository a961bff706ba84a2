#pragma once
// Runs CheckInvariants on records that came from outside (a decoded snapshot, a map a delta was
// applied to) and turns a violation into the InputError of that input.
#include <string_view>

#include "perennial/map/types.h"

namespace perennial::map::internal {

// `data` unchanged when it satisfies the map invariants; else throws InputError
// "<context>: map invariant violated: ...".
MapData CheckedMapData(MapData data, MapVersion version, std::string_view context);

}  // namespace perennial::map::internal
