#include "perennial/map/types.h"

#include "perennial/common/error.h"

namespace perennial::map {

std::string_view SessionKindName(SessionKind kind) {
  switch (kind) {
    case SessionKind::kRich:
      return "rich";
    case SessionKind::kObservation:
      return "observation";
  }
  return "unknown";
}

SessionKind ParseSessionKind(std::string_view name) {
  if (name == "rich") return SessionKind::kRich;
  if (name == "observation") return SessionKind::kObservation;
  throw InputError("unknown session kind '" + std::string(name) +
                   "' (expected 'rich' or 'observation')");
}

bool operator==(const Vertex& a, const Vertex& b) {
  return a.id == b.id && a.session == b.session && a.stamp_ns == b.stamp_ns &&
         a.map_from_body.rotation.coeffs() == b.map_from_body.rotation.coeffs() &&
         a.map_from_body.translation == b.map_from_body.translation;
}

bool operator==(const Landmark& a, const Landmark& b) {
  return a.id == b.id && a.position_in_map == b.position_in_map &&
         a.descriptor_count == b.descriptor_count && a.descriptors == b.descriptors &&
         a.created_by == b.created_by && a.observation_count == b.observation_count;
}

}  // namespace perennial::map
