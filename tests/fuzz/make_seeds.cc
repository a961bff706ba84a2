// fuzz_make_seeds OUT_DIR: the part of the seed corpora that our own writers make, one folder per
// fuzz target (OUT_DIR/fuzz_<target>/): CDR samples of every topic type, recordings in each
// compression, map snapshots, deltas and commits of a synthetic map through a real store,
// trajectories, and the built-in scenarios. seed_corpus.sh adds the shared real files.
// Deterministic: the same build writes the same files.
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include "cdr_types.h"
#include "fuzz_util.h"
#include "perennial/common/error.h"
#include "perennial/eval/trajectory.h"
#include "perennial/io/recording.h"
#include "perennial/map/commit.h"
#include "perennial/map/delta.h"
#include "perennial/map/map_store.h"
#include "perennial/map/snapshot.h"
#include "perennial/map/synthetic.h"
#include "perennial/msg/messages_testing.h"
#include "perennial/msg/packed_ids.h"
#include "perennial/sim/scenario.h"

namespace {

namespace fs = std::filesystem;
namespace msg = perennial::msg;
namespace map = perennial::map;
using perennial::fuzz::WriteFile;

template <typename Bytes>
std::string Prefixed(uint8_t selector, const Bytes& bytes) {
  std::string out(1, static_cast<char>(selector));
  out.append(reinterpret_cast<const char*>(bytes.data()), bytes.size());
  return out;
}

template <typename T>
constexpr uint8_t Selector() {
  return []<size_t... I>(std::index_sequence<I...>) {
    uint8_t s = 0;
    ((std::is_same_v<T, std::tuple_element_t<I, perennial::fuzz::CdrTypes>> ? (s = static_cast<uint8_t>(I)) : 0), ...);
    return s;
  }(std::make_index_sequence<perennial::fuzz::kCdrTypeCount>());
}

template <typename T>
void Cdr(const fs::path& dir, const std::string& name, const T& message) {
  WriteFile(dir / (name + ".cdr"), Prefixed(Selector<T>(), Encode(message)));
}

void CdrSeeds(const fs::path& dir) {
  namespace t = msg::testing;
  Cdr(dir, "pose_stamped", t::ExamplePoseStamped());
  Cdr(dir, "image", t::ExampleImage(4, 3));
  Cdr(dir, "imu", t::ExampleImu());
  Cdr(dir, "wheel_odometry", t::ExampleWheelOdometry());
  Cdr(dir, "camera_radtan", t::ExampleCamera("cam0", msg::CameraModel::kPinholeRadtan));
  Cdr(dir, "camera_equidistant", t::ExampleCamera("cam1", msg::CameraModel::kEquidistant));
  Cdr(dir, "rig", t::ExampleRig("car-1"));
  const msg::FeatureFrame frame = t::ExampleFeatureFrame(3);
  Cdr(dir, "camera_features", frame.cameras[0]);
  Cdr(dir, "feature_frame", frame);
  Cdr(dir, "map_version", t::ExampleMapVersion("city", 12));
  Cdr(dir, "localization_request", t::ExampleLocalizationRequest());
  Cdr(dir, "landmark_selection", t::ExampleLandmarkSelection(3, 5, true));
  Cdr(dir, "pose_estimate", t::ExamplePoseEstimate());
  Cdr(dir, "vehicle_link", t::ExampleVehicleLink());
  Cdr(dir, "commit_request", t::ExampleCommitRequest());
  Cdr(dir, "commit_result", t::ExampleCommitResult());
  Cdr(dir, "map_request", t::ExampleMapRequest());
  Cdr(dir, "map_chunk", t::ExampleMapChunk());
  Cdr(dir, "summarize_request", t::ExampleSummarizeRequest());
  Cdr(dir, "summarize_result", t::ExampleSummarizeResult());
  Cdr(dir, "sortie_chunk", t::ExampleSortieChunk());
  Cdr(dir, "upload_status", t::ExampleUploadStatus());
  Cdr(dir, "service_status", t::ExampleServiceStatus());
  msg::CameraAssociations associations;
  associations.camera_index = 1;
  associations.landmark_ids = {5, -1, 7};
  Cdr(dir, "camera_associations", associations);
  msg::FeatureAssociations frame_associations;
  frame_associations.header = t::ExampleHeader(1'000'000, "base_link");
  frame_associations.vehicle_id = "car-1";
  frame_associations.frame_index = 42;
  frame_associations.cameras.push_back(associations);
  Cdr(dir, "feature_associations", frame_associations);
  const std::vector<int64_t> ids = {0, 1, 2, 130, 1'000'000, int64_t{1} << 40};
  WriteFile(dir / "packed_ids.cdr", Prefixed(perennial::fuzz::kPackedIdsSelector, msg::PackIds(ids)));
}

// Small recordings in each compression, chunks of a few messages, with every recorded topic.
void McapSeeds(const fs::path& dir) {
  namespace t = msg::testing;
  const std::pair<perennial::io::McapCompression, const char*> kinds[] = {
      {perennial::io::McapCompression::kNone, "none"},
      {perennial::io::McapCompression::kLz4, "lz4"},
      {perennial::io::McapCompression::kZstd, "zstd"}};
  for (const auto& [compression, name] : kinds) {
    perennial::io::McapWriterOptions options;
    options.compression = compression;
    options.chunk_size = 1024;
    options.sync_on_close = false;
    auto writer = perennial::io::RecordingWriter::Open(dir / (std::string("sortie_") + name + ".mcap"), options);
    msg::RigDescription rig = t::ExampleRig("car-1");
    rig.cameras.resize(2);
    writer.Write(perennial::io::topics::kRig, rig, "state");
    for (int i = 0; i < 3; ++i) {
      const int64_t stamp = 1'000'000'000 + i * 100'000'000;
      msg::FeatureFrame frame = t::ExampleFeatureFrame(2, static_cast<uint64_t>(i));
      frame.header.stamp_ns = stamp;
      frame.vehicle_id = "car-1";
      writer.Write(perennial::io::topics::kFeatures, frame);
      msg::PoseStamped pose = t::ExamplePoseStamped();
      pose.header.stamp_ns = stamp;
      writer.Write(perennial::io::topics::kGroundTruthPose, pose);
      msg::WheelOdometry odometry = t::ExampleWheelOdometry();
      odometry.start_stamp_ns = stamp - 100'000'000;
      odometry.header.stamp_ns = stamp;
      odometry.vehicle_id = "car-1";
      writer.Write(perennial::io::topics::kWheelOdometry, odometry);
    }
    writer.Close();
  }
  // A recording of images only (the sortie reader groups them into frames by stamp).
  perennial::io::McapWriterOptions options;
  options.compression = perennial::io::McapCompression::kNone;
  options.sync_on_close = false;
  auto writer = perennial::io::RecordingWriter::Open(dir / "images.mcap", options);
  msg::RigDescription rig = t::ExampleRig("car-1");
  rig.cameras.resize(1);
  rig.cameras[0].width = 4;
  rig.cameras[0].height = 3;
  writer.Write(perennial::io::topics::kRig, rig, "state");
  for (int i = 0; i < 2; ++i) {
    msg::Image image = t::ExampleImage(4, 3, 0);
    image.header.stamp_ns = 1'000 + i;
    image.camera = rig.cameras[0].name;
    writer.Write(perennial::io::topics::CameraImage(image.camera), image);
  }
  writer.Close();
}

// Each payload raw (selector k) and as its body only (selector k | 4; fuzz_snapshot.cc seals it).
void Payload(const fs::path& dir, const std::string& name, int kind, const std::string& payload) {
  WriteFile(dir / (name + ".pb"), Prefixed(static_cast<uint8_t>(kind), payload));
  size_t pos = 15;  // the body's length, a varint after the 15 bytes up to its tag
  while (pos < payload.size() && (static_cast<uint8_t>(payload[pos]) & 0x80) != 0) ++pos;
  WriteFile(dir / (name + ".body"), Prefixed(static_cast<uint8_t>(kind | 4), payload.substr(pos + 1)));
}

void SnapshotSeeds(const fs::path& dir, const fs::path& scratch) {
  map::SyntheticMapOptions o;
  o.num_rich_sessions = 2;
  o.num_observation_sessions = 1;
  o.num_vertices = 8;
  o.num_landmarks = 24;
  o.mean_observations_per_landmark = 3.0;
  o.descriptor_bytes = 8;
  o.num_cameras = 2;
  map::SyntheticMapGenerator generator(o);
  fs::remove_all(scratch);
  fs::create_directories(scratch);
  map::MapStore store = map::MapStore::Open(scratch / "map.db", map::OpenMode::kCreate);
  const map::Map empty = store.Load();
  Payload(dir, "snapshot_empty", 0, map::EncodeSnapshot(empty));
  Payload(dir, "commit_rich_0", 2, map::EncodeCommit(map::Commit{0, generator.RichSession(0)}));
  generator.Committed(0, store.AddRichSession(generator.RichSession(0)));
  const map::Map one = store.Load();
  Payload(dir, "snapshot_rich_0", 0, map::EncodeSnapshot(one));
  Payload(dir, "delta_rich_0", 1, map::EncodeDelta(map::Diff(empty, one)));
  Payload(dir, "commit_rich_1", 2, map::EncodeCommit(map::Commit{one.version(), generator.RichSession(1)}));
  generator.Committed(1, store.AddRichSession(generator.RichSession(1)));
  const map::Map two = store.Load();
  Payload(dir, "delta_rich_1", 1, map::EncodeDelta(map::Diff(one, two)));
  Payload(dir, "commit_observation", 2,
          map::EncodeCommit(map::Commit{two.version(), generator.ObservationSession(0)}));
  store.AddObservationSession(generator.ObservationSession(0));
  const map::Map three = store.Load();
  Payload(dir, "snapshot_observation", 0, map::EncodeSnapshot(three));
  Payload(dir, "delta_observation", 1, map::EncodeDelta(map::Diff(two, three)));
  map::Removal removal;
  removal.landmarks = {three.data().landmarks.front().id, three.data().landmarks.back().id};
  removal.description = "summarization to 22";
  Payload(dir, "commit_removal", 2, map::EncodeCommit(map::Commit{three.version(), removal}));
  std::set<map::LandmarkId> removed(removal.landmarks.begin(), removal.landmarks.end());
  store.RemoveLandmarks(removed, removal.description);
  Payload(dir, "delta_removal", 1, map::EncodeDelta(map::Diff(three, store.Load())));
}

void TrajectorySeeds(const fs::path& dir) {
  perennial::eval::Trajectory t;
  for (int i = 0; i < 4; ++i) {
    perennial::eval::StampedPose p;
    p.stamp_ns = 1'403'715'273'262'142'976 + i * 50'000'000;
    p.world_from_body.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(0.1 * i, Eigen::Vector3d::UnitZ()));
    p.world_from_body.translation = Eigen::Vector3d(0.5 * i, -0.0, 1e-7 * i);
    t.poses.push_back(p);
  }
  std::ostringstream tum, kitti;
  perennial::eval::WriteTumTrajectory(tum, t);
  perennial::eval::WriteKittiTrajectory(kitti, t);
  WriteFile(dir / "written.tum", std::string(1, '\0') + tum.str());
  WriteFile(dir / "written.kitti", "\x01" + kitti.str());
  WriteFile(dir / "times.txt", std::string("\x02") + "0.0\n0.103781\n2.5e-1\n# comment\n1403715273.262142976\n");
  WriteFile(dir / "written_kitti_times", "\x03" + kitti.str() + std::string(1, '\0') + "0.0\n0.1\n0.2\n0.3\n");
  WriteFile(dir / "seconds", std::string("\x04") + "1403715273.26214");
}

void ScenarioSeeds(const fs::path& dir) {
  for (const std::string& name : perennial::sim::BuiltinScenarioNames()) {
    WriteFile(dir / (name + ".yaml"), perennial::sim::BuiltinScenarioText(name));
  }
  WriteFile(dir / "date_time", std::string("2017-11-20") + std::string(1, '\0') + "11:48");
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: fuzz_make_seeds OUT_DIR\n");
    return 2;
  }
  const fs::path out(argv[1]);
  try {
    for (const char* target : {"fuzz_cdr", "fuzz_mcap", "fuzz_snapshot", "fuzz_trajectory", "fuzz_scenario"}) {
      fs::create_directories(out / target);
    }
    CdrSeeds(out / "fuzz_cdr");
    McapSeeds(out / "fuzz_mcap");
    SnapshotSeeds(out / "fuzz_snapshot", out / ".scratch");
    fs::remove_all(out / ".scratch");
    TrajectorySeeds(out / "fuzz_trajectory");
    ScenarioSeeds(out / "fuzz_scenario");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fuzz_make_seeds: %s\n", e.what());
    return 1;
  }
  return 0;
}
