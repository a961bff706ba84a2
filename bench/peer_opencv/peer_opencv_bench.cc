// The peer baseline of issue 4: the stock OpenCV pipeline a user would write first, run on the
// shared real data with ground-truth poses for the map. Nothing here uses Perennial's own
// features, map or solver; the project is used only to find the data and read trajectories.
//
//   Mapping:       ORB (2000) on every map frame; each consecutive pair of map frames matched by
//                  brute-force Hamming, k = 2 and Lowe's ratio test; cv::triangulatePoints with
//                  the true projection matrices (on undistorted normalized points); a point is
//                  kept when it lies in front of both cameras and reprojects within a few pixels
//                  in both. Its descriptor is that of its keypoint in the first frame of the
//                  pair. No tracks across more than two frames, so a scene point seen in several
//                  pairs appears several times.
//   Localization:  ORB (2000) on the query frame, brute-force k = 2 + ratio test against every
//                  map point, cv::solvePnPRansac (1000 iterations, 3 px), then
//                  cv::solvePnPRefineLM on its inliers; a frame counts as localized when
//                  solvePnPRansac succeeds with at least `min_inliers` inliers.
//
// Protocols (LoadKitti, LoadEuroc; each prints its definition): KITTI 07 maps the even frames and localizes the odd ones;
// EuRoC V1_01 (cam0 only) maps the first half of the frames and localizes the second half.
//
// Prints one JSON document on stdout (per protocol: frames mapped, map points, frames localized,
// the RMS / median / max true error of the camera position, the rotation error, and the mean and
// median wall and CPU seconds per localized frame); progress goes to stderr.
//
//   bench_peer_opencv [--protocol all|kitti07|euroc_v101] [--threads N] [--per-frame]
//                     [--ratio 0.8] [--map-reprojection-px 3] [--pnp-reprojection-px 3]
//                     [--pnp-method iterative|epnp] [--min-inliers 15] [--max-map-depth-m 0]
#include <time.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <numbers>
#include <numeric>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "perennial/common/data_dir.h"
#include "perennial/common/error.h"
#include "perennial/common/progress.h"
#include "perennial/eval/trajectory.h"
#include "perennial/geometry/rigid3d.h"

namespace fs = std::filesystem;
using nlohmann::json;
using perennial::InputError;
using perennial::NotFoundError;
using perennial::geometry::Rigid3d;

namespace {

// ---- settings -----------------------------------------------------------------------------------

struct PeerOptions {
  int orb_features = 2000;
  double ratio = 0.8;
  // ORB keypoints of the coarser pyramid levels (scale up to 1.2^7 = 3.6) are localized to a
  // pixel or more, so "a few pixels" keeps them; 3 px is the middle of the 2-4 px range.
  double map_reprojection_px = 3.0;
  // Largest depth of a map point in the first camera of its pair; 0 keeps every depth (stock).
  // Not part of the stock pipeline: an opt-in to show what its failures on KITTI come from (see
  // README.md): forward motion triangulates points near the epipole at kilometres.
  double max_map_depth_m = 0.0;
  double pnp_reprojection_px = 3.0;
  // solvePnPRansac's flags. OpenCV solves the minimal sets by EPnP either way; the final pose on
  // all inliers is Levenberg-Marquardt from the best model (ITERATIVE, OpenCV's default) or EPnP.
  int pnp_method = cv::SOLVEPNP_ITERATIVE;
  int pnp_iterations = 1000;
  double pnp_confidence = 0.99;
  int min_inliers = 15;

