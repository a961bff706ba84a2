#pragma once
// Small hand-made maps for the summarization tests, built as MapData directly.
#include <cstdint>
#include <random>
#include <vector>

#include "perennial/map/map.h"
#include "perennial/map/types.h"

namespace perennial::summarization::testing {

// Builds a map from a per-landmark list of observing vertices and per-landmark observation
// session marks (mark count 1 each). Sessions: 1 = rich (creates everything and owns the
// vertices), 2..(1 + num_observation_sessions) = observation sessions.
class MapBuilder {
 public:
  MapBuilder(uint32_t num_vertices, uint32_t num_observation_sessions) {
    data_.sessions.push_back({map::SessionId(1), "rich", map::SessionKind::kRich, 0, 100, {}, ""});
    for (uint32_t s = 0; s < num_observation_sessions; ++s) {
      data_.sessions.push_back({map::SessionId(2 + s), "obs " + std::to_string(s),
                                map::SessionKind::kObservation, 200, 300, {}, ""});
    }
    for (uint32_t v = 0; v < num_vertices; ++v) {
      map::Vertex vx;
      vx.id = map::VertexId(10 + v);
      vx.session = map::SessionId(1);
      vx.stamp_ns = v;
      vx.map_from_body.translation = Eigen::Vector3d(v, 0, 0);
      data_.vertices.push_back(vx);
    }
    next_keypoint_.assign(num_vertices, 0);
  }

  void SetCreatedBy(uint32_t landmark_index, map::SessionId session) {
    data_.landmarks[landmark_index].created_by = session;
  }

  // Adds a landmark seen from `vertices` (indices) and marked by the observation sessions
  // `marked_by` (0-based), each mark with `mark_count` sightings. Returns its dense index.
  uint32_t AddLandmark(const std::vector<uint32_t>& vertices, const std::vector<uint32_t>& marked_by = {},
                       uint32_t mark_count = 1) {
    const auto index = static_cast<uint32_t>(data_.landmarks.size());
    map::Landmark l;
    l.id = map::LandmarkId(1000 + index);
    l.position_in_map = Eigen::Vector3d(index, 5, 1);
    l.descriptor_count = 1;
    l.descriptors.assign(32, static_cast<uint8_t>(index));
    l.created_by = map::SessionId(1);
    l.observation_count = static_cast<uint32_t>(vertices.size());
    data_.landmarks.push_back(l);
    for (const uint32_t v : vertices) {
      map::Observation o;
      o.vertex = data_.vertices[v].id;
      o.landmark = l.id;
      o.camera = map::CameraIndex(0);
      o.keypoint = next_keypoint_[v]++;
      data_.observations.push_back(o);
    }
    for (const uint32_t s : marked_by) {
      data_.marks.push_back({l.id, map::SessionId(2 + s), mark_count});
    }
    return index;
  }

  map::Map Build() const { return map::Map(data_); }
  const map::MapData& data() const { return data_; }

 private:
  map::MapData data_;
  std::vector<uint32_t> next_keypoint_;
};

// A random instance: `num_landmarks` landmarks each seen from a contiguous run of 1..max_run of
// `num_vertices` vertices and marked by a random subset of 2 observation sessions.
inline map::Map RandomMap(uint32_t num_landmarks, uint32_t num_vertices, uint32_t max_run,
                          uint64_t seed) {
  std::mt19937_64 rng(seed);
  MapBuilder b(num_vertices, 2);
  for (uint32_t i = 0; i < num_landmarks; ++i) {
    const uint32_t run = 1 + static_cast<uint32_t>(rng() % max_run);
    const uint32_t first = static_cast<uint32_t>(rng() % num_vertices);
    std::vector<uint32_t> vs;
    for (uint32_t k = 0; k < run && first + k < num_vertices; ++k) vs.push_back(first + k);
    std::vector<uint32_t> marks;
    for (uint32_t s = 0; s < 2; ++s) {
      if (rng() % 3 == 0) marks.push_back(s);
    }
    b.AddLandmark(vs, marks, 1 + static_cast<uint32_t>(rng() % 4));
  }
  return b.Build();
}

}  // namespace perennial::summarization::testing
