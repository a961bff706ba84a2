#pragma once
// Importers of public datasets into Perennial recordings (see recording.h for the topics):
//   EuRoC / ASL layout: mav0/<cam>/{sensor.yaml,data.csv,data/*.png}, mav0/imu0/data.csv, and ground
//     truth from DIR/groundtruth_tum.txt (TUM) or mav0/state_groundtruth_estimate0/data.csv (ASL);
//   KITTI odometry layout: image_0/ (and image_1/), calib.txt (P0..P3), times.txt, poses.txt.
// Every camera's images go to topics::CameraImage(name) as decoded mono8, the calibration to the
// latched topics::kRig, ground truth (when present) to topics::kGroundTruthPose as
// world_from_body. Bad input (missing calibration, an image that does not decode, a malformed
// line) throws InputError naming the file (and line), and no output file is left behind.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "perennial/io/mcap.h"

namespace perennial::datasets {

struct DatasetImportOptions {
  io::McapCompression compression = io::McapCompression::kZstd;
  std::string vehicle_id = "dataset";
  bool show_progress = true;
};

struct DatasetImportSummary {
  std::string dataset;  // "euroc" | "kitti"
  std::vector<std::string> cameras;
  uint64_t images = 0;
  uint64_t missing_images = 0;  // listed in the dataset's index but absent (skipped)
  uint64_t imu = 0;
  uint64_t ground_truth = 0;
  int64_t start_ns = 0;
  int64_t end_ns = 0;
  std::vector<std::string> warnings;  // what was skipped, for the user to see
};

DatasetImportSummary ImportEuroc(const std::filesystem::path& dir, const std::filesystem::path& out,
                                 const DatasetImportOptions& options = {});
DatasetImportSummary ImportKitti(const std::filesystem::path& dir, const std::filesystem::path& out,
                                 const DatasetImportOptions& options = {});

}  // namespace perennial::datasets