  bool Check(std::string* why) const {
    if (orb_features < 1) return *why = "orb_features must be at least 1", false;
    if (!(ratio > 0.0 && ratio <= 1.0)) return *why = "ratio must be in (0, 1]", false;
    if (!(map_reprojection_px > 0.0)) return *why = "map_reprojection_px must be > 0", false;
    if (!(max_map_depth_m >= 0.0)) return *why = "max_map_depth_m must be >= 0", false;
    if (!(pnp_reprojection_px > 0.0)) return *why = "pnp_reprojection_px must be > 0", false;
    if (pnp_method != cv::SOLVEPNP_EPNP && pnp_method != cv::SOLVEPNP_ITERATIVE) {
      return *why = "pnp_method must be SOLVEPNP_EPNP or SOLVEPNP_ITERATIVE", false;
    }
    if (pnp_iterations < 1) return *why = "pnp_iterations must be at least 1", false;
    if (!(pnp_confidence > 0.0 && pnp_confidence < 1.0)) {
      return *why = "pnp_confidence must be in (0, 1)", false;
    }
    // EPnP in RANSAC needs 5 points per minimal set (OpenCV), so fewer inliers mean nothing.
    if (min_inliers < 5) return *why = "min_inliers must be at least 5", false;
    return true;
  }
};

json OptionsJson(const PeerOptions& o) {
  return {{"orb_features", o.orb_features},
          {"matcher", "BFMatcher(NORM_HAMMING) knnMatch k=2"},
          {"ratio", o.ratio},
          {"map_reprojection_px", o.map_reprojection_px},
          {"max_map_depth_m", o.max_map_depth_m > 0.0 ? json(o.max_map_depth_m) : json("none")},
          {"pnp", std::string("solvePnPRansac(") +
                      (o.pnp_method == cv::SOLVEPNP_EPNP ? "SOLVEPNP_EPNP" : "SOLVEPNP_ITERATIVE") +
                      ") + solvePnPRefineLM on its inliers"},
          {"pnp_reprojection_px", o.pnp_reprojection_px},
          {"pnp_iterations", o.pnp_iterations},
          {"pnp_confidence", o.pnp_confidence},
          {"min_inliers", o.min_inliers}};
}

// ---- data ---------------------------------------------------------------------------------------

struct Camera {
  cv::Matx33d camera_matrix;
  cv::Mat distortion;  // empty: none (KITTI's rectified images)
};

struct Frame {
  int index = 0;  // in the sequence
  fs::path image;
  int64_t stamp_ns = 0;
  Rigid3d world_from_cam;  // ground truth
};

struct Protocol {
  std::string name;
  std::string definition;
  Camera camera;
  std::vector<Frame> map_frames;
  std::vector<Frame> query_frames;
};

fs::path RequireFile(const fs::path& path) {
  if (!fs::is_regular_file(path)) throw NotFoundError("missing file " + path.string());
  return path;
}

// KITTI's calib.txt: "P0: p00 p01 ... p23", the 3x4 projection of the left grey camera.
cv::Matx34d ReadKittiP0(const fs::path& calib) {
  std::ifstream in(RequireFile(calib));
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("P0:", 0) != 0) continue;
    std::istringstream fields(line.substr(3));
    cv::Matx34d p;
    for (int i = 0; i < 12; ++i) {
      if (!(fields >> p.val[i])) {
        throw InputError(calib.string() + ": P0 needs 12 numbers, entry " + std::to_string(i + 1) +
                         " is missing or not a number");
      }
    }
    return p;
  }
  throw InputError(calib.string() + ": no line starting with 'P0:'");
}

Protocol LoadKitti(const fs::path& dir) {
  const cv::Matx34d p0 = ReadKittiP0(dir / "calib.txt");
  // poses.txt is camera 0 in camera 0's frame, so P0 must be K [I | 0] for the poses to apply.
  if (p0(0, 3) != 0.0 || p0(1, 3) != 0.0 || p0(2, 3) != 0.0) {
    throw InputError((dir / "calib.txt").string() + ": P0 has a non-zero translation column");
  }
  Protocol protocol;
  protocol.name = "kitti07";
  protocol.camera.camera_matrix = p0.get_minor<3, 3>(0, 0);
  const perennial::eval::Trajectory truth = perennial::eval::ReadKittiTrajectory(
      RequireFile(dir / "poses.txt"), RequireFile(dir / "times.txt"));
  for (size_t i = 0; i < truth.size(); ++i) {
    char name[32];
    std::snprintf(name, sizeof(name), "%06zu.png", i);
    Frame frame{static_cast<int>(i), RequireFile(dir / "image_0" / name),
                truth.poses[i].stamp_ns, truth.poses[i].world_from_body};
    (i % 2 == 0 ? protocol.map_frames : protocol.query_frames).push_back(frame);
  }
  std::ostringstream definition;
  definition << "KITTI odometry 07, camera 0 (image_0), frames 0.." << truth.size() - 1
             << ": map from the even frames (" << protocol.map_frames.size()
             << ") with the ground-truth poses of poses.txt, localize the odd frames ("
             << protocol.query_frames.size()
             << "); error = distance between estimated and true camera centre";
  protocol.definition = definition.str();
  return protocol;
}

