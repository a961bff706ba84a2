#pragma once
// Image pairs from the shared real data with their true relative pose, and the epipolar residual
// of a match: what the feature tests and the detector/descriptor measurement share
// (bench/features includes this folder).
#include <yaml-cpp/yaml.h>

#include <Eigen/Core>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "perennial/common/error.h"
#include "perennial/eval/trajectory.h"
#include "perennial/features/extractor.h"
#include "perennial/features/matching.h"
#include "perennial/geometry/camera.h"
#include "perennial/geometry/rigid3d.h"

namespace perennial::features::testing {

struct ImagePair {
  std::string name;
  msg::Image a;
  msg::Image b;
  geometry::Camera camera_a;
  geometry::Camera camera_b;
  geometry::Rigid3d a_from_b;
};

// Camera 0 of KITTI from calib.txt (P0 = K [I | 0]).
inline geometry::Camera KittiCamera(const std::filesystem::path& dir, int width, int height) {
  std::ifstream in(dir / "calib.txt");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("P0:", 0) != 0) continue;
    std::istringstream row(line.substr(3));
    double p[12];
    for (double& v : p) row >> v;
    if (!row) break;
    return geometry::Camera::Pinhole(width, height, p[0], p[5], p[2], p[6]);
  }
  throw InputError((dir / "calib.txt").string() + " has no P0 line");
}

// Frames i and j of KITTI 07 image_0 with the relative pose from poses.txt.
inline ImagePair KittiPair(const std::filesystem::path& dir, int i, int j) {
  auto frame = [&](int k) {
    char name[16];
    std::snprintf(name, sizeof(name), "%06d.png", k);
    return ReadImageFile(dir / "image_0" / name);
  };
  ImagePair pair{"kitti07 " + std::to_string(i) + "-" + std::to_string(j), frame(i), frame(j),
                 geometry::Camera::Pinhole(1, 1, 1, 1, 0, 0),
                 geometry::Camera::Pinhole(1, 1, 1, 1, 0, 0), {}};
  pair.camera_a = KittiCamera(dir, static_cast<int>(pair.a.width), static_cast<int>(pair.a.height));
  pair.camera_b = pair.camera_a;
  const eval::Trajectory poses = eval::ReadKittiTrajectory(dir / "poses.txt");
  Check(static_cast<size_t>(std::max(i, j)) < poses.size(), "KITTI poses.txt is too short");
  pair.a_from_b = poses.poses[i].world_from_body.Inverse() * poses.poses[j].world_from_body;
  return pair;
}

struct EurocCamera {
  geometry::Camera camera;
  geometry::Rigid3d body_from_camera;
  std::vector<std::string> files;
};

inline EurocCamera ReadEurocCamera(const std::filesystem::path& cam_dir) {
  // ASL files start with OpenCV's "%YAML:1.0" directive, which yaml-cpp rejects.
  std::ifstream in(cam_dir / "sensor.yaml");
  std::stringstream text;
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("%YAML", 0) != 0) text << line << "\n";
  }
  const YAML::Node yaml = YAML::Load(text.str());
  const auto k = yaml["intrinsics"].as<std::vector<double>>();
  const auto d = yaml["distortion_coefficients"].as<std::vector<double>>();
  const auto size = yaml["resolution"].as<std::vector<int>>();
  const auto t = yaml["T_BS"]["data"].as<std::vector<double>>();
  Eigen::Matrix4d m;
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) m(r, c) = t[4 * r + c];
  }
  EurocCamera camera{geometry::Camera::RadialTangential(size[0], size[1], k[0], k[1], k[2], k[3],
                                                        d[0], d[1], d[2], d[3]),
                     geometry::Rigid3d::FromMatrix4(m), {}};
  std::ifstream csv(cam_dir / "data.csv");
  while (std::getline(csv, line)) {
    if (line.empty() || line[0] == '#') continue;
    const auto comma = line.find(',');
    std::string file = line.substr(comma + 1);
    while (!file.empty() && (file.back() == '\r' || file.back() == ' ')) file.pop_back();
    camera.files.push_back((cam_dir / "data" / file).string());
  }
  return camera;
}

// The stereo pair `index` of EuRoC V1_01 (cam0, cam1) with the extrinsic calibration.
inline ImagePair EurocStereoPair(const std::filesystem::path& dir, int index) {
  const EurocCamera cam0 = ReadEurocCamera(dir / "mav0" / "cam0");
  const EurocCamera cam1 = ReadEurocCamera(dir / "mav0" / "cam1");
  Check(static_cast<size_t>(index) < std::min(cam0.files.size(), cam1.files.size()),
        "EuRoC pair index beyond the excerpt");
  return {"euroc stereo " + std::to_string(index),
          ReadImageFile(cam0.files[index]),
          ReadImageFile(cam1.files[index]),
          cam0.camera,
          cam1.camera,
          cam0.body_from_camera.Inverse() * cam1.body_from_camera};
}

// Distance in pixels (of camera a) of the match's ray in a from the epipolar plane spanned by the
// baseline and the ray in b; infinite when a pixel does not unproject.
inline double EpipolarErrorPx(const ImagePair& pair, const Eigen::Vector2d& pixel_a,
                              const Eigen::Vector2d& pixel_b) {
  const auto ray_a = pair.camera_a.Unproject(pixel_a);
  const auto ray_b = pair.camera_b.Unproject(pixel_b);
  if (!ray_a || !ray_b) return INFINITY;
  const Eigen::Vector3d normal =
      pair.a_from_b.translation.cross(pair.a_from_b.rotation * *ray_b).normalized();
  return std::asin(std::min(1.0, std::abs(normal.dot(*ray_a)))) * pair.camera_a.parameters().fx;
}

// Fraction of matches whose epipolar error is at most threshold_px.
inline double InlierRatio(const ImagePair& pair, const msg::CameraFeatures& a,
                          const msg::CameraFeatures& b, const std::vector<Match>& matches,
                          double threshold_px) {
  if (matches.empty()) return 0.0;
  size_t inliers = 0;
  for (const Match& m : matches) {
    inliers += EpipolarErrorPx(pair, {a.x[m.query], a.y[m.query]}, {b.x[m.train], b.y[m.train]}) <=
               threshold_px;
  }
  return static_cast<double>(inliers) / static_cast<double>(matches.size());
}

}  // namespace perennial::features::testing
