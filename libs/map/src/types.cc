#include "perennial/map/types.h"

#include <algorithm>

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

namespace {

// "<table>: N records, expected M; record i is <got>, expected <want>", or empty when equal.
template <typename Record, typename Describe>
std::string TableDifference(std::string_view table, const std::vector<Record>& got,
                            const std::vector<Record>& want, Describe describe) {
  if (got == want) return {};
  std::string out = std::string(table) + ": " + std::to_string(got.size()) + " records, expected " +
                    std::to_string(want.size());
  const size_t common = std::min(got.size(), want.size());
  for (size_t i = 0; i < common; ++i) {
    if (!(got[i] == want[i])) {
      return out + "; record " + std::to_string(i) + " is " + describe(got[i]) + ", expected " +
             describe(want[i]);
    }
  }
  return out + "; the first " + std::to_string(common) + " are equal";
}

}  // namespace

std::string FirstDifference(const MapData& got, const MapData& want) {
  const auto session = [](const Session& s) {
    return "session " + std::to_string(s.id.value()) + " '" + s.name + "'";
  };
  const auto vertex = [](const Vertex& v) {
    return "vertex " + std::to_string(v.id.value()) + " of session " + std::to_string(v.session.value());
  };
  const auto landmark = [](const Landmark& l) {
    return "landmark " + std::to_string(l.id.value()) + " (" + std::to_string(l.observation_count) +
           " observations)";
  };
  const auto observation = [](const Observation& o) {
    return "observation of landmark " + std::to_string(o.landmark.value()) + " from vertex " +
           std::to_string(o.vertex.value());
  };
  const auto mark = [](const ObservationMark& m) {
    return "mark of landmark " + std::to_string(m.landmark.value()) + " by session " +
           std::to_string(m.session.value());
  };
  for (std::string d : {TableDifference("sessions", got.sessions, want.sessions, session),
                        TableDifference("vertices", got.vertices, want.vertices, vertex),
                        TableDifference("landmarks", got.landmarks, want.landmarks, landmark),
                        TableDifference("observations", got.observations, want.observations, observation),
                        TableDifference("marks", got.marks, want.marks, mark)}) {
    if (!d.empty()) return d;
  }
  return {};
}

}  // namespace perennial::map