std::vector<double> ReadYamlNumbers(const fs::path& source, const cv::FileNode& node,
                                    const std::string& what, size_t count) {
  std::vector<double> values;
  if (node.isSeq()) {
    for (const cv::FileNode& item : node) values.push_back(static_cast<double>(item));
  }
  if (values.size() != count) {
    throw InputError(source.string() + ": '" + what + "' must be a list of " + std::to_string(count) +
                     " numbers");
  }
  return values;
}

// The ground truth at `stamp_ns`, interpolated between the neighbouring poses. The TUM file keeps 5
// decimals of a second, so its stamps may be up to 5 us off the image stamps they were taken at;
// an image that far beyond the first or last pose is extrapolated, anything farther is an error.
Rigid3d TruthAt(const perennial::eval::Trajectory& truth, int64_t stamp_ns, const fs::path& source) {
  constexpr int64_t kStampRoundingNs = 5'000;
  const auto& poses = truth.poses;
  if (poses.size() < 2 || stamp_ns < poses.front().stamp_ns - kStampRoundingNs ||
      stamp_ns > poses.back().stamp_ns + kStampRoundingNs) {
    throw InputError(source.string() + ": no ground truth around image stamp " +
                     std::to_string(stamp_ns) + " ns");
  }
  auto after = std::lower_bound(
      poses.begin(), poses.end(), stamp_ns,
      [](const perennial::eval::StampedPose& pose, int64_t stamp) { return pose.stamp_ns < stamp; });
  after = std::clamp(after, poses.begin() + 1, poses.end() - 1);
  const auto& a = *(after - 1);
  const auto& b = *after;
  const double t = static_cast<double>(stamp_ns - a.stamp_ns) /
                   static_cast<double>(b.stamp_ns - a.stamp_ns);
  return perennial::geometry::Interpolate(a.world_from_body, b.world_from_body, t);
}

Protocol LoadEuroc(const fs::path& dir) {
  const fs::path cam_dir = dir / "mav0" / "cam0";
  const fs::path sensor = RequireFile(cam_dir / "sensor.yaml");
  cv::FileStorage yaml(sensor.string(), cv::FileStorage::READ);
  if (!yaml.isOpened()) throw InputError(sensor.string() + ": not a readable YAML file");
  if (static_cast<std::string>(yaml["camera_model"]) != "pinhole" ||
      static_cast<std::string>(yaml["distortion_model"]) != "radial-tangential") {
    throw InputError(sensor.string() + ": expected camera_model pinhole and distortion_model "
                                       "radial-tangential");
  }
  const auto k = ReadYamlNumbers(sensor, yaml["intrinsics"], "intrinsics", 4);
  const auto d = ReadYamlNumbers(sensor, yaml["distortion_coefficients"], "distortion_coefficients", 4);
  const auto t_bs = ReadYamlNumbers(sensor, yaml["T_BS"]["data"], "T_BS.data", 16);
  Protocol protocol;
  protocol.name = "euroc_v101";
  protocol.camera.camera_matrix = cv::Matx33d(k[0], 0, k[2], 0, k[1], k[3], 0, 0, 1);
  protocol.camera.distortion = (cv::Mat_<double>(1, 4) << d[0], d[1], d[2], d[3]);
  const Rigid3d body_from_cam0 =
      Rigid3d::FromMatrix4(Eigen::Map<const Eigen::Matrix<double, 4, 4, Eigen::RowMajor>>(
          t_bs.data()));

  const fs::path truth_path = RequireFile(dir / "groundtruth_tum.txt");
  const perennial::eval::Trajectory truth = perennial::eval::ReadTumTrajectory(truth_path);

  // data.csv lists "stamp_ns,file"; only frames whose image is present belong to the excerpt.
  const fs::path index = RequireFile(cam_dir / "data.csv");
  std::ifstream in(index);
  std::vector<Frame> frames;
  std::string line;
  for (int line_number = 1; std::getline(in, line); ++line_number) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    const size_t comma = line.find(',');
    int64_t stamp_ns = 0;
    try {
      size_t used = 0;
      stamp_ns = std::stoll(line.substr(0, comma), &used);
      if (comma == std::string::npos || used != comma) throw std::invalid_argument(line);
    } catch (const std::exception&) {
      throw InputError(index.string() + ":" + std::to_string(line_number) +
                       ": expected 'stamp_ns,file.png'");
    }
    const fs::path image = cam_dir / "data" / line.substr(comma + 1);
    if (!fs::is_regular_file(image)) continue;
    frames.push_back({static_cast<int>(frames.size()), image, stamp_ns,
                      TruthAt(truth, stamp_ns, truth_path) * body_from_cam0});
  }
  if (frames.size() < 2) throw InputError(index.string() + ": fewer than 2 images present");
  const size_t half = frames.size() / 2;
  protocol.map_frames.assign(frames.begin(), frames.begin() + static_cast<long>(half));
  protocol.query_frames.assign(frames.begin() + static_cast<long>(half), frames.end());
  std::ostringstream definition;
  definition << "EuRoC V1_01_easy excerpt, cam0 only, the " << frames.size()
             << " frames whose images exist: map from frames [0, " << half
             << ") with the ground truth (groundtruth_tum.txt body poses interpolated at the image "
                "stamp, times T_BS of cam0), localize frames ["
             << half << ", " << frames.size()
             << "); error = distance between estimated and true camera centre";
  protocol.definition = definition.str();
  return protocol;
}

