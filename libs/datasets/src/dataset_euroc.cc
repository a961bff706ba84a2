// EuRoC MAV / ASL dataset layout → recording.
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <fstream>
#include <sstream>
#include <system_error>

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
using internal::ParseInt64;
using internal::ReadRows;
using internal::RequireFile;

// ASL sensor.yaml files start with OpenCV's "%YAML:1.0" directive, which YAML 1.2 parsers reject.
YAML::Node LoadAslYaml(const fs::path& path) {
  RequireFile(path, "camera calibration");
  std::ifstream in(path);
  std::stringstream text;
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("%YAML", 0) == 0) continue;
    text << line << '\n';
  }
  try {
    return YAML::Load(text.str());
  } catch (const YAML::Exception& e) {
    throw InputError("camera calibration " + path.string() + " is not valid YAML: " + e.what());
  }
}

std::vector<double> Numbers(const YAML::Node& node, const fs::path& path, const std::string& key,
                            size_t expected) {
  if (!node || !node.IsSequence() || node.size() != expected) {
    throw InputError("camera calibration " + path.string() + ": '" + key + "' must be a list of " +
                     std::to_string(expected) + " numbers");
  }
  std::vector<double> out;
  for (const auto& v : node) {
    try {
      out.push_back(v.as<double>());
    } catch (const YAML::Exception&) {
      throw InputError("camera calibration " + path.string() + ": '" + key +
                       "' holds a value that is not a number");
    }
  }
  return out;
}

msg::CameraDescription LoadCameraFields(const fs::path& path, const YAML::Node& yaml, const fs::path& cam_dir) {
  if (!yaml.IsMap()) {
    throw InputError("camera calibration " + path.string() + " is not a YAML mapping");
  }
  msg::CameraDescription camera;
  camera.name = cam_dir.filename().string();
  const std::string model = yaml["camera_model"] ? yaml["camera_model"].as<std::string>() : "";
  const std::string distortion =
      yaml["distortion_model"] ? yaml["distortion_model"].as<std::string>() : "";
  if (model != "pinhole") {
    throw InputError("camera calibration " + path.string() + ": camera_model '" + model +
                     "' is not supported (expected pinhole)");
  }
  if (distortion == "radial-tangential" || distortion == "radtan") {
    camera.model = msg::CameraModel::kPinholeRadtan;
  } else if (distortion == "equidistant") {
    camera.model = msg::CameraModel::kEquidistant;
  } else {
    throw InputError("camera calibration " + path.string() + ": distortion_model '" + distortion +
                     "' is not supported (expected radial-tangential or equidistant)");
  }
  const auto resolution = Numbers(yaml["resolution"], path, "resolution", 2);
  for (const double v : resolution) {
    // Checked before the conversion, which is undefined for a value outside uint32_t.
    if (!(v >= 1.0 && v <= 65535.0) || v != std::floor(v)) {
      throw InputError("camera calibration " + path.string() + ": resolution " + std::to_string(v) +
                       " is not a whole number of pixels in [1, 65535]");
    }
  }
  camera.width = static_cast<uint32_t>(resolution[0]);
  camera.height = static_cast<uint32_t>(resolution[1]);
  camera.intrinsics = Numbers(yaml["intrinsics"], path, "intrinsics", 4);
  camera.distortion = Numbers(yaml["distortion_coefficients"], path, "distortion_coefficients", 4);
  camera.rate_hz = yaml["rate_hz"] ? yaml["rate_hz"].as<double>() : 0.0;
  const auto t = Numbers(yaml["T_BS"] ? yaml["T_BS"]["data"] : YAML::Node(), path, "T_BS.data", 16);
  Eigen::Matrix4d body_from_sensor;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) body_from_sensor(r, c) = t[static_cast<size_t>(4 * r + c)];
  try {
    const geometry::Rigid3d pose = geometry::Rigid3d::FromMatrix4(body_from_sensor);
    camera.body_from_camera.position = pose.translation;
    camera.body_from_camera.orientation = pose.rotation;
  } catch (const Error& e) {
    throw InputError("camera calibration " + path.string() + ": T_BS is not a rigid transform: " +
                     e.what());
  }
  try {
    msg::Validate(camera);
  } catch (const Error& e) {
    throw InputError("camera calibration " + path.string() + ": " + e.what());
  }
  return camera;
}

