// KITTI odometry layout → recording. The body frame is the frame of camera 0 (as KITTI's poses).
#include <algorithm>
#include <cstdio>
#include <fstream>

#include "dataset_common.h"
#include "perennial/common/error.h"
#include "perennial/common/progress.h"
#include "perennial/datasets/dataset.h"
#include "perennial/eval/trajectory.h"
#include "perennial/io/recording.h"

namespace perennial::datasets {
namespace {

namespace fs = std::filesystem;
using internal::ParseDouble;
using internal::ReadRows;
using internal::RequireFile;

// Rectified projection matrices P0..P3 (3x4, row-major) by name.
std::map<std::string, Eigen::Matrix<double, 3, 4, Eigen::RowMajor>> LoadCalib(const fs::path& path) {
  RequireFile(path, "KITTI calibration");
  std::map<std::string, Eigen::Matrix<double, 3, 4, Eigen::RowMajor>> out;
  for (const auto& row : ReadRows(path, " \t")) {
    if (row.fields.empty()) continue;
    std::string key = row.fields[0];
    if (key.empty() || key.back() != ':') {
      throw InputError(path.string() + ":" + std::to_string(row.line) + ": expected 'NAME: values'");
    }
    key.pop_back();
    if (key.size() != 2 || key[0] != 'P') continue;  // Tr (velodyne) and others are not used here
    if (row.fields.size() != 13) {
      throw InputError(path.string() + ":" + std::to_string(row.line) + ": " + key +
                       " has " + std::to_string(row.fields.size() - 1) + " values, expected 12");
    }
    Eigen::Matrix<double, 3, 4, Eigen::RowMajor> p;
    for (int i = 0; i < 12; ++i) {
      p.data()[i] = ParseDouble(row.fields[static_cast<size_t>(i + 1)], path, row.line);
    }
    out[key] = p;
  }
  return out;
}

msg::CameraDescription CameraFromProjection(const std::string& name,
                                            const Eigen::Matrix<double, 3, 4, Eigen::RowMajor>& p,
                                            const Eigen::Matrix<double, 3, 4, Eigen::RowMajor>& p0,
                                            const msg::Image& first_image, double rate_hz,
                                            const fs::path& calib) {
  // Rectified cameras share P0's intrinsics and orientation; P = K [I | t] with t = K^-1 P(:,3),
  // so camera_from_camera0 = translation t and body_from_camera = -t.
  if ((p.leftCols<3>() - p0.leftCols<3>()).cwiseAbs().maxCoeff() > 1e-9 * p0.leftCols<3>().norm()) {
    throw InputError(calib.string() + ": " + name + " is not rectified with P0 (different intrinsics)");
  }
  const Eigen::Matrix3d k = p.leftCols<3>();
  const Eigen::Vector3d t = k.inverse() * p.col(3);
  msg::CameraDescription camera;
  camera.name = name;
  camera.model = msg::CameraModel::kPinhole;
  camera.width = first_image.width;
  camera.height = first_image.height;
  camera.intrinsics = {k(0, 0), k(1, 1), k(0, 2), k(1, 2)};
  camera.body_from_camera.position = -t;
  camera.rate_hz = rate_hz;
  try {
    msg::Validate(camera);
  } catch (const Error& e) {
    throw InputError(calib.string() + ": " + e.what());
  }
  return camera;
}

fs::path FramePath(const fs::path& dir, const std::string& camera, size_t index) {
  char name[32];
  std::snprintf(name, sizeof(name), "%06zu.png", index);
  return dir / camera / name;
}

DatasetImportSummary ImportKittiImpl(const fs::path& dir, const fs::path& out,
                                     const DatasetImportOptions& options) {
  if (!fs::is_directory(dir / "image_0")) {
    throw InputError("KITTI dataset " + dir.string() + " has no image_0/ folder (odometry layout expected)");
  }
  const auto calib = LoadCalib(dir / "calib.txt");
  const fs::path times_path = dir / "times.txt";
  RequireFile(times_path, "KITTI frame times");
  std::vector<int64_t> stamps;
  {
    std::ifstream in(times_path);
    stamps = eval::ReadTimes(in, times_path.string());
  }
  if (stamps.empty()) throw InputError(times_path.string() + " lists no frames");
  std::vector<std::string> cameras = {"image_0"};
  if (fs::is_directory(dir / "image_1")) cameras.push_back("image_1");
  for (size_t c = 0; c < cameras.size(); ++c) {
    if (!calib.count("P" + std::to_string(c))) {
      throw InputError((dir / "calib.txt").string() + " has no P" + std::to_string(c) + " for " + cameras[c]);
    }
  }
  eval::Trajectory ground_truth;
  if (fs::exists(dir / "poses.txt")) ground_truth = eval::ReadKittiTrajectory(dir / "poses.txt", times_path);
  // The median frame interval gives the rate (KITTI's times jitter slightly).
  double rate_hz = 10.0;
  if (stamps.size() > 1) {
    std::vector<int64_t> dt;
    for (size_t i = 1; i < stamps.size(); ++i) {
      int64_t interval = 0;
      if (__builtin_sub_overflow(stamps[i], stamps[i - 1], &interval)) {
        throw InputError(times_path.string() + ": frames " + std::to_string(i - 1) + " and " + std::to_string(i) +
                         " are further apart than nanosecond stamps can count");
      }
      dt.push_back(interval);
    }
    std::nth_element(dt.begin(), dt.begin() + static_cast<std::ptrdiff_t>(dt.size() / 2), dt.end());
    rate_hz = 1e9 / static_cast<double>(dt[dt.size() / 2]);
  }

  msg::RigDescription rig;
  rig.vehicle_id = options.vehicle_id;
  rig.rig_name = "kitti";
  rig.header.stamp_ns = stamps.front();
  rig.header.frame_id = "body";
  const msg::Image first = internal::LoadImage(FramePath(dir, "image_0", 0));
  for (size_t c = 0; c < cameras.size(); ++c) {
    rig.cameras.push_back(CameraFromProjection(cameras[c], calib.at("P" + std::to_string(c)),
                                               calib.at("P0"), first, rate_hz, dir / "calib.txt"));
  }

  io::McapWriterOptions mcap;
  mcap.compression = options.compression;
  io::RecordingWriter writer = io::RecordingWriter::Open(out, mcap);
  writer.Write(io::topics::kRig, rig, "state");
  DatasetImportSummary summary;
  summary.dataset = "kitti";
  summary.cameras = cameras;
  summary.start_ns = stamps.front();
  summary.end_ns = stamps.back();
  Progress progress("import kitti " + dir.filename().string(), stamps.size(), options.show_progress);
  for (size_t i = 0; i < stamps.size(); ++i) {
    if (!ground_truth.empty()) {
      msg::PoseStamped pose;
      pose.header.stamp_ns = stamps[i];
      pose.header.frame_id = "world";
      pose.child_frame_id = "body";
      pose.pose.position = ground_truth.poses[i].world_from_body.translation;
      pose.pose.orientation = ground_truth.poses[i].world_from_body.rotation;
      writer.Write(io::topics::kGroundTruthPose, pose);
    }
    for (size_t c = 0; c < cameras.size(); ++c) {
      const fs::path file = FramePath(dir, cameras[c], i);
      msg::Image image = internal::LoadImage(file);
      if (image.width != first.width || image.height != first.height) {
        throw InputError("image " + file.string() + " is " + std::to_string(image.width) + "x" +
                         std::to_string(image.height) + ", the sequence is " +
                         std::to_string(first.width) + "x" + std::to_string(first.height));
      }
      image.header.stamp_ns = stamps[i];
      image.header.frame_id = cameras[c];
      image.camera = cameras[c];
      image.vehicle_id = options.vehicle_id;
      writer.Write(io::topics::CameraImage(cameras[c]), image);
      ++summary.images;
    }
    progress.Advance();
  }
  writer.Close();
  progress.Finish();
  summary.ground_truth = ground_truth.size();
  return summary;
}

}  // namespace

DatasetImportSummary ImportKitti(const fs::path& dir, const fs::path& out,
                                 const DatasetImportOptions& options) {
  try {
    return ImportKittiImpl(dir, out, options);
  } catch (...) {
    internal::RemovePartialRecording(out);
    throw;
  }
}

}  // namespace perennial::datasets