// ---- the stock pipeline -------------------------------------------------------------------------

double ProcessCpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);  // all threads: OpenCV parallelizes inside calls
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

double WallSeconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

cv::Mat ReadImage(const fs::path& path) {
  cv::Mat image = cv::imread(path.string(), cv::IMREAD_GRAYSCALE);
  if (image.empty()) throw InputError(path.string() + ": not a decodable image");
  return image;
}

struct Features {
  std::vector<cv::KeyPoint> keypoints;
  cv::Mat descriptors;
};

Features Extract(cv::ORB& orb, const cv::Mat& image) {
  Features features;
  orb.detectAndCompute(image, cv::noArray(), features.keypoints, features.descriptors);
  return features;
}

// Matches of `query` rows to `train` rows that pass Lowe's ratio test.
std::vector<cv::DMatch> RatioMatches(const cv::BFMatcher& matcher, const cv::Mat& query,
                                     const cv::Mat& train, double ratio) {
  std::vector<cv::DMatch> kept;
  if (query.empty() || train.rows < 2) return kept;
  std::vector<std::vector<cv::DMatch>> knn;
  matcher.knnMatch(query, train, knn, 2);
  for (const auto& pair : knn) {
    if (pair.size() == 2 && pair[0].distance < ratio * pair[1].distance) kept.push_back(pair[0]);
  }
  return kept;
}

cv::Matx34d CamFromWorld(const Rigid3d& world_from_cam) {
  const Eigen::Matrix<double, 3, 4> m = world_from_cam.Inverse().ToMatrix3x4();
  cv::Matx34d out;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 4; ++c) out(r, c) = m(r, c);
  }
  return out;
}

struct PeerMap {
  std::vector<cv::Point3f> points_in_world;
  cv::Mat descriptors;  // one row per point
  int pairs = 0;
  int pair_matches = 0;  // ratio-test matches over all pairs, before the triangulation checks
  double wall_s = 0.0;
  double cpu_s = 0.0;
};

