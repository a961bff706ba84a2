#pragma once
// Map deltas: what turns one map version into a later one, so that a replica that holds version
// X follows the map store to version Y without a new snapshot. A delta lists, per kind of record,
// the records added (ids the base lacks), the records changed (ids the base holds, with their new
// content: a vertex re-posed, a landmark re-positioned or re-observed, a mark recounted) and the
// ids removed. Records are identified by their id; observations, which have none, by their
// keypoint (vertex, camera, keypoint), and marks by (landmark, session).
//
// The bytes are a Protobuf payload: the Delta message of libs/map/proto/perennial/map/pb/map.proto
// inside the envelope of payload.proto.
#include <compare>
#include <string>
#include <string_view>
#include <vector>

#include "perennial/map/map.h"
#include "perennial/map/types.h"

namespace perennial::map {

struct ObservationKey {
  VertexId vertex;
  CameraIndex camera;
  uint32_t keypoint = 0;

  auto operator<=>(const ObservationKey&) const = default;
};

struct MarkKey {
  LandmarkId landmark;
  SessionId session;

  auto operator<=>(const MarkKey&) const = default;
};

struct RemovedRecords {
  std::vector<SessionId> sessions;
  std::vector<VertexId> vertices;
  std::vector<LandmarkId> landmarks;
  std::vector<ObservationKey> observations;
  std::vector<MarkKey> marks;

  bool operator==(const RemovedRecords&) const = default;
};

struct MapDelta {
  MapVersion base_version = 0;
  MapVersion next_version = 0;
  MapData added;
  MapData changed;
  RemovedRecords removed;

  // Nothing added, changed or removed.
  bool empty() const;
  bool operator==(const MapDelta&) const = default;
};

// The delta from `base` to `next` (base_version and next_version are their versions), every list
// in id (key) order. Linear in the two maps' sizes, plus a sort of the records that are not in key
// order (a map loaded from the store is). Throws InvariantError when a map holds an id (key)
// twice.
MapDelta Diff(const Map& base, const Map& next);

// The records of the map that `delta` leads to from `base`, the map at `base_version`: every kind
// in id (key) order, which is MapStore::Load's order, so
//   ApplyDelta(base.data(), base.version(), Diff(base, next), &v) == next.data()
// whenever next's records are in key order (and always up to order). Sets `*next_version` (when
// not null). The base is the caller's own, valid map (InvariantError when it holds an id twice);
// the delta is input: throws InputError "delta from version X applied to version Y" when it was
// made from another version, and InputError naming the record when it adds an id the base holds,
// changes or removes one it lacks, names one twice, both changes and removes one, or leads to a
// map that violates the invariants (checked on the result, linear in its size).
MapData ApplyDelta(const MapData& base, MapVersion base_version, const MapDelta& delta,
                   MapVersion* next_version);

// Faithful: every list in its order. Throws InputError beyond protobuf's 2 GiB limit.
std::string EncodeDelta(const MapDelta& delta);
// Throws InputError starting with "map delta:" for bytes that are not a delta payload, truncated or
// damaged ones (see DecodeSnapshot), columns of unequal length, unknown session kinds, a condition
// given twice and negative versions. What the records mean is checked when the delta is applied.
MapDelta DecodeDelta(std::string_view bytes);

}  // namespace perennial::map
