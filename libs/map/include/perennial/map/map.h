#pragma once
// The in-memory multi-session map that the algorithms (candidate retrieval, ranking, summarization)
// work on: the raw records in dense vectors plus the indices they need, built once on
// construction. A Map is immutable; mutations go through the MapStore, which hands out a new Map.
//
// Dense indices (uint32_t, positions in sessions()/vertices()/landmarks()/observations()/marks())
// are valid for this Map object only; ids are stable across versions of the stored map.
#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "perennial/map/types.h"
#include "perennial/map/vertex_grid.h"

namespace perennial::map {

struct MapOptions {
  // Cell edge of the vertex grid. Queries cost ~ (2r/cell + 1)^2 cell look-ups plus the vertices
  // in them; 15 m suits the 20-50 m candidate radii of the method.
  double grid_cell_m = 15.0;

  bool Check(std::string* why) const;
};

class Map {
 public:
  static constexpr uint32_t kNoIndex = std::numeric_limits<uint32_t>::max();

  Map();
  // Indexes `data`. Does not validate it: records that reference missing ids are kept but left
  // out of the derived indices, so that CheckInvariants() can report them. Throws InputError if
  // `options` is invalid or the map exceeds 2^32-2 records of one kind.
  explicit Map(MapData data, MapVersion version = 0, const MapOptions& options = {});

  // Moves the records out and leaves an empty map of version 0: for code that indexes records
  // only to check them (e.g. a decoder running CheckInvariants) and hands them on.
  MapData ReleaseData() &&;

  MapVersion version() const { return version_; }
  const MapOptions& options() const { return options_; }
  const MapData& data() const { return data_; }
  const std::vector<Session>& sessions() const { return data_.sessions; }
  const std::vector<Vertex>& vertices() const { return data_.vertices; }
  const std::vector<Landmark>& landmarks() const { return data_.landmarks; }
  const std::vector<Observation>& observations() const { return data_.observations; }
  const std::vector<ObservationMark>& marks() const { return data_.marks; }

  // Dense index of an id, or kNoIndex when the map does not hold it.
  uint32_t SessionIndex(SessionId id) const;
  uint32_t VertexIndex(VertexId id) const;
  uint32_t LandmarkIndex(LandmarkId id) const;
  // nullptr when absent.
  const Session* FindSession(SessionId id) const;
  const Vertex* FindVertex(VertexId id) const;
  const Landmark* FindLandmark(LandmarkId id) const;

  // Z_l of landmark `landmark_index`: the sessions that observed it (sessions of its observations
  // and of its marks), sorted by id, without duplicates.
  std::span<const SessionId> SessionsObserving(uint32_t landmark_index) const;
  // Indices into observations() of the landmark's keypoint observations.
  std::span<const uint32_t> ObservationsOf(uint32_t landmark_index) const;
  // Indices into marks() of the landmark's observation-session marks.
  std::span<const uint32_t> MarksOf(uint32_t landmark_index) const;
  // Keypoint observations plus the counts of all marks: the landmark's total observation count.
  uint64_t TotalObservationCount(uint32_t landmark_index) const;
  // Landmark indices observed from vertex `vertex_index`, sorted, without duplicates.
  std::span<const uint32_t> LandmarksObservedFrom(uint32_t vertex_index) const;
  // Number of landmarks whose Z_l holds `session`.
  size_t LandmarksObservedIn(SessionId session) const;

  // Vertex indices whose position (map_from_body translation) is within radius_m of the point,
  // in increasing order.
  std::vector<uint32_t> VerticesWithin(const Eigen::Vector3d& position_in_map,
                                       double radius_m) const;
  // The candidate set C_k of the method: the landmarks observed from the vertices within radius_m
  // of `position_in_map`, as landmark indices in increasing order (no duplicates).
  std::vector<uint32_t> CandidateLandmarkIndices(const Eigen::Vector3d& position_in_map,
                                                 double radius_m) const;
  // The same as ids.
  std::vector<LandmarkId> CandidateLandmarks(const Eigen::Vector3d& position_in_map,
                                             double radius_m) const;

 private:
  // Maps an id to a dense index through a direct table when ids are dense enough (store-assigned
  // ids are sequential with holes after removals), else a sorted id list.
  class IdIndex {
   public:
    template <typename Records>
    void Build(const Records& records);
    uint32_t Find(int64_t id) const;

   private:
    int64_t min_id_ = 0;
    std::vector<uint32_t> direct_;
    std::vector<std::pair<int64_t, uint32_t>> sorted_;
  };

  MapData data_;
  MapVersion version_ = 0;
  MapOptions options_;
  IdIndex session_index_;
  IdIndex vertex_index_;
  IdIndex landmark_index_;
  // Per-landmark CSR arrays: Z_l, observations, marks.
  std::vector<uint32_t> z_begin_;
  std::vector<SessionId> z_sessions_;
  std::vector<uint32_t> obs_begin_;
  std::vector<uint32_t> obs_of_landmark_;
  std::vector<uint32_t> mark_begin_;
  std::vector<uint32_t> marks_of_landmark_;
  // Per-vertex CSR: observed landmark indices.
  std::vector<uint32_t> seen_begin_;
  std::vector<uint32_t> seen_landmarks_;
  std::vector<uint32_t> landmarks_per_session_;  // by session index
  VertexGrid grid_;
};

}  // namespace perennial::map
