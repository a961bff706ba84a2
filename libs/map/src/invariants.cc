#include "perennial/map/invariants.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <tuple>
#include <unordered_set>

#include "perennial/common/error.h"

namespace perennial::map {
namespace {

// Rotations are normalized by the store before they are written and read back bit-exact, so
// anything beyond double rounding of a normalization means damage.
constexpr double kUnitQuaternionTolerance = 1e-9;

template <typename... Args>
[[noreturn]] void Fail(const Args&... parts) {
  std::ostringstream os;
  os << "map invariant violated: ";
  (os << ... << parts);
  throw InvariantError(os.str());
}

template <typename Records>
void CheckUniqueIds(const Records& records, const char* kind, const char* kinds) {
  std::vector<int64_t> ids;
  ids.reserve(records.size());
  for (const auto& r : records) {
    if (!r.id.valid()) Fail(kind, " with invalid id ", r.id);
    ids.push_back(r.id.value());
  }
  std::sort(ids.begin(), ids.end());
  const auto dup = std::adjacent_find(ids.begin(), ids.end());
  if (dup != ids.end()) Fail("two ", kinds, " have id ", *dup);
}

bool PoseIsValid(const Pose& p) {
  return p.rotation.coeffs().allFinite() && p.translation.allFinite() &&
         std::abs(p.rotation.norm() - 1.0) <= kUnitQuaternionTolerance;
}

}  // namespace

void CheckInvariants(const Map& map) {
  constexpr uint32_t kNo = Map::kNoIndex;
  CheckUniqueIds(map.sessions(), "session", "sessions");
  CheckUniqueIds(map.vertices(), "vertex", "vertices");
  CheckUniqueIds(map.landmarks(), "landmark", "landmarks");

  for (const Session& s : map.sessions()) {
    if (s.start_ns > s.end_ns) {
      Fail("session ", s.id, " '", s.name, "' ends (", s.end_ns, " ns) before it starts (",
           s.start_ns, " ns)");
    }
    if (s.kind != SessionKind::kRich && s.kind != SessionKind::kObservation) {
      Fail("session ", s.id, " has unknown kind ", static_cast<int>(s.kind));
    }
  }
  for (const Vertex& v : map.vertices()) {
    const Session* s = map.FindSession(v.session);
    if (s == nullptr) Fail("vertex ", v.id, " references missing session ", v.session);
    if (s->kind != SessionKind::kRich) {
      Fail("vertex ", v.id, " belongs to observation session ", v.session,
           " (observation sessions add no vertices)");
    }
    if (!PoseIsValid(v.map_from_body)) {
      Fail("vertex ", v.id, " has a non-finite pose or a non-unit rotation");
    }
  }

  for (uint32_t li = 0; li < map.landmarks().size(); ++li) {
    const Landmark& l = map.landmarks()[li];
    if (!l.position_in_map.allFinite()) Fail("landmark ", l.id, " has a non-finite position");
    const Session* s = map.FindSession(l.created_by);
    if (s == nullptr) Fail("landmark ", l.id, " was created by missing session ", l.created_by);
    if (s->kind != SessionKind::kRich) {
      Fail("landmark ", l.id, " was created by observation session ", l.created_by);
    }
    if (l.descriptor_count == 0 || l.descriptors.empty() ||
        l.descriptors.size() % l.descriptor_count != 0) {
      Fail("landmark ", l.id, " has ", l.descriptors.size(), " descriptor bytes for ",
           l.descriptor_count, " descriptors");
    }
  }

  // Observations: references and keypoint uniqueness.
  using Key = std::tuple<int64_t, int32_t, uint32_t>;
  std::vector<Key> keys;
  keys.reserve(map.observations().size());
  bool sorted = true;
  for (const Observation& o : map.observations()) {
    if (map.VertexIndex(o.vertex) == kNo) {
      Fail("an observation of landmark ", o.landmark, " references missing vertex ", o.vertex);
    }
    if (map.LandmarkIndex(o.landmark) == kNo) {
      Fail("an observation at vertex ", o.vertex, " references missing landmark ", o.landmark);
    }
    const auto seen = map.LandmarksObservedFrom(map.VertexIndex(o.vertex));
    if (!std::binary_search(seen.begin(), seen.end(), map.LandmarkIndex(o.landmark))) {
      Fail("vertex ", o.vertex, " observes landmark ", o.landmark,
           " but its landmark list lacks it");
    }
    if (o.camera.value() < 0) Fail("an observation at vertex ", o.vertex, " has camera ", o.camera);
    if (!std::isfinite(o.x) || !std::isfinite(o.y)) {
      Fail("observation (vertex ", o.vertex, ", camera ", o.camera, ", keypoint ", o.keypoint,
           ") has non-finite pixel coordinates");
    }
    const Key k{o.vertex.value(), o.camera.value(), o.keypoint};
    if (!keys.empty() && k <= keys.back()) sorted = false;
    keys.push_back(k);
  }
  if (!sorted) std::sort(keys.begin(), keys.end());
  const auto dup_key = std::adjacent_find(keys.begin(), keys.end());
  if (dup_key != keys.end()) {
    Fail("keypoint (vertex ", std::get<0>(*dup_key), ", camera ", std::get<1>(*dup_key),
         ", keypoint ", std::get<2>(*dup_key), ") observes more than one landmark");
  }
  keys.clear();
  keys.shrink_to_fit();
  // After the references: a dangling observation is the cause, a wrong count its symptom.
  for (uint32_t li = 0; li < map.landmarks().size(); ++li) {
    const Landmark& l = map.landmarks()[li];
    if (l.observation_count != map.ObservationsOf(li).size()) {
      Fail("landmark ", l.id, " records ", l.observation_count, " observations but has ",
           map.ObservationsOf(li).size());
    }
  }

  std::vector<std::pair<int64_t, int64_t>> mark_keys;
  mark_keys.reserve(map.marks().size());
  for (const ObservationMark& m : map.marks()) {
    if (map.LandmarkIndex(m.landmark) == kNo) {
      Fail("a mark of session ", m.session, " references missing landmark ", m.landmark);
    }
    const Session* s = map.FindSession(m.session);
    if (s == nullptr)
      Fail("a mark of landmark ", m.landmark, " references missing session ", m.session);
    if (s->kind != SessionKind::kObservation) {
      Fail("landmark ", m.landmark, " is marked by rich session ", m.session,
           " (marks belong to observation sessions)");
    }
    if (m.count == 0) Fail("mark (landmark ", m.landmark, ", session ", m.session, ") has count 0");
    mark_keys.emplace_back(m.landmark.value(), m.session.value());
  }
  std::sort(mark_keys.begin(), mark_keys.end());
  const auto dup_mark = std::adjacent_find(mark_keys.begin(), mark_keys.end());
  if (dup_mark != mark_keys.end()) {
    Fail("landmark ", dup_mark->first, " is marked twice by session ", dup_mark->second);
  }

  // The derived indices, recomputed from the records.
  std::vector<size_t> per_session(map.sessions().size(), 0);
  std::vector<SessionId> z;
  for (uint32_t li = 0; li < map.landmarks().size(); ++li) {
    const Landmark& l = map.landmarks()[li];
    z.clear();
    for (const uint32_t o : map.ObservationsOf(li)) {
      const Observation& obs = map.observations()[o];
      if (obs.landmark != l.id) Fail("observation index of landmark ", l.id, " is inconsistent");
      z.push_back(map.FindVertex(obs.vertex)->session);
    }
    for (const uint32_t m : map.MarksOf(li)) {
      if (map.marks()[m].landmark != l.id)
        Fail("mark index of landmark ", l.id, " is inconsistent");
      z.push_back(map.marks()[m].session);
    }
    std::sort(z.begin(), z.end());
    z.erase(std::unique(z.begin(), z.end()), z.end());
    const auto stored = map.SessionsObserving(li);
    if (!std::equal(z.begin(), z.end(), stored.begin(), stored.end())) {
      Fail("Z_l of landmark ", l.id, " holds ", stored.size(),
           " sessions but its observations and marks name ", z.size());
    }
    if (!std::binary_search(z.begin(), z.end(), l.created_by)) {
      Fail("landmark ", l.id, " is not observed in the session that created it (", l.created_by,
           ")");
    }
    for (const SessionId s : z) ++per_session[map.SessionIndex(s)];
  }
  for (uint32_t si = 0; si < map.sessions().size(); ++si) {
    if (per_session[si] != map.LandmarksObservedIn(map.sessions()[si].id)) {
      Fail("session ", map.sessions()[si].id, " landmark count is inconsistent");
    }
  }
  size_t seen_total = 0;
  for (uint32_t vi = 0; vi < map.vertices().size(); ++vi) {
    const auto seen = map.LandmarksObservedFrom(vi);
    if (!std::is_sorted(seen.begin(), seen.end()) ||
        std::adjacent_find(seen.begin(), seen.end()) != seen.end()) {
      Fail("landmarks of vertex ", map.vertices()[vi].id, " are not sorted and unique");
    }
    for (const uint32_t l : seen) {
      if (l >= map.landmarks().size())
        Fail("vertex ", map.vertices()[vi].id, " sees landmark index ", l);
    }
    seen_total += seen.size();
    const auto near = map.VerticesWithin(map.vertices()[vi].map_from_body.translation, 0.0);
    if (!std::binary_search(near.begin(), near.end(), vi)) {
      Fail("vertex ", map.vertices()[vi].id, " is missing from the spatial index");
    }
  }
  if (seen_total > map.observations().size()) {
    Fail("vertices see ", seen_total, " landmarks but there are only ", map.observations().size(),
         " observations");
  }
}

}  // namespace perennial::map
