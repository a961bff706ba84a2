#include "perennial/map/delta.h"

#include <algorithm>
#include <numeric>

#include "checked_map.h"
#include "payload.h"
#include "perennial/common/error.h"
#include "records_pb.h"

namespace perennial::map {
namespace {

SessionId KeyOf(const Session& r) { return r.id; }
VertexId KeyOf(const Vertex& r) { return r.id; }
LandmarkId KeyOf(const Landmark& r) { return r.id; }
ObservationKey KeyOf(const Observation& r) { return {r.vertex, r.camera, r.keypoint}; }
MarkKey KeyOf(const ObservationMark& r) { return {r.landmark, r.session}; }

template <typename Tag, typename Rep>
std::string KeyText(StrongId<Tag, Rep> id) {
  return std::to_string(id.value());
}
std::string KeyText(const ObservationKey& k) {
  return "(vertex " + KeyText(k.vertex) + ", camera " + KeyText(k.camera) + ", keypoint " +
         std::to_string(k.keypoint) + ")";
}
std::string KeyText(const MarkKey& k) {
  return "(landmark " + KeyText(k.landmark) + ", session " + KeyText(k.session) + ")";
}

// Indices of `records` in key order; maps from the store are in key order already.
template <typename Record>
std::vector<uint32_t> KeyOrder(const std::vector<Record>& records) {
  std::vector<uint32_t> order(records.size());
  std::iota(order.begin(), order.end(), 0u);
  const auto less = [&](uint32_t a, uint32_t b) { return KeyOf(records[a]) < KeyOf(records[b]); };
  if (!std::is_sorted(order.begin(), order.end(), less)) {
    std::stable_sort(order.begin(), order.end(), less);
  }
  return order;
}

// The first key that `order` (a key order of `records`) meets twice, or nullptr.
template <typename Record>
const Record* FirstDuplicate(const std::vector<Record>& records,
                             const std::vector<uint32_t>& order) {
  for (size_t k = 1; k < order.size(); ++k) {
    if (KeyOf(records[order[k]]) == KeyOf(records[order[k - 1]])) return &records[order[k]];
  }
  return nullptr;
}

// Key order of a map's records, which must not repeat a key (InvariantError naming the map).
template <typename Record>
std::vector<uint32_t> UniqueKeyOrder(const std::vector<Record>& records, const char* kind,
                                     const char* map_name) {
  std::vector<uint32_t> order = KeyOrder(records);
  if (const Record* dup = FirstDuplicate(records, order)) {
    throw InvariantError(std::string(kind) + " " + KeyText(KeyOf(*dup)) + " appears twice in " +
                         map_name);
  }
  return order;
}

template <typename Record, typename Key>
void DiffRecords(const std::vector<Record>& base, const std::vector<Record>& next, const char* kind,
                 std::vector<Record>* added, std::vector<Record>* changed,
                 std::vector<Key>* removed) {
  const std::vector<uint32_t> b = UniqueKeyOrder(base, kind, "the base map of Diff");
  const std::vector<uint32_t> n = UniqueKeyOrder(next, kind, "the next map of Diff");
  size_t i = 0;
  size_t j = 0;
  while (i < b.size() || j < n.size()) {
    if (j == n.size() || (i < b.size() && KeyOf(base[b[i]]) < KeyOf(next[n[j]]))) {
      removed->push_back(KeyOf(base[b[i++]]));
    } else if (i == b.size() || KeyOf(next[n[j]]) < KeyOf(base[b[i]])) {
      added->push_back(next[n[j++]]);
    } else {
      if (!(base[b[i]] == next[n[j]])) changed->push_back(next[n[j]]);
      ++i;
      ++j;
    }
  }
}

// One kind of records of ApplyDelta: base minus removed, with changed replacing their base
// records, plus added, in key order.
template <typename Record, typename Key>
std::vector<Record> ApplyRecords(const std::vector<Record>& base, const std::vector<Record>& added,
                                 const std::vector<Record>& changed,
                                 const std::vector<Key>& removed_keys, const char* kind,
                                 const std::string& base_name) {
  const auto fail = [&](const std::string& what, const Key& key, const std::string& why) {
    throw InputError("map delta: " + what + " " + kind + " " + KeyText(key) + why);
  };
  const std::string lacks = ", which " + base_name + " does not hold";
  const std::vector<uint32_t> b = UniqueKeyOrder(base, kind, "the base map of ApplyDelta");
  const std::vector<uint32_t> a = KeyOrder(added);
  if (const Record* dup = FirstDuplicate(added, a)) fail("adds", KeyOf(*dup), " twice");
  const std::vector<uint32_t> c = KeyOrder(changed);
  if (const Record* dup = FirstDuplicate(changed, c)) fail("changes", KeyOf(*dup), " twice");
  std::vector<Key> removed = removed_keys;
  std::sort(removed.begin(), removed.end());
  if (const auto dup = std::adjacent_find(removed.begin(), removed.end()); dup != removed.end()) {
    fail("removes", *dup, " twice");
  }

  std::vector<Record> out;
  out.reserve(base.size() + added.size() - std::min(base.size(), removed.size()));
  size_t ai = 0;
  size_t ci = 0;
  size_t ri = 0;
  for (const uint32_t bi : b) {
    const Key key = KeyOf(base[bi]);
    for (; ai < a.size() && KeyOf(added[a[ai]]) < key; ++ai) out.push_back(added[a[ai]]);
    if (ai < a.size() && KeyOf(added[a[ai]]) == key) {
      fail("adds", key, ", which " + base_name + " already holds");
    }
    if (ci < c.size() && KeyOf(changed[c[ci]]) < key) fail("changes", KeyOf(changed[c[ci]]), lacks);
    if (ri < removed.size() && removed[ri] < key) fail("removes", removed[ri], lacks);
    const bool is_changed = ci < c.size() && KeyOf(changed[c[ci]]) == key;
    const bool is_removed = ri < removed.size() && removed[ri] == key;
    if (is_changed && is_removed) fail("both changes and removes", key, "");
    if (is_removed) {
      ++ri;
    } else if (is_changed) {
      out.push_back(changed[c[ci++]]);
    } else {
      out.push_back(base[bi]);
    }
  }
  for (; ai < a.size(); ++ai) out.push_back(added[a[ai]]);
  if (ci < c.size()) fail("changes", KeyOf(changed[c[ci]]), lacks);
  if (ri < removed.size()) fail("removes", removed[ri], lacks);
  return out;
}

// Removed keys: ids as one packed column, observation and mark keys column-wise.
template <typename Id>
void IdsToPb(const std::vector<Id>& ids, google::protobuf::RepeatedField<int64_t>* out) {
  out->Reserve(static_cast<int>(ids.size()));
  for (const Id id : ids) out->Add(id.value());
}
template <typename Id>
std::vector<Id> IdsFromPb(const google::protobuf::RepeatedField<int64_t>& ids) {
  std::vector<Id> out;
  out.reserve(static_cast<size_t>(ids.size()));
  for (const int64_t id : ids) out.emplace_back(id);
  return out;
}

}  // namespace

bool MapDelta::empty() const { return *this == MapDelta{base_version, next_version}; }

MapDelta Diff(const Map& base, const Map& next) {
  MapDelta d;
  d.base_version = base.version();
  d.next_version = next.version();
  const MapData& b = base.data();
  const MapData& n = next.data();
  DiffRecords(b.sessions, n.sessions, "session", &d.added.sessions, &d.changed.sessions,
              &d.removed.sessions);
  DiffRecords(b.vertices, n.vertices, "vertex", &d.added.vertices, &d.changed.vertices,
              &d.removed.vertices);
  DiffRecords(b.landmarks, n.landmarks, "landmark", &d.added.landmarks, &d.changed.landmarks,
              &d.removed.landmarks);
  DiffRecords(b.observations, n.observations, "observation", &d.added.observations,
              &d.changed.observations, &d.removed.observations);
  DiffRecords(b.marks, n.marks, "mark", &d.added.marks, &d.changed.marks, &d.removed.marks);
  return d;
}

MapData ApplyDelta(const MapData& base, MapVersion base_version, const MapDelta& delta,
                   MapVersion* next_version) {
  if (delta.base_version != base_version) {
    throw InputError("delta from version " + std::to_string(delta.base_version) +
                     " applied to version " + std::to_string(base_version));
  }
  const std::string name = "version " + std::to_string(base_version);
  const MapData& add = delta.added;
  const MapData& change = delta.changed;
  const RemovedRecords& remove = delta.removed;
  MapData next;
  next.sessions =
      ApplyRecords(base.sessions, add.sessions, change.sessions, remove.sessions, "session", name);
  next.vertices =
      ApplyRecords(base.vertices, add.vertices, change.vertices, remove.vertices, "vertex", name);
  next.landmarks = ApplyRecords(base.landmarks, add.landmarks, change.landmarks, remove.landmarks,
                                "landmark", name);
  next.observations = ApplyRecords(base.observations, add.observations, change.observations,
                                   remove.observations, "observation", name);
  next.marks = ApplyRecords(base.marks, add.marks, change.marks, remove.marks, "mark", name);
  next = internal::CheckedMapData(std::move(next), delta.next_version,
                                  "map delta from version " + std::to_string(base_version) +
                                      " to " + std::to_string(delta.next_version));
  if (next_version != nullptr) *next_version = delta.next_version;
  return next;
}

std::string EncodeDelta(const MapDelta& delta) {
  pb::Delta d;
  d.set_base_version(delta.base_version);
  d.set_next_version(delta.next_version);
  internal::ToPb(delta.added, d.mutable_added());
  internal::ToPb(delta.changed, d.mutable_changed());
  pb::RemovedRecords* removed = d.mutable_removed();
  IdsToPb(delta.removed.sessions, removed->mutable_sessions());
  IdsToPb(delta.removed.vertices, removed->mutable_vertices());
  IdsToPb(delta.removed.landmarks, removed->mutable_landmarks());
  pb::ObservationKeys* obs = removed->mutable_observations();
  for (const ObservationKey& k : delta.removed.observations) {
    obs->add_vertex(k.vertex.value());
    obs->add_camera(k.camera.value());
    obs->add_keypoint(k.keypoint);
  }
  pb::MarkKeys* marks = removed->mutable_marks();
  for (const MarkKey& k : delta.removed.marks) {
    marks->add_landmark(k.landmark.value());
    marks->add_session(k.session.value());
  }
  return internal::Wrap(pb::PAYLOAD_KIND_DELTA, d);
}

MapDelta DecodeDelta(std::string_view bytes) {
  constexpr std::string_view kContext = "map delta";
  pb::Delta d;
  internal::Unwrap(bytes, pb::PAYLOAD_KIND_DELTA, &d);
  if (d.base_version() < 0 || d.next_version() < 0) {
    internal::FailPayload(kContext, "negative version (from " + std::to_string(d.base_version()) +
                                        " to " + std::to_string(d.next_version()) + ")");
  }
  MapDelta out;
  out.base_version = d.base_version();
  out.next_version = d.next_version();
  out.added = internal::FromPb(d.added(), "map delta: added records");
  out.changed = internal::FromPb(d.changed(), "map delta: changed records");
  const pb::RemovedRecords& removed = d.removed();
  out.removed.sessions = IdsFromPb<SessionId>(removed.sessions());
  out.removed.vertices = IdsFromPb<VertexId>(removed.vertices());
  out.removed.landmarks = IdsFromPb<LandmarkId>(removed.landmarks());
  const pb::ObservationKeys& obs = removed.observations();
  const size_t n = internal::RequireEqualColumns(kContext, "removed observations",
                                                 {{"vertex", obs.vertex_size()},
                                                  {"camera", obs.camera_size()},
                                                  {"keypoint", obs.keypoint_size()}});
  out.removed.observations.reserve(n);
  for (int i = 0; i < static_cast<int>(n); ++i) {
    out.removed.observations.push_back(
        {VertexId(obs.vertex(i)), CameraIndex(obs.camera(i)), obs.keypoint(i)});
  }
  const pb::MarkKeys& marks = removed.marks();
  const size_t m = internal::RequireEqualColumns(
      kContext, "removed marks",
      {{"landmark", marks.landmark_size()}, {"session", marks.session_size()}});
  out.removed.marks.reserve(m);
  for (int i = 0; i < static_cast<int>(m); ++i) {
    out.removed.marks.push_back({LandmarkId(marks.landmark(i)), SessionId(marks.session(i))});
  }
  return out;
}

}  // namespace perennial::map