msg::CameraDescription LoadCamera(const fs::path& cam_dir) {
  const fs::path path = cam_dir / "sensor.yaml";
  const YAML::Node yaml = LoadAslYaml(path);
  try {
    return LoadCameraFields(path, yaml, cam_dir);
  } catch (const YAML::Exception& e) {
    // A field of the wrong shape: a scalar where a mapping belongs, a list where text does.
    throw InputError("camera calibration " + path.string() + ": " + e.what());
  }
}

struct ImageEntry {
  int64_t stamp_ns;
  size_t camera;
  fs::path file;
};

// Ground truth, world_from_body: the TUM file next to mav0/ if present, else the ASL estimate.
eval::Trajectory LoadGroundTruth(const fs::path& dir) {
  if (fs::exists(dir / "groundtruth_tum.txt")) {
    return eval::ReadTumTrajectory(dir / "groundtruth_tum.txt");
  }
  const fs::path asl = dir / "mav0" / "state_groundtruth_estimate0" / "data.csv";
  eval::Trajectory trajectory;
  if (!fs::exists(asl)) return trajectory;
  for (const auto& row : ReadRows(asl, ",")) {
    if (row.fields.size() < 8) {
      throw InputError(asl.string() + ":" + std::to_string(row.line) + ": expected at least 8 fields");
    }
    std::array<double, 7> v{};
    for (size_t i = 0; i < 7; ++i) v[i] = ParseDouble(row.fields[i + 1], asl, row.line);
    const Eigen::Quaterniond q(v[3], v[4], v[5], v[6]);
    if (std::abs(q.norm() - 1.0) > 1e-3) {
      throw InputError(asl.string() + ":" + std::to_string(row.line) + ": quaternion is not unit");
    }
    trajectory.poses.push_back({ParseInt64(row.fields[0], asl, row.line),
                          geometry::Rigid3d(q.normalized(), Eigen::Vector3d(v[0], v[1], v[2]))});
  }
  return trajectory;
}

