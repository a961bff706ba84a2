#pragma once
// The records of the multi-session map. Everything is expressed in the one map frame.
//
// A rich session contributes vertices (keyframes), landmarks and the keypoint observations that
// link them; an observation session contributes only marks (landmark, session, count): "this
// landmark was seen during that localization run". Z_l, the set of sessions that observed landmark
// l, is the sessions of l's observations together with the sessions of l's marks.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "perennial/common/strong_id.h"
#include "perennial/geometry/rigid3d.h"

namespace perennial::map {

struct SessionTag;
struct VertexTag;
struct LandmarkTag;
struct CameraTag;
using SessionId = StrongId<SessionTag>;
using VertexId = StrongId<VertexTag>;
using LandmarkId = StrongId<LandmarkTag>;
// Index of a camera in the vehicle's rig (0..n-1).
using CameraIndex = StrongId<CameraTag, int32_t>;

// Monotonic version of a stored map; every committed mutation adds one. A new map is version 0.
using MapVersion = int64_t;

// Poses of the map are the geometry library's rigid transforms (map_from_body).
using Pose = geometry::Rigid3d;

enum class SessionKind : int32_t { kRich = 0, kObservation = 1 };

// "rich" / "observation".
std::string_view SessionKindName(SessionKind kind);
// Inverse of SessionKindName; throws InputError naming `name` when it is neither.
SessionKind ParseSessionKind(std::string_view name);

struct Session {
  SessionId id;
  std::string name;
  SessionKind kind = SessionKind::kRich;
  int64_t start_ns = 0;
  int64_t end_ns = 0;
  // Free-form appearance conditions, e.g. {"daylight": "night", "weather": "rain"}.
  std::map<std::string, std::string> conditions;
  // Free-form note (JSON text by convention) recording why the session was added as rich or
  // observation: the decision inputs of the map update.
  std::string decision;

  bool operator==(const Session&) const = default;
};

struct Vertex {
  VertexId id;
  SessionId session;
  int64_t stamp_ns = 0;
  Pose map_from_body;
};

struct Landmark {
  LandmarkId id;
  Eigen::Vector3d position_in_map = Eigen::Vector3d::Zero();
  // `descriptor_count` descriptors of descriptors.size() / descriptor_count bytes each, packed
  // back to back (e.g. one 64-byte = 512-bit binary descriptor).
  uint32_t descriptor_count = 0;
  std::vector<uint8_t> descriptors;
  // The rich session that triangulated the landmark.
  SessionId created_by;
  // Number of keypoint observations (rows of Observation) of this landmark; mark counts of
  // observation sessions are kept on the marks.
  uint32_t observation_count = 0;

  size_t descriptor_bytes() const {
    return descriptor_count == 0 ? 0 : descriptors.size() / descriptor_count;
  }
};

// Keypoint `keypoint` of camera `camera` at `vertex` is the image of `landmark`. A keypoint
// (vertex, camera, keypoint) observes at most one landmark.
struct Observation {
  VertexId vertex;
  LandmarkId landmark;
  CameraIndex camera;
  uint32_t keypoint = 0;
  float x = 0.0f;  // pixel coordinates of the keypoint
  float y = 0.0f;

  bool operator==(const Observation&) const = default;
};

// An observation session saw `landmark` `count` times (count >= 1).
struct ObservationMark {
  LandmarkId landmark;
  SessionId session;
  uint32_t count = 0;

  bool operator==(const ObservationMark&) const = default;
};

// Field-by-field equality of records, with the floating-point ==: a NaN differs from itself, and
// a rotation from its negated quaternion (the same rotation, other stored numbers).
bool operator==(const Vertex& a, const Vertex& b);
bool operator==(const Landmark& a, const Landmark& b);

// The raw content of a map, as stored. The Map class indexes it.
struct MapData {
  std::vector<Session> sessions;
  std::vector<Vertex> vertices;
  std::vector<Landmark> landmarks;
  std::vector<Observation> observations;
  std::vector<ObservationMark> marks;

  // The same records in the same order.
  bool operator==(const MapData&) const = default;
};

// Where `got` first differs from `want`, table by table in the order above ("landmarks: 8859
// records, expected 9000; record 12 is landmark 40 (3 observations), expected landmark 41 (2
// observations)"), or empty when they are equal: for tests and checks that compare whole maps.
std::string FirstDifference(const MapData& got, const MapData& want);

}  // namespace perennial::map
