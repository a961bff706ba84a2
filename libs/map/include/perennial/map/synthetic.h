#pragma once
// A synthetic multi-session map for tests and benchmarks, shaped like the paper's maps: several
// rich sessions drive the same route (vertices ~1 m apart, in slightly different lanes), each
// triangulating its own landmarks within ~30 m of the route and re-observing some landmarks of
// earlier sessions; each landmark is observed ~14 times from nearby vertices by 4 cardinal
// cameras; observation sessions mark a fraction of the landmarks. Deterministic for a seed.
#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "perennial/map/map.h"
#include "perennial/map/map_store.h"

namespace perennial::map {

struct SyntheticMapOptions {
  uint32_t num_rich_sessions = 3;
  uint32_t num_observation_sessions = 2;
  uint32_t num_vertices = 10000;  // over all rich sessions
  uint32_t num_landmarks = 350000;
  // 350k landmarks x 14.3 = 5.0M observations, the benchmark's scale.
  double mean_observations_per_landmark = 14.3;
  double vertex_spacing_m = 1.0;
  double max_landmark_distance_m = 30.0;  // lateral distance from the route
  // Fraction of a session's landmarks that one later rich session re-observes.
  double reobserve_fraction = 0.2;
  // Fraction of all landmarks each observation session marks.
  double mark_fraction = 0.3;
  uint32_t descriptor_bytes = 64;
  uint32_t num_cameras = 4;
  uint64_t seed = 1;

  bool Check(std::string* why) const;
};

class SyntheticMapGenerator {
 public:
  // Throws InputError when `options` is invalid.
  explicit SyntheticMapGenerator(const SyntheticMapOptions& options);

  const SyntheticMapOptions& options() const { return options_; }
  double route_length_m() const;
  // The route's centre line at arc length s (clamped to the route).
  Eigen::Vector3d RoutePoint(double s) const;

  // Rich session k (0-based). Sessions that created the landmarks it re-observes must have been
  // reported through Committed(); throws InvariantError otherwise.
  RichSessionInput RichSession(uint32_t k) const;
  void Committed(uint32_t k, const RichSessionIds& ids);
  // Observation session k; requires every rich session committed.
  ObservationSessionInput ObservationSession(uint32_t k) const;

 private:
  struct WorldLandmark {
    double s;        // arc length along the route
    double lateral;  // signed distance from the centre line
    double height;
    uint32_t creator;       // rich session that triangulates it
    uint32_t reobserver;    // later rich session that re-observes it, or kNone
    uint32_t observations;  // total keypoint observations
  };
  static constexpr uint32_t kNone = 0xffffffffu;

  Eigen::Vector3d LandmarkPosition(const WorldLandmark& l) const;
  uint32_t VerticesInSession(uint32_t k) const;

  SyntheticMapOptions options_;
  std::vector<Eigen::Vector3d> route_;  // centre line sampled every metre
  std::vector<double> heading_;
  std::vector<WorldLandmark> world_;
  std::vector<int64_t> landmark_id_;  // store id of world landmark i, or -1 before its commit
  std::vector<bool> committed_;
};

struct SyntheticMapCounts {
  uint64_t sessions = 0;
  uint64_t vertices = 0;
  uint64_t landmarks = 0;
  uint64_t observations = 0;
  uint64_t marks = 0;
};

// Generates the map of `options` and commits it to `store` session by session (rich sessions
// first, then observation sessions). Returns what was written.
SyntheticMapCounts WriteSyntheticMap(const SyntheticMapOptions& options, MapStore* store,
                                     const WriteOptions& write_options = {});

// The same sessions assembled in memory with the store's sequential ids (1, 2, ... in commit
// order), without the SQLite round trip: for benchmarks and tests of what runs on a loaded map.
Map SyntheticMapInMemory(const SyntheticMapOptions& options);

}  // namespace perennial::map