// Triangulates the ratio-test matches of map frames a and b with their true projections and
// appends the points that pass the depth and reprojection checks.
void TriangulatePair(const Camera& camera, const Frame& frame_a, const Features& a,
                     const Frame& frame_b, const Features& b,
                     const std::vector<cv::DMatch>& matches, const PeerOptions& options,
                     PeerMap* map) {
  if (matches.empty()) return;
  std::vector<cv::Point2f> pixels_a, pixels_b;
  for (const cv::DMatch& m : matches) {
    pixels_a.push_back(a.keypoints[m.queryIdx].pt);
    pixels_b.push_back(b.keypoints[m.trainIdx].pt);
  }
  // Triangulating in normalized coordinates makes distortion (EuRoC) the undistortion's business.
  std::vector<cv::Point2f> normalized_a, normalized_b;
  cv::undistortPoints(pixels_a, normalized_a, camera.camera_matrix, camera.distortion);
  cv::undistortPoints(pixels_b, normalized_b, camera.camera_matrix, camera.distortion);
  const cv::Matx34d cam_a_from_world = CamFromWorld(frame_a.world_from_cam);
  const cv::Matx34d cam_b_from_world = CamFromWorld(frame_b.world_from_cam);
  cv::Mat homogeneous;
  cv::triangulatePoints(cam_a_from_world, cam_b_from_world, normalized_a, normalized_b,
                        homogeneous);
  homogeneous.convertTo(homogeneous, CV_64F);

  std::vector<cv::Point3d> points(matches.size());
  std::vector<bool> finite(matches.size(), false);
  for (size_t i = 0; i < matches.size(); ++i) {
    const double w = homogeneous.at<double>(3, static_cast<int>(i));
    if (w == 0.0) continue;
    points[i] = {homogeneous.at<double>(0, static_cast<int>(i)) / w,
                 homogeneous.at<double>(1, static_cast<int>(i)) / w,
                 homogeneous.at<double>(2, static_cast<int>(i)) / w};
    finite[i] = std::isfinite(points[i].x) && std::isfinite(points[i].y) &&
                std::isfinite(points[i].z);
    if (!finite[i]) points[i] = {0, 0, 1};  // projectPoints below must not see NaN
  }
  auto project = [&](const cv::Matx34d& cam_from_world, std::vector<cv::Point2d>* pixels,
                     std::vector<double>* depths) {
    const cv::Matx33d rotation = cam_from_world.get_minor<3, 3>(0, 0);
    const cv::Vec3d translation(cam_from_world(0, 3), cam_from_world(1, 3), cam_from_world(2, 3));
    cv::Vec3d rvec;
    cv::Rodrigues(rotation, rvec);
    cv::projectPoints(points, rvec, translation, camera.camera_matrix, camera.distortion, *pixels);
    depths->clear();
    for (const cv::Point3d& p : points) depths->push_back((rotation * cv::Vec3d(p) + translation)[2]);
  };
  std::vector<cv::Point2d> reprojected_a, reprojected_b;
  std::vector<double> depth_a, depth_b;
  project(cam_a_from_world, &reprojected_a, &depth_a);
  project(cam_b_from_world, &reprojected_b, &depth_b);
  for (size_t i = 0; i < matches.size(); ++i) {
    if (!finite[i] || depth_a[i] <= 0.0 || depth_b[i] <= 0.0) continue;
    if (options.max_map_depth_m > 0.0 && depth_a[i] > options.max_map_depth_m) continue;
    if (cv::norm(reprojected_a[i] - cv::Point2d(pixels_a[i])) > options.map_reprojection_px ||
        cv::norm(reprojected_b[i] - cv::Point2d(pixels_b[i])) > options.map_reprojection_px) {
      continue;
    }
    map->points_in_world.emplace_back(points[i]);
    map->descriptors.push_back(a.descriptors.row(matches[i].queryIdx));
  }
}

PeerMap BuildMap(const Protocol& protocol, const PeerOptions& options) {
  cv::Ptr<cv::ORB> orb = cv::ORB::create(options.orb_features);
  const cv::BFMatcher matcher(cv::NORM_HAMMING);
  PeerMap map;
  perennial::Progress progress(protocol.name + " map", protocol.map_frames.size());
  const double wall0 = WallSeconds(), cpu0 = ProcessCpuSeconds();
  std::optional<Features> previous;
  for (size_t k = 0; k < protocol.map_frames.size(); ++k) {
    Features current = Extract(*orb, ReadImage(protocol.map_frames[k].image));
    if (previous) {
      const auto matches =
          RatioMatches(matcher, previous->descriptors, current.descriptors, options.ratio);
      map.pair_matches += static_cast<int>(matches.size());
      TriangulatePair(protocol.camera, protocol.map_frames[k - 1], *previous,
                      protocol.map_frames[k], current, matches, options, &map);
      ++map.pairs;
    }
    previous = std::move(current);
    progress.Advance();
  }
  progress.Finish();
  map.wall_s = WallSeconds() - wall0;
  map.cpu_s = ProcessCpuSeconds() - cpu0;
  return map;
}

