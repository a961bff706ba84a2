#pragma once
// The scenario simulator: generates the world of a scenario, drives the vehicle along the route
// once per traversal, and records each traversal (a sortie) as one MCAP file with the topics a
// real vehicle would record plus the simulator's ground truth:
//
//   /rig                        RigDescription (latched, at the first stamp)
//   /features                   FeatureFrame, one per rig instant (all four cameras)
//   /odometry/wheel             WheelOdometry, at odometry.rate_hz, with scale, yaw drift, noise
//   /gnss/fix                   PoseStamped: a GNSS position fix at gnss.rate_hz, metres off
//                               and with outages (GnssOptions); child frame "gnss", no orientation
//   /reference/pose             PoseStamped world_from_body at every frame stamp, of GNSS/INS
//                               quality (ReferenceOptions): the vehicle's own trajectory estimate
//   /ground_truth/pose          PoseStamped world_from_body at every frame stamp, exact
//   /ground_truth/associations  FeatureAssociations: the landmark of every keypoint (-1 clutter)
//
// Output folder: sortie_NN_<date>T<hh-mm>.mcap per traversal (chronological), world.json (route,
// walls, slots, counts), landmarks.csv (id, kind, x, y, z) and, written last, manifest.json. A
// folder without manifest.json is incomplete: an old manifest is removed before anything else is
// written, and every file is written under a temporary name and renamed when complete.
//
// Deterministic: the same scenario and seed give the same bytes (own PRNG and distributions;
// libm's exp/log/sin/cos are the only platform functions on the path).
#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "perennial/geometry/camera_rig.h"
#include "perennial/io/mcap.h"
#include "perennial/msg/messages.h"
#include "perennial/sim/appearance.h"
#include "perennial/sim/scenario.h"
#include "perennial/sim/world.h"

namespace perennial::sim {

struct SimulateOptions {
  bool show_progress = true;
  io::McapCompression compression = io::McapCompression::kZstd;
  // fsync each file before its rename (off for tests and benchmarks of generation speed).
  bool sync_files = true;
  bool Check(std::string* why) const;
};

struct SortieSummary {
  std::string file;  // relative to the output folder
  std::string date;
  std::string time;
  std::int64_t start_ns = 0;
  std::int64_t end_ns = 0;
  Condition condition;
  double length_m = 0.0;
  std::uint64_t frame_count = 0;
  std::uint64_t keypoints = 0;
  std::uint64_t landmark_keypoints = 0;   // keypoints of a landmark (not clutter)
  std::uint64_t observed_landmarks = 0;   // distinct landmarks with at least one keypoint
  std::uint64_t parked_cars = 0;
  std::uint64_t bytes = 0;
};

struct SimulationSummary {
  std::string scenario;
  std::uint64_t seed = 0;
  double route_length_m = 0.0;
  std::uint64_t landmark_count = 0;
  std::array<std::uint64_t, kNumLandmarkKinds> landmarks_by_kind{};
  std::uint64_t observed_landmarks = 0;  // distinct landmarks observed by any sortie
  std::vector<SortieSummary> sorties;
  std::uint64_t bytes = 0;  // of every file written
};

// The paper's rig: four equidistant fish-eye cameras looking front, left, rear and right
// (camera frame: z optical axis, x right, y down; body frame: x forward, y left, z up, origin on
// the ground at the vehicle centre).
geometry::CameraRig MakeRig(const CameraOptions& options);
msg::RigDescription MakeRigDescription(const Scenario& scenario, std::int64_t stamp_ns);
// The rig the simulator projects through: MakeRig's with each camera's mounting off by the
// calibration error (CameraOptions), drawn from (seed, vehicle id, camera). The recordings carry
// MakeRig's, as a vehicle carries its calibration, not the truth.
geometry::CameraRig TrueRig(const Scenario& scenario, std::uint64_t seed);

// Generates every traversal of `scenario` into `out_dir` (created if needed). Throws InputError
// for bad options, Error when a file cannot be written (then no manifest.json exists).
SimulationSummary Simulate(const Scenario& scenario, std::uint64_t seed,
                           const std::filesystem::path& out_dir, const SimulateOptions& options = {});

}  // namespace perennial::sim
