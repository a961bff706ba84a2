#include "checked_map.h"

#include "payload.h"
#include "perennial/common/error.h"
#include "perennial/map/invariants.h"
#include "perennial/map/map.h"

namespace perennial::map::internal {

MapData CheckedMapData(MapData data, MapVersion version, std::string_view context) {
  Map map(std::move(data), version);
  try {
    CheckInvariants(map);
  } catch (const InvariantError& e) {
    FailPayload(context, e.what());
  }
  return std::move(map).ReleaseData();
}

}  // namespace perennial::map::internal