struct QueryResult {
  int index = 0;
  int keypoints = 0;
  int matches = 0;
  int inliers = 0;
  bool localized = false;
  double translation_error_m = 0.0;
  double rotation_error_deg = 0.0;
  double ransac_translation_error_m = 0.0;  // of solvePnPRansac's pose, before the LM refinement
  // Matches within the RANSAC threshold of the final pose. solvePnPRansac's inliers are those of
  // its best minimal-set model, not of the pose it returns, so the two can disagree.
  int final_inliers = 0;
  double wall_s = 0.0, cpu_s = 0.0;
  double extract_s = 0.0, match_s = 0.0, pnp_s = 0.0;  // wall, by stage
};

// The camera pose in the world from OpenCV's cam_from_world (rvec, tvec).
Rigid3d WorldFromCam(const cv::Vec3d& rvec, const cv::Vec3d& tvec) {
  cv::Matx33d cam_from_world_rotation;
  cv::Rodrigues(rvec, cam_from_world_rotation);
  Eigen::Matrix3d rotation;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) rotation(r, c) = cam_from_world_rotation(r, c);
  }
  return Rigid3d(Eigen::Quaterniond(rotation), Eigen::Vector3d(tvec[0], tvec[1], tvec[2]))
      .Inverse();
}

QueryResult Localize(const Protocol& protocol, const PeerMap& map, const Frame& frame,
                     const PeerOptions& options, cv::ORB& orb, const cv::BFMatcher& matcher) {
  QueryResult result;
  result.index = frame.index;
  // Timed from the decoded image: reading the PNG is the same for every pipeline.
  const cv::Mat image = ReadImage(frame.image);
  const double wall0 = WallSeconds(), cpu0 = ProcessCpuSeconds();

  const Features features = Extract(orb, image);
  const double wall1 = WallSeconds();
  const auto matches = RatioMatches(matcher, features.descriptors, map.descriptors, options.ratio);
  const double wall2 = WallSeconds();
  result.keypoints = static_cast<int>(features.keypoints.size());
  result.matches = static_cast<int>(matches.size());

  cv::Vec3d rvec, tvec;
  Rigid3d ransac_world_from_cam;
  std::vector<int> inliers;
  bool solved = false;
  std::vector<cv::Point3f> points;
  std::vector<cv::Point2f> pixels;
  for (const cv::DMatch& m : matches) {
    pixels.push_back(features.keypoints[m.queryIdx].pt);
    points.push_back(map.points_in_world[m.trainIdx]);
  }
  if (result.matches >= options.min_inliers) {
    solved = cv::solvePnPRansac(points, pixels, protocol.camera.camera_matrix,
                                protocol.camera.distortion, rvec, tvec, false,
                                options.pnp_iterations,
                                static_cast<float>(options.pnp_reprojection_px),
                                options.pnp_confidence, inliers, options.pnp_method);
    if (solved && static_cast<int>(inliers.size()) >= options.min_inliers) {
      std::vector<cv::Point3f> inlier_points;
      std::vector<cv::Point2f> inlier_pixels;
      for (int i : inliers) {
        inlier_points.push_back(points[i]);
        inlier_pixels.push_back(pixels[i]);
      }
      ransac_world_from_cam = WorldFromCam(rvec, tvec);
      cv::solvePnPRefineLM(inlier_points, inlier_pixels, protocol.camera.camera_matrix,
                           protocol.camera.distortion, rvec, tvec);
    } else {
      solved = false;
    }
  }
  const double wall3 = WallSeconds();
  result.extract_s = wall1 - wall0;
  result.match_s = wall2 - wall1;
  result.pnp_s = wall3 - wall2;
  result.wall_s = wall3 - wall0;
  result.cpu_s = ProcessCpuSeconds() - cpu0;
  result.inliers = static_cast<int>(inliers.size());
  result.localized = solved;
  if (!solved) return result;

  const Rigid3d world_from_cam = WorldFromCam(rvec, tvec);
  result.translation_error_m =
      (world_from_cam.translation - frame.world_from_cam.translation).norm();
  result.rotation_error_deg = perennial::geometry::RotationAngleBetween(
                                  world_from_cam.rotation, frame.world_from_cam.rotation) *
                              180.0 / std::numbers::pi;
  result.ransac_translation_error_m =
      (ransac_world_from_cam.translation - frame.world_from_cam.translation).norm();
  // A check on the result, outside the timed pipeline.
  std::vector<cv::Point2f> reprojected;
  cv::projectPoints(points, rvec, tvec, protocol.camera.camera_matrix, protocol.camera.distortion,
                    reprojected);
  for (size_t i = 0; i < points.size(); ++i) {
    result.final_inliers += cv::norm(reprojected[i] - pixels[i]) <= options.pnp_reprojection_px;
  }
  return result;
}

