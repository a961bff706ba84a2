#pragma once
// Building a rich session from keyframes with known poses (ground truth now, estimated poses in
// the map update later): feature tracks, triangulation, refinement, and the RichSessionInput that
// map::MapStore::AddRichSession commits.
//
// Tracks: the keypoints of recent keyframes are matched per camera pair (same camera over a window
// of keyframes and, when enabled, the other cameras of the rig at the same and the previous
// keyframe) with the
// features library's brute-force matcher and ratio test, then gated by the epipolar constraint of
// the known poses. Matches are joined into tracks by union-find; a union that would put two
// keypoints of the same image into one track is refused (a landmark has one image per view).
// Each track with at least 2 keypoints is triangulated (triangulation.h); tracks whose
// observations disagree have the worst observation dropped while at least 2 remain.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "perennial/features/matching.h"
#include "perennial/geometry/camera_rig.h"
#include "perennial/io/sortie.h"
#include "perennial/map/map_store.h"
#include "perennial/mapping/triangulation.h"
#include "perennial/msg/messages.h"

namespace perennial::mapping {

// One rig instant: its features (camera_index = index into the rig) and body pose in the map.
struct Keyframe {
  int64_t stamp_ns = 0;
  geometry::Rigid3d map_from_body;
  msg::FeatureFrame features;
  // Keypoints already explained by map landmarks (the localization's inliers in the map update):
  // a track that reaches one of them is that landmark seen again, so it is not triangulated as a
  // new one. exclude[camera_index][keypoint]; missing entries exclude nothing.
  std::vector<std::vector<bool>> exclude;
};

struct SessionBuilderOptions {
  features::MatchOptions matching;  // ratio test, distance bound, one match per keypoint
  // Largest angle (degrees) between a bearing and the epipolar plane of its match. 0.3 degrees is
  // about 2 px on the simulator's fish-eyes and 2.5 px on EuRoC: several sigma of the keypoint
  // noise while cutting the set of admissible mismatches to a thin band of the image.
  double max_epipolar_deg = 0.3;
  // Match the other cameras of the rig too (where their views overlap).
  bool match_across_cameras = true;
  // Same-camera matching reaches back this many keyframes (k-1 .. k-window), so that a track
  // survives missed detections and failed ratio tests instead of splitting into several landmarks.
  int match_window = 4;
  TriangulationOptions triangulation;

  bool Check(std::string* why) const;
};

struct SessionBuildStats {
  uint64_t matches = 0;  // pairwise matches that passed the descriptor and epipolar tests
  uint64_t tracks = 0;   // tracks with at least 2 keypoints
  uint64_t rejected_parallax = 0;
  uint64_t rejected_depth = 0;
  uint64_t rejected_reprojection = 0;
  uint64_t rejected_existing = 0;  // tracks through an excluded keypoint (Keyframe::exclude)
};

struct SessionBuild {
  map::RichSessionInput input;  // vertices parallel to the keyframes
  SessionBuildStats stats;
};

// Builds the session named `name` from `keyframes` (in time order). Landmark descriptors are the
// medoid of the track's descriptors (the one with the least total Hamming distance to the others).
// Throws InputError for options that do not Check, an empty keyframe list, a camera_index outside
// the rig, or keypoints whose descriptor sizes differ.
SessionBuild BuildSession(const geometry::CameraRig& rig, const std::vector<Keyframe>& keyframes,
                          const std::string& name, const SessionBuilderOptions& options = {});

// Which trajectory of a sortie poses its keyframes.
enum class KeyframePoses {
  kGroundTruth,  // Sortie::GroundTruthAt (world frame = map frame)
  kReference,    // Sortie::ReferenceAt: the vehicle's GNSS/INS trajectory, else the ground truth
};

// The keyframes of a sortie (io::ReadSortie, with features: features::ExtractSortieFeatures) with
// their map_from_body from `poses`. Throws InputError naming the file when the sortie has no such
// trajectory, a frame has no features, or a frame lies outside the trajectory's time span.
std::vector<Keyframe> PosedKeyframes(const io::Sortie& sortie, KeyframePoses poses);
inline std::vector<Keyframe> GroundTruthKeyframes(const io::Sortie& sortie) {
  return PosedKeyframes(sortie, KeyframePoses::kGroundTruth);
}

}  // namespace perennial::mapping
