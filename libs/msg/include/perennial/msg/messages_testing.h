#pragma once
// Deterministic example messages for tests and benchmarks: every field set to a value that
// differs from its default, so a codec that drops or swaps a member fails a round trip.
// Header-only; nothing in the libraries uses it.
#include <cstdint>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "perennial/msg/chunking.h"
#include "perennial/msg/messages.h"
#include "perennial/msg/messages_localization.h"
#include "perennial/msg/messages_map.h"
#include "perennial/msg/messages_service.h"
#include "perennial/msg/messages_upload.h"
#include "perennial/msg/messages_vehicle.h"
#include "perennial/msg/packed_ids.h"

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

inline VehicleLink ExampleVehicleLink(std::string vehicle_id = "vehicle-7",
                                      std::uint32_t downlink_budget = 25'000) {
  VehicleLink m;
  m.header = ExampleHeader(1'403'715'273'000'000'000, "base_link");
  m.vehicle_id = std::move(vehicle_id);
  m.downlink_budget = downlink_budget;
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

// ---- the mesh's types ----

// A row-major covariance with distinct, symmetric entries.
inline PoseCovariance ExampleCovariance(double scale) {
  PoseCovariance c;
  for (int i = 0; i < 6; ++i) {
    for (int j = 0; j < 6; ++j) c(i, j) = i == j ? scale * (i + 1) : scale * 1e-2 * (i + j);
  }
  return c;
}

// `count` landmarks with ids first_id, first_id + 3, ... and 64-byte descriptors.
inline LandmarkSet ExampleLandmarkSet(std::size_t count, std::int64_t first_id = 1000) {
  LandmarkSet s;
  s.descriptor_bytes = 64;
  std::vector<std::uint8_t> descriptor(s.descriptor_bytes);
  for (std::size_t i = 0; i < count; ++i) {
    for (std::size_t b = 0; b < descriptor.size(); ++b) {
      descriptor[b] = static_cast<std::uint8_t>(i * 13 + b * 5 + 1);
    }
    const double t = static_cast<double>(i);
    s.Add(first_id + 3 * static_cast<std::int64_t>(i), Eigen::Vector3d(0.5 * t, -2.0 + t, 1.25),
          descriptor);
  }
  return s;
}

// The ids of ExampleLandmarkSet(count, first_id) and ExampleLandmarkRecords(count, first_id).
inline std::vector<std::int64_t> ExampleLandmarkIds(std::size_t count,
                                                    std::int64_t first_id = 1000) {
  std::vector<std::int64_t> ids;
  for (std::size_t i = 0; i < count; ++i) {
    ids.push_back(first_id + 3 * static_cast<std::int64_t>(i));
  }
  return ids;
}

// The landmarks of ExampleLandmarkSet(count, first_id) as downlink records: packed ids, float32
// positions, the same 64-byte descriptors.
inline LandmarkRecords ExampleLandmarkRecords(std::size_t count, std::int64_t first_id = 1000) {
  const LandmarkSet set = ExampleLandmarkSet(count, first_id);
  LandmarkRecords r;
  r.descriptor_bytes = set.descriptor_bytes;
  r.ids = PackIds(set.ids);
  for (const double p : set.positions) r.positions.push_back(static_cast<float>(p));
  r.descriptors = set.descriptors;
  return r;
}

inline LocalizationRequest ExampleLocalizationRequest(std::uint64_t request_id = 7) {
  LocalizationRequest m;
  m.header = ExampleHeader(1'403'715'273'262'142'976, "map");
  m.vehicle_id = "vehicle-7";
  m.frame_index = 41;
  m.request_id = request_id;
  m.purpose = RequestPurpose::kTrack;
  m.has_prior = true;
  m.prior_map_from_body = ExamplePose(0.2);
  m.prior_covariance = ExampleCovariance(1e-3);
  m.with_reference = true;
  m.feedback_request_id = request_id - 1;
  m.feedback_map_version = 3;
  m.observed_landmarks = {1000, 1003, 1012, 1021};
  m.cache_request_id = request_id > 2 ? request_id - 2 : 0;
  m.downlink_budget = 250'000;
  return m;
}

// A TRACK selection of `selected` landmarks out of `candidates` (>= selected), with the
// reference when `with_reference`. For selected > 0 it updates the cache of selection 5: the
// records of ExampleLandmarkRecords(selected) are added, three landmarks of selection 5 (20, 21
// and 400) removed, three records (21, 400, 996) evicted, and a few landmarks deferred. For
// selected == 0 the update is empty (base 0, nothing removed, evicted or deferred): with a status
// it is a valid failure.
inline LandmarkSelection ExampleLandmarkSelection(std::size_t selected, std::size_t candidates,
                                                  bool with_reference = false) {
  LandmarkSelection m;
  m.header = ExampleHeader(1'403'715'273'262'142'976, "map");
  m.vehicle_id = "vehicle-7";
  m.request_id = 7;
  m.map_version = 3;
  m.purpose = RequestPurpose::kTrack;
  m.candidate_count = static_cast<std::uint32_t>(candidates);
  m.exploration_count = static_cast<std::uint32_t>(selected / 10);
  if (selected > 0) {
    m.base_request_id = 5;
    m.selected_count = static_cast<std::uint32_t>(selected);
    m.evicted = PackIds(std::vector<std::int64_t>{21, 400, 996});
    m.records = ExampleLandmarkRecords(selected);
    m.removed = PackIds(std::vector<std::int64_t>{20, 21, 400});
    m.added = m.records.ids;
    m.deferred_count = static_cast<std::uint32_t>(selected / 4 + 2);
  }
  if (with_reference) m.reference = ExampleLandmarkSet(candidates);
  return m;
}

inline PoseEstimate ExamplePoseEstimate() {
  PoseEstimate m;
  m.header = ExampleHeader(1'403'715'273'262'142'976, "map");
  m.vehicle_id = "vehicle-7";
  m.frame_index = 41;
  m.request_id = 7;
  m.map_version = 3;
  m.localized = true;
  m.relocalization = false;
  m.verified = true;
  m.prior_map_from_body = ExamplePose(0.2);
  m.map_from_body = ExamplePose(0.21);
  m.covariance = ExampleCovariance(1e-4);
  m.candidate_count = 20'000;
  m.selected_count = 1800;
  m.match_count = 950;
  m.inlier_count = 610;
  m.has_reference = true;
  m.reference_inlier_count = 2400;
  m.observed_landmarks = {1000, 1003, 1006, 1015};
  m.solve_seconds = 0.0042;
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

inline SortieChunk ExampleSortieChunk(std::uint32_t index = 1, std::size_t chunk_bytes = 1000) {
  SortieChunk m;
  m.header = ExampleHeader(1'700'000'000'000'000'000, "");
  m.upload_id = "vehicle-7/sortie_03";
  m.vehicle_id = "vehicle-7";
  m.sortie_name = "sortie_03.mcap";
  m.chunk = ExampleChunk(2500, chunk_bytes, index);
  return m;
}

inline UploadStatus ExampleUploadStatus() {
  UploadStatus m;
  m.header = ExampleHeader(1'700'000'000'500'000'000, "");
  m.upload_id = "vehicle-7/sortie_03";
  m.vehicle_id = "vehicle-7";
  m.state = UploadState::kReceiving;
  m.chunk_count = 10;
  m.chunks_received = 7;
  m.missing = {2, 5, 9};
  return m;
}

inline CommitRequest ExampleCommitRequest(std::uint32_t index = 0) {
  CommitRequest m;
  m.header = ExampleHeader(1'700'000'001'000'000'000, "");
  m.commit_id = "ingest-1/12";
  m.sender = "ingest-1";
  m.map_id = "city";
  m.base_version = 11;
  m.kind = CommitKind::kRichSession;
  m.payload = ExampleChunk(3000, 1024, index);
  return m;
}

inline CommitResult ExampleCommitResult(bool accepted = true) {
  CommitResult m;
  m.header = ExampleHeader(1'700'000'002'000'000'000, "");
  m.commit_id = "ingest-1/12";
  m.accepted = accepted;
  m.stale = !accepted;
  m.map_version = accepted ? 12 : 13;
  if (!accepted) m.reason = "computed on version 11, the map is at 13";
  return m;
}

inline MapRequest ExampleMapRequest() {
  MapRequest m;
  m.header = ExampleHeader(1'700'000'003'000'000'000, "");
  m.requester = "landmark-selector-2";
  m.map_id = "city";
  m.have_version = 9;
  return m;
}

inline MapChunk ExampleMapChunk(bool delta = true) {
  MapChunk m;
  m.header = ExampleHeader(1'700'000'004'000'000'000, "");
  m.requester = "landmark-selector-2";
  m.map_id = "city";
  m.version = 12;
  m.base_version = delta ? 9 : 0;
  m.delta = delta;
  m.data = ExampleChunk(700, 256, 2);
  return m;
}

inline SummarizeRequest ExampleSummarizeRequest() {
  SummarizeRequest m;
  m.header = ExampleHeader(1'700'000'005'000'000'000, "");
  m.request_id = "ingest-1/summarize/4";
  m.map_id = "city";
  m.map_version = 12;
  m.budget = 75'000;
  m.solver = SummarizationSolver::kIpopt;
  m.time_limit_s = 60.0;
  return m;
}

inline SummarizeResult ExampleSummarizeResult(bool ok = true) {
  SummarizeResult m;
  m.header = ExampleHeader(1'700'000'006'000'000'000, "");
  m.request_id = "ingest-1/summarize/4";
  m.ok = ok;
  m.map_version = ok ? 13 : 12;
  if (ok) {
    m.result_json = R"({"kept":75000,"removed":12000,"status":"optimal"})";
  } else {
    m.error = "map version 12 is no longer current";
  }
  return m;
}

inline ServiceStatus ExampleServiceStatus(std::string name = "landmark-selector-2") {
  ServiceStatus m;
  m.header = ExampleHeader(1'700'000'007'000'000'000, "");
  m.name = std::move(name);
  m.service = "landmark-selector";
  m.host = "cloud-1";
  m.pid = 4242;
  m.state = LifecycleState::kActive;
  m.samples_in = 1200;
  m.samples_out = 1190;
  m.samples_rejected = 3;
  m.errors = 1;
  m.last_error = "LocalizationRequest: request_id is 0 (ids start at 1)";
  m.detail_json = R"({"vehicles":2,"map_version":12})";
  return m;
}

}  // namespace perennial::msg::testing