// ---- figures ------------------------------------------------------------------------------------

double Mean(const std::vector<double>& v) {
  return v.empty() ? 0.0 : std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size());
}

double Median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 == 1 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

double Rms(const std::vector<double>& v) {
  double sum = 0.0;
  for (double x : v) sum += x * x;
  return v.empty() ? 0.0 : std::sqrt(sum / static_cast<double>(v.size()));
}

// null instead of a number when no frame is localized: a 0 would read as a perfect result.
json OrNull(const std::vector<double>& v, double value) { return v.empty() ? json() : json(value); }

json RunProtocol(const Protocol& protocol, const PeerOptions& options, bool per_frame) {
  const PeerMap map = BuildMap(protocol, options);
  if (map.points_in_world.empty()) {
    throw InputError(protocol.name + ": the stock mapping triangulated no point");
  }
  cv::Ptr<cv::ORB> orb = cv::ORB::create(options.orb_features);
  const cv::BFMatcher matcher(cv::NORM_HAMMING);
  std::vector<QueryResult> results;
  perennial::Progress progress(protocol.name + " localize", protocol.query_frames.size());
  for (const Frame& frame : protocol.query_frames) {
    results.push_back(Localize(protocol, map, frame, options, *orb, matcher));
    progress.Advance();
  }
  progress.Finish();

  std::vector<double> errors, rotation_errors, wall, cpu, extract, match, pnp, inliers;
  json frames = json::array();
  int inconsistent = 0;
  for (const QueryResult& r : results) {
    if (per_frame) {
      json f = {{"frame", r.index},   {"keypoints", r.keypoints}, {"matches", r.matches},
                {"inliers", r.inliers}, {"localized", r.localized}, {"wall_s", r.wall_s}};
      if (r.localized) f["final_inliers"] = r.final_inliers;
      if (r.localized) {
        f["translation_error_m"] = r.translation_error_m;
        f["rotation_error_deg"] = r.rotation_error_deg;
        f["ransac_translation_error_m"] = r.ransac_translation_error_m;
      }
      frames.push_back(f);
    }
    if (!r.localized) continue;
    inconsistent += r.final_inliers < options.min_inliers;
    errors.push_back(r.translation_error_m);
    rotation_errors.push_back(r.rotation_error_deg);
    wall.push_back(r.wall_s);
    cpu.push_back(r.cpu_s);
    extract.push_back(r.extract_s);
    match.push_back(r.match_s);
    pnp.push_back(r.pnp_s);
    inliers.push_back(r.inliers);
  }
  json out = {
      {"protocol", protocol.name},
      {"definition", protocol.definition},
      {"frames_mapped", protocol.map_frames.size()},
      {"map_pairs", map.pairs},
      {"map_pair_matches", map.pair_matches},
      {"map_points", map.points_in_world.size()},
      {"mapping_wall_s", map.wall_s},
      {"mapping_cpu_s", map.cpu_s},
      {"frames_localized", errors.size()},
      {"frames_total", protocol.query_frames.size()},
      // Localized by solvePnPRansac's inlier count, yet fewer than min_inliers matches agree with
      // the pose it returned (see final_inliers).
      {"frames_localized_pose_inconsistent", inconsistent},
      {"translation_error_m",
       {{"rms", OrNull(errors, Rms(errors))},
        {"median", OrNull(errors, Median(errors))},
        {"max", OrNull(errors, errors.empty() ? 0.0 : *std::max_element(errors.begin(), errors.end()))}}},
      {"rotation_error_deg",
       {{"rms", OrNull(rotation_errors, Rms(rotation_errors))},
        {"median", OrNull(rotation_errors, Median(rotation_errors))}}},
      {"inliers_median", OrNull(inliers, Median(inliers))},
      {"seconds_per_localized_frame",
       {{"wall_mean", OrNull(wall, Mean(wall))},
        {"wall_median", OrNull(wall, Median(wall))},
        {"cpu_mean", OrNull(cpu, Mean(cpu))},
        {"cpu_median", OrNull(cpu, Median(cpu))},
        {"wall_mean_by_stage",
         {{"orb", OrNull(extract, Mean(extract))},
          {"match", OrNull(match, Mean(match))},
          {"pnp", OrNull(pnp, Mean(pnp))}}}}},
  };
  if (per_frame) out["frames"] = frames;
  return out;
}

