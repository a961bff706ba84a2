#pragma once
// A sortie as the offline algorithms read it: the rig, the frames of a slice (each with its
// FeatureFrame when the recording carries /features, or with its camera images, grouped by stamp,
// when it carries only images), the ground truth, reference trajectory and GNSS fixes when there
// are some, and the wheel odometry.
// `perennial localize`, `map build` and the map update all read recordings through this.
//
// Images are held in memory for the selected frames only; features::ExtractSortieFeatures turns
// them into FeatureFrames and drops them.
#include <cstdint>
#include <filesystem>
#include <optional>
#include <vector>

#include "perennial/eval/trajectory.h"
#include "perennial/geometry/camera_rig.h"
#include "perennial/io/frame_slice.h"
#include "perennial/msg/messages.h"

namespace perennial::io {

struct SortieFrame {
  size_t index = 0;  // position among all frames of the recording
  int64_t stamp_ns = 0;
  // Valid when Sortie::has_features or after feature extraction; camera_index indexes the rig.
  msg::FeatureFrame features;
  // Otherwise the images of this instant, one per camera that had one, with their rig indices.
  std::vector<msg::Image> images;
  std::vector<uint32_t> image_cameras;
};

// A GNSS position fix (/gnss/fix), in the map frame.
struct GnssFix {
  int64_t stamp_ns = 0;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
};

struct Sortie {
  std::filesystem::path path;
  msg::RigDescription rig_message;
  geometry::CameraRig rig;
  std::vector<SortieFrame> frames;  // the slice's frames, in time order
  size_t frame_count = 0;           // all frames of the recording
  bool has_features = false;        // frames came from /features (else from images)
  eval::Trajectory ground_truth;    // /ground_truth/pose (world = map frame), possibly empty
  // /reference/pose: the vehicle's own trajectory estimate (GNSS/INS), possibly empty.
  eval::Trajectory reference;
  std::vector<GnssFix> gnss;        // /gnss/fix, in time order, possibly empty
  std::vector<msg::WheelOdometry> odometry;

  // The ground-truth body pose at `stamp_ns`: exact at a sample, interpolated between the two
  // samples around it, nullopt outside the ground truth's span (or without ground truth).
  std::optional<geometry::Rigid3d> GroundTruthAt(int64_t stamp_ns) const;
  // The pose by which a sortie is placed where nothing ties it to the map: the reference
  // trajectory's when the recording has one, else the ground truth's (a dataset's ground truth is
  // itself a GNSS/INS or motion-capture reference), interpolated like GroundTruthAt.
  std::optional<geometry::Rigid3d> ReferenceAt(int64_t stamp_ns) const;
};

struct SortieReadOptions {
  // Read the camera images when the recording has no /features (they are needed for extraction);
  // false skips them (a sortie without features then has no frames).
  bool read_images = true;
};

// Reads `path`. Frames are the /features messages when there are any, else the instants at which
// the rig's cameras have images on /camera/<name>/image (images with equal stamps form one frame).
// Throws InputError naming the file when it has no rig description, neither features nor images
// of the rig's cameras, an image of a camera the rig does not hold, or when the slice selects no
// frame; NotFoundError when the file does not exist; the reader's errors for a corrupt file.
// A damaged or truncated recording (McapReader::status().damaged: a logger that died, a copy cut
// short) is an InputError naming the file, the damage and its byte offset, as is a chunk that
// fails its CRC when read: a sortie is never taken in part.
Sortie ReadSortie(const std::filesystem::path& path, const FrameSlice& slice,
                  const SortieReadOptions& options = {});

}  // namespace perennial::io
