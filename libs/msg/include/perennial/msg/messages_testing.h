#pragma once
// Deterministic example messages for tests and benchmarks: every field set to a value that
// differs from its default, so a codec that drops or swaps a member fails a round trip.
// Header-only; nothing in the libraries uses it.
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "perennial/msg/chunking.h"
#include "perennial/msg/messages.h"

namespace perennial::msg::testing {

inline Header ExampleHeader(std::int64_t stamp_ns, std::string frame_id) {
  return Header{stamp_ns, std::move(frame_id)};
}

inline Pose ExamplePose(double seed) {
  Pose p;
  p.position = Eigen::Vector3d(0.25 + seed, -1.5 * seed, 3.0);
  p.orientation = Eigen::Quaterniond(
      Eigen::AngleAxisd(0.3 + seed, Eigen::Vector3d(1.0, -2.0, 0.5).normalized()));
  return p;
}

// A width x height mono8 image with `padding` bytes at the end of each row.
inline Image ExampleImage(std::uint32_t width, std::uint32_t height, std::uint32_t padding = 3) {
  Image m;
  m.header = ExampleHeader(1'403'715'273'262'142'976, "cam0");
  m.vehicle_id = "vehicle-7";
  m.camera = "cam0";
  m.width = width;
  m.height = height;
  m.encoding = "mono8";
  m.step = width + padding;
  m.data.resize(static_cast<std::size_t>(m.step) * height);
  for (std::size_t i = 0; i < m.data.size(); ++i) m.data[i] = static_cast<std::uint8_t>(i * 7 + 1);
  return m;
}

inline Imu ExampleImu() {
  Imu m;
  m.header = ExampleHeader(1'403'715'273'267'142'976, "imu0");
  m.vehicle_id = "vehicle-7";
  m.angular_velocity = Eigen::Vector3d(-0.0991, 0.1417, 0.0216);
  m.linear_acceleration = Eigen::Vector3d(9.05, -0.33, -2.1);
  return m;
}

inline WheelOdometry ExampleWheelOdometry() {
  WheelOdometry m;
  m.header = ExampleHeader(2'000'000'000, "base_link");
  m.vehicle_id = "vehicle-7";
  m.start_stamp_ns = 1'900'000'000;
  m.previous_from_current = ExamplePose(0.1);
  m.linear_velocity = Eigen::Vector3d(2.5, 0.01, 0.0);
  m.angular_velocity = Eigen::Vector3d(0.0, 0.0, 0.12);
  for (int i = 0; i < 6; ++i) {
    for (int j = 0; j < 6; ++j) m.covariance(i, j) = i == j ? 1e-4 * (i + 1) : 1e-6 * (i + j);
  }
  return m;
}

inline CameraDescription ExampleCamera(std::string name, CameraModel model) {
  CameraDescription c;
  c.name = std::move(name);
  c.model = model;
  c.width = 752;
  c.height = 480;
  c.intrinsics = {458.654, 457.296, 367.215, 248.375};
  if (model != CameraModel::kPinhole)
    c.distortion = {-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05};
  c.body_from_camera = ExamplePose(c.name.size() * 0.01);
  c.rate_hz = 20.0;
  return c;
}

inline RigDescription ExampleRig(std::string vehicle_id) {
  RigDescription m;
  m.header = ExampleHeader(1'000, "base_link");
  m.vehicle_id = std::move(vehicle_id);
  m.rig_name = "stereo";
  m.cameras.push_back(ExampleCamera("cam0", CameraModel::kPinholeRadtan));
  m.cameras.push_back(ExampleCamera("cam1", CameraModel::kEquidistant));
  m.cameras.push_back(ExampleCamera("cam_wide", CameraModel::kPinhole));
  return m;
}

// `keypoints` features per camera, two cameras; the second without the optional columns.
inline FeatureFrame ExampleFeatureFrame(std::uint32_t keypoints, std::uint64_t frame_index = 42) {
  FeatureFrame m;
  m.header = ExampleHeader(1'403'715'273'262'142'976, "base_link");
  m.vehicle_id = "vehicle-7";
  m.frame_index = frame_index;
  for (std::uint32_t cam = 0; cam < 2; ++cam) {
    CameraFeatures f;
    f.camera_index = cam;
    f.descriptor_bytes = 32;
    for (std::uint32_t i = 0; i < keypoints; ++i) {
      f.x.push_back(10.5f + static_cast<float>(i));
      f.y.push_back(200.25f - static_cast<float>(i) * 0.5f);
      if (cam == 0) {
        f.size.push_back(31.0f);
        f.angle.push_back(static_cast<float>(i % 360));
        f.response.push_back(1e-3f * static_cast<float>(i + 1));
      }
      for (std::uint32_t b = 0; b < f.descriptor_bytes; ++b) {
        f.descriptors.push_back(static_cast<std::uint8_t>(i * 31 + b * 7 + cam));
      }
    }
    m.cameras.push_back(std::move(f));
  }
  return m;
}

inline MapVersion ExampleMapVersion(std::string map_id, std::uint64_t version) {
  MapVersion m;
  m.header = ExampleHeader(static_cast<std::int64_t>(version) * 1'000'000'000, "map");
  m.map_id = std::move(map_id);
  m.version = version;
  m.session_count = static_cast<std::uint32_t>(version);
  m.vertex_count = 100 * version;
  m.landmark_count = 1000 * version;
  m.change = "session " + std::to_string(version) + " committed";
  return m;
}

inline PoseStamped ExamplePoseStamped() {
  PoseStamped m;
  m.header = ExampleHeader(1'403'715'273'262'142'976, "world");
  m.child_frame_id = "body";
  m.pose = ExamplePose(0.7);
  return m;
}

// `bytes` bytes of a deterministic pattern (a stand-in for a sortie or a Protobuf encoding).
inline std::vector<std::uint8_t> ExampleBuffer(std::size_t bytes) {
  std::vector<std::uint8_t> buffer(bytes);
  for (std::size_t i = 0; i < bytes; ++i) {
    buffer[i] = static_cast<std::uint8_t>((i * 131) ^ (i >> 8));
  }
  return buffer;
}

// Chunk `index` of ExampleBuffer(total_bytes) cut into chunks of chunk_bytes.
inline Chunk ExampleChunk(std::size_t total_bytes, std::size_t chunk_bytes, std::uint32_t index) {
  const std::vector<std::uint8_t> buffer = ExampleBuffer(total_bytes);
  return ChunkSplitter(buffer, chunk_bytes).chunk(index);
}

}  // namespace perennial::msg::testing