fs::path RequireDataFolder(const std::string& name) {
  const auto dir = perennial::FindData(name);
  if (!dir) {
    throw NotFoundError("the shared data folder " + (perennial::DataDir() / name).string() +
                        " is absent; set PERENNIAL_DATA_DIR to the folder holding " + name + "/");
  }
  return *dir;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"The stock OpenCV peer pipeline (ORB + brute force + solvePnPRansac) on the shared "
               "KITTI 07 and EuRoC V1_01 excerpts; prints JSON on stdout."};
  PeerOptions options;
  std::string protocol_name = "all";
  int threads = -1;
  bool per_frame = false;
  app.add_option("--protocol", protocol_name, "all | kitti07 | euroc_v101")
      ->check(CLI::IsMember({"all", "kitti07", "euroc_v101"}));
  app.add_option("--threads", threads, "OpenCV threads (cv::setNumThreads); -1: OpenCV's default");
  app.add_flag("--per-frame", per_frame, "also print every query frame's result");
  app.add_option("--orb-features", options.orb_features, "ORB keypoints per image");
  app.add_option("--ratio", options.ratio, "Lowe's ratio test threshold");
  app.add_option("--map-reprojection-px", options.map_reprojection_px,
                 "largest reprojection error of a triangulated map point, pixels");
  app.add_option("--max-map-depth-m", options.max_map_depth_m,
                 "not stock: drop map points deeper than this in their first camera; 0 = no cap");
  app.add_option("--pnp-reprojection-px", options.pnp_reprojection_px,
                 "solvePnPRansac inlier threshold, pixels");
  app.add_option("--pnp-method", options.pnp_method, "solvePnPRansac flags")
      ->transform(CLI::CheckedTransformer(
          std::map<std::string, int>{{"epnp", cv::SOLVEPNP_EPNP},
                                     {"iterative", cv::SOLVEPNP_ITERATIVE}},
          CLI::ignore_case));
  app.add_option("--pnp-iterations", options.pnp_iterations, "solvePnPRansac iterations");
  app.add_option("--min-inliers", options.min_inliers, "inliers needed to count as localized");
  CLI11_PARSE(app, argc, argv);

  try {
    std::string why;
    if (!options.Check(&why)) throw InputError("bad option: " + why);
    if (threads >= 0) cv::setNumThreads(threads);
    // Load every protocol first so that a missing folder fails before minutes of work.
    std::vector<Protocol> protocols;
    if (protocol_name == "all" || protocol_name == "kitti07") {
      protocols.push_back(LoadKitti(RequireDataFolder("kitti07")));
    }
    if (protocol_name == "all" || protocol_name == "euroc_v101") {
      protocols.push_back(LoadEuroc(RequireDataFolder("euroc_v101")));
    }
    json results = json::array();
    for (const Protocol& protocol : protocols) {
      results.push_back(RunProtocol(protocol, options, per_frame));
    }
    const json document = {{"peer", "stock OpenCV pipeline"},
                           {"opencv_version", CV_VERSION},
                           {"opencv_threads", cv::getNumThreads()},
                           {"settings", OptionsJson(options)},
                           {"timing", "per localized query frame, from the decoded image to the "
                                      "refined pose; cpu = process CPU time over all threads"},
                           {"protocols", results}};
    std::cout << document.dump(2) << std::endl;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_peer_opencv: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