DatasetImportSummary ImportEurocImpl(const fs::path& dir, const fs::path& out,
                                     const DatasetImportOptions& options) {
  const fs::path mav0 = dir / "mav0";
  if (!fs::is_directory(mav0)) {
    throw InputError("EuRoC dataset " + dir.string() + " has no mav0/ folder (ASL layout expected)");
  }
  std::vector<fs::path> cam_dirs;
  for (const auto& entry : fs::directory_iterator(mav0)) {
    const std::string name = entry.path().filename().string();
    if (entry.is_directory() && name.rfind("cam", 0) == 0) cam_dirs.push_back(entry.path());
  }
  std::sort(cam_dirs.begin(), cam_dirs.end());
  if (cam_dirs.empty()) throw InputError("EuRoC dataset " + mav0.string() + " has no cam*/ folder");

  msg::RigDescription rig;
  rig.vehicle_id = options.vehicle_id;
  rig.rig_name = "euroc";
  std::vector<ImageEntry> images;
  std::vector<uint64_t> missing(cam_dirs.size(), 0);
  for (size_t c = 0; c < cam_dirs.size(); ++c) {
    rig.cameras.push_back(LoadCamera(cam_dirs[c]));
    const fs::path csv = cam_dirs[c] / "data.csv";
    RequireFile(csv, "image list of " + rig.cameras.back().name);
    for (const auto& row : ReadRows(csv, ",")) {
      if (row.fields.size() != 2) {
        throw InputError(csv.string() + ":" + std::to_string(row.line) +
                         ": expected 2 fields (timestamp, filename), found " +
                         std::to_string(row.fields.size()));
      }
      fs::path file = cam_dirs[c] / "data" / row.fields[1];
      // Excerpts of ASL recordings often keep data.csv whole but fewer images: an image listed and
      // absent is skipped and counted; an image present that does not decode is an error. A name
      // that cannot be looked up (too long, ...) is an error of the list.
      std::error_code lookup;
      const bool exists = fs::exists(file, lookup);
      if (lookup) {
        throw InputError(csv.string() + ":" + std::to_string(row.line) + ": image " + file.string() +
                         " cannot be looked up: " + lookup.message());
      }
      if (!exists) {
        ++missing[c];
        continue;
      }
      images.push_back({ParseInt64(row.fields[0], csv, row.line), c, std::move(file)});
    }
  }
  std::vector<msg::Imu> imu;
  if (const fs::path csv = mav0 / "imu0" / "data.csv"; fs::exists(csv)) {
    for (const auto& row : ReadRows(csv, ",")) {
      if (row.fields.size() != 7) {
        throw InputError(csv.string() + ":" + std::to_string(row.line) + ": expected 7 fields, found " +
                         std::to_string(row.fields.size()));
      }
      msg::Imu m;
      m.header.stamp_ns = ParseInt64(row.fields[0], csv, row.line);
      m.header.frame_id = "imu0";
      m.vehicle_id = options.vehicle_id;
      for (int i = 0; i < 3; ++i) {
        m.angular_velocity[i] = ParseDouble(row.fields[static_cast<size_t>(1 + i)], csv, row.line);
        m.linear_acceleration[i] = ParseDouble(row.fields[static_cast<size_t>(4 + i)], csv, row.line);
      }
      imu.push_back(m);
    }
  }
  const eval::Trajectory ground_truth = LoadGroundTruth(dir);
  if (images.empty()) throw InputError("EuRoC dataset " + dir.string() + " lists no images");

  // Interleave all streams by time so that a streaming reader or a replayer sees them in order.
  std::stable_sort(images.begin(), images.end(),
                   [](const ImageEntry& a, const ImageEntry& b) { return a.stamp_ns < b.stamp_ns; });
  DatasetImportSummary summary;
  summary.dataset = "euroc";
  for (const auto& c : rig.cameras) summary.cameras.push_back(c.name);
  summary.start_ns = images.front().stamp_ns;
  summary.end_ns = images.back().stamp_ns;
  rig.header.stamp_ns = summary.start_ns;
  rig.header.frame_id = "body";

  io::McapWriterOptions mcap;
  mcap.compression = options.compression;
  io::RecordingWriter writer = io::RecordingWriter::Open(out, mcap);
  writer.Write(io::topics::kRig, rig, "state");
  Progress progress("import euroc " + dir.filename().string(), images.size(), options.show_progress);
  size_t next_imu = 0;
  size_t next_gt = 0;
  const auto flush_until = [&](int64_t stamp_ns) {
    for (; next_imu < imu.size() && imu[next_imu].header.stamp_ns <= stamp_ns; ++next_imu) {
      writer.Write(io::topics::kImu, imu[next_imu]);
    }
    for (; next_gt < ground_truth.size() && ground_truth.poses[next_gt].stamp_ns <= stamp_ns; ++next_gt) {
      msg::PoseStamped pose;
      pose.header.stamp_ns = ground_truth.poses[next_gt].stamp_ns;
      pose.header.frame_id = "world";
      pose.child_frame_id = "body";
      pose.pose.position = ground_truth.poses[next_gt].world_from_body.translation;
      pose.pose.orientation = ground_truth.poses[next_gt].world_from_body.rotation;
      writer.Write(io::topics::kGroundTruthPose, pose);
    }
  };
  for (const ImageEntry& entry : images) {
    flush_until(entry.stamp_ns);
    msg::Image image = internal::LoadImage(entry.file);
    const auto& camera = rig.cameras[entry.camera];
    if (image.width != camera.width || image.height != camera.height) {
      throw InputError("image " + entry.file.string() + " is " + std::to_string(image.width) + "x" +
                       std::to_string(image.height) + " but its calibration says " +
                       std::to_string(camera.width) + "x" + std::to_string(camera.height));
    }
    image.header.stamp_ns = entry.stamp_ns;
    image.header.frame_id = camera.name;
    image.camera = camera.name;
    image.vehicle_id = options.vehicle_id;
    writer.Write(io::topics::CameraImage(camera.name), image);
    progress.Advance();
  }
  flush_until(std::numeric_limits<int64_t>::max());
  writer.Close();
  progress.Finish();
  summary.images = images.size();
  for (size_t c = 0; c < cam_dirs.size(); ++c) {
    if (missing[c] > 0) {
      summary.warnings.push_back(rig.cameras[c].name + ": " + std::to_string(missing[c]) +
                                 " images listed in data.csv are absent and were skipped");
    }
    summary.missing_images += missing[c];
  }
  summary.imu = imu.size();
  summary.ground_truth = ground_truth.size();
  return summary;
}

}  // namespace

DatasetImportSummary ImportEuroc(const fs::path& dir, const fs::path& out,
                                 const DatasetImportOptions& options) {
  try {
    return ImportEurocImpl(dir, out, options);
  } catch (...) {
    internal::RemovePartialRecording(out);
    throw;
  }
}

}  // namespace perennial::datasets
