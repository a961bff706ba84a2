#pragma once
// Trajectories and their text formats, as read and written by common evaluation tools (evo, the
// TUM RGB-D and KITTI benchmark scripts):
//
//   TUM:   one pose per line, `t tx ty tz qx qy qz qw` (t in seconds, world_from_body with a
//          Hamilton quaternion, scalar last); lines starting with '#' are comments.
//   KITTI: one pose per line, the 12 entries of the 3x4 matrix [R | t] of world_from_body,
//          row-major; no time: the frame index stands for it, unless a separate times file (one
//          time in seconds per line, as KITTI's times.txt) is given.
//
// Reading throws InputError for a malformed line, naming the file, the line number and what is
// wrong; NotFoundError when a file cannot be opened.
#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <iosfwd>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "perennial/geometry/rigid3d.h"

namespace perennial::eval {

struct StampedPose {
  int64_t stamp_ns = 0;
  geometry::Rigid3d world_from_body;
};

struct Trajectory {
  // Sorted by strictly increasing stamp_ns.
  std::vector<StampedPose> poses;
  // False when the source had no time (KITTI without a times file): stamp_ns is then the frame
  // index times one second, and trajectories are associated by index instead of time.
  bool has_stamps = true;

  size_t size() const { return poses.size(); }
  bool empty() const { return poses.empty(); }
  std::vector<Eigen::Vector3d> Positions() const;
};

enum class TrajectoryFormat { kTum, kKitti };

std::string_view TrajectoryFormatName(TrajectoryFormat format);  // "tum", "kitti"
std::optional<TrajectoryFormat> TrajectoryFormatFromName(std::string_view name);

struct TrajectoryReadOptions {
  // A TUM quaternion's norm may differ from 1 by this much; it is then normalized. Quaternions
  // written with 4 decimals or more are within 4 * 5e-5 = 2e-4 of unit norm, so 1e-3 accepts any
  // rounding yet rejects a wrong field order or a non-quaternion.
  double quaternion_norm_tolerance = 1e-3;
  // Largest deviation from 1 of a singular value of a KITTI rotation block (see
  // geometry::Rigid3d::FromMatrix3x4); the block is then re-orthonormalized.
  double rotation_tolerance = geometry::Rigid3d::kDefaultOrthonormalityTolerance;

  bool Check(std::string* why) const;
};

// `source_name` names the stream in error messages (the file path for the file overloads).
Trajectory ReadTumTrajectory(std::istream& in, const std::string& source_name,
                             const TrajectoryReadOptions& options = {});
Trajectory ReadTumTrajectory(const std::filesystem::path& path,
                             const TrajectoryReadOptions& options = {});

// Without `times`, has_stamps is false and pose i gets stamp_ns = i * 1e9. With `times`, it must
// hold one strictly increasing time per pose.
Trajectory ReadKittiTrajectory(std::istream& in, const std::string& source_name,
                               const TrajectoryReadOptions& options = {});
Trajectory ReadKittiTrajectory(const std::filesystem::path& path,
                               const std::optional<std::filesystem::path>& times = std::nullopt,
                               const TrajectoryReadOptions& options = {});
// Times in seconds, one per line ('#' comments allowed), strictly increasing, in nanoseconds.
std::vector<int64_t> ReadTimes(std::istream& in, const std::string& source_name);

// The format of a trajectory file from the number of fields of its first non-comment line:
// 8 is TUM, 12 is KITTI. Throws InputError for anything else or a file without data.
TrajectoryFormat DetectTrajectoryFormat(const std::filesystem::path& path);

// Reads `path` in `format`, detected when absent. `kitti_times` applies to KITTI only.
Trajectory ReadTrajectory(const std::filesystem::path& path,
                          std::optional<TrajectoryFormat> format = std::nullopt,
                          const std::optional<std::filesystem::path>& kitti_times = std::nullopt,
                          const TrajectoryReadOptions& options = {});

// Writers use the shortest decimal form that reads back to the same double, and the exact
// nanosecond time (TUM). Throw NotFoundError when the file cannot be written.
void WriteTumTrajectory(std::ostream& out, const Trajectory& trajectory);
void WriteTumTrajectory(const std::filesystem::path& path, const Trajectory& trajectory);
void WriteKittiTrajectory(std::ostream& out, const Trajectory& trajectory);
void WriteKittiTrajectory(const std::filesystem::path& path, const Trajectory& trajectory);

// Seconds as text (e.g. "1403715273.26214") to exact integer nanoseconds, rounding to the
// nearest nanosecond; nullopt when `text` is not a finite number or does not fit in int64_t ns.
std::optional<int64_t> ParseSecondsToNs(std::string_view text);
// Nanoseconds as seconds with 9 decimals, exactly ("-0.000000001" for -1).
std::string FormatNsAsSeconds(int64_t stamp_ns);

}  // namespace perennial::eval
