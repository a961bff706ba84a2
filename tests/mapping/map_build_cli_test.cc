// Drives the real binary: simulate a quick sortie, build a map from its ground truth, inspect it.
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <fstream>
#include <map>
#include <algorithm>
#include <set>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "perennial/io/mcap_reader.h"
#include "perennial/io/recording.h"
#include "perennial/map/map_store.h"
#include "perennial/msg/messages_sim.h"
#include "perennial/testing/data.h"
#include "perennial/testing/suite_set_up.h"

namespace perennial::mapping {
namespace {

struct RunResult {
  int status = 0;
  std::string out;
};

RunResult RunPerennial(const std::string& arguments) {
  const std::string command = testing::PerennialBin().string() + " " + arguments + " 2>/dev/null";
  RunResult result;
  FILE* pipe = popen(command.c_str(), "r");
  if (pipe == nullptr) return {-1, ""};
  std::array<char, 4096> buffer;
  size_t n = 0;
  while ((n = fread(buffer.data(), 1, buffer.size(), pipe)) > 0) result.out.append(buffer.data(), n);
  result.status = pclose(pipe);
  return result;
}

std::vector<Eigen::Vector3d> ReadWorldLandmarks(const std::filesystem::path& csv) {
  std::ifstream in(csv);
  std::string line;
  std::getline(in, line);  // header id,kind,x,y,z
  std::vector<Eigen::Vector3d> out;
  while (std::getline(in, line)) {
    std::stringstream ss(line);
    std::string id, kind, x, y, z;
    std::getline(ss, id, ',');
    std::getline(ss, kind, ',');
    std::getline(ss, x, ',');
    std::getline(ss, y, ',');
    std::getline(ss, z, ',');
    out.emplace_back(std::stod(x), std::stod(y), std::stod(z));
  }
  return out;
}

// The quick scenario, simulated once for the suite; if that fails, every test of the suite fails
// with its error (testing::SuiteSetUp).
class MapBuildCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new std::filesystem::path(testing::TempDir("mapping_cli"));
    set_up_.Run([] {
      const RunResult sim = RunPerennial("simulate --scenario quick --seed 1 --out " + dir_->string());
      ASSERT_EQ(sim.status, 0) << "perennial simulate: " << sim.out;
    });
  }
  void SetUp() override { set_up_.Check(); }
  static void TearDownTestSuite() { delete dir_; }
  static std::filesystem::path Sortie() {
    for (const auto& entry : std::filesystem::directory_iterator(*dir_)) {
      if (entry.path().filename().string().starts_with("sortie_00")) return entry.path();
    }
    return {};
  }
  static testing::SuiteSetUp set_up_;
  static std::filesystem::path* dir_;
};
testing::SuiteSetUp MapBuildCli::set_up_;
std::filesystem::path* MapBuildCli::dir_ = nullptr;

TEST_F(MapBuildCli, BuildsAValidMapNearTheTrueLandmarks) {
  const std::filesystem::path sortie = Sortie();
  ASSERT_FALSE(sortie.empty());
  const std::filesystem::path map_path = *dir_ / "map.db";
  std::filesystem::remove(map_path);
  constexpr int kFrames = 60;
  const RunResult build = RunPerennial("map build --sortie " + sortie.string() +
                              " --poses ground-truth --out " + map_path.string() +
                              " --frames 0:" + std::to_string(kFrames));
  ASSERT_EQ(build.status, 0) << build.out;
  const nlohmann::json doc = nlohmann::json::parse(build.out);
  EXPECT_EQ(doc.at("vertices").get<int>(), kFrames);
  EXPECT_GT(doc.at("landmarks").get<int>(), 100);
  EXPECT_GE(doc.at("observations").get<int>(), 2 * doc.at("landmarks").get<int>());
  EXPECT_GE(doc.at("tracks").get<int>(), doc.at("landmarks").get<int>());
  ASSERT_TRUE(doc.at("rejected").contains("parallax"));

  const RunResult info = RunPerennial("map info " + map_path.string());
  ASSERT_EQ(info.status, 0);
  const nlohmann::json info_doc = nlohmann::json::parse(info.out);
  EXPECT_EQ(info_doc.at("landmarks"), doc.at("landmarks"));
  EXPECT_EQ(info_doc.at("observations"), doc.at("observations"));

  // Loading runs CheckInvariants.
  const map::MapStore store = map::MapStore::Open(map_path, map::OpenMode::kReadOnly);
  const map::Map m = store.Load();
  ASSERT_EQ(m.landmarks().size(), doc.at("landmarks").get<size_t>());

  // Evaluation against the simulator's truth: the world landmark of each observation's keypoint.
  io::McapReader reader = io::McapReader::Open(sortie);
  const auto associations =
      io::ReadTopic<msg::FeatureAssociations>(reader, "/ground_truth/associations");
  std::map<int64_t, const msg::FeatureAssociations*> by_stamp;
  for (const auto& a : associations) by_stamp[a.header.stamp_ns] = &a;
  std::map<map::VertexId, int64_t> stamp_of;
  for (const map::Vertex& v : m.vertices()) stamp_of[v.id] = v.stamp_ns;
  std::map<map::LandmarkId, std::map<int64_t, int>> votes;
  for (const map::Observation& o : m.observations()) {
    const msg::FeatureAssociations* a = by_stamp.at(stamp_of.at(o.vertex));
    for (const msg::CameraAssociations& c : a->cameras) {
      if (static_cast<int32_t>(c.camera_index) == o.camera.value()) {
        ++votes[o.landmark][c.landmark_ids.at(o.keypoint)];
      }
    }
  }
  const std::vector<Eigen::Vector3d> world = ReadWorldLandmarks(*dir_ / "landmarks.csv");
  // Depth error ~ range * (sigma_px / f) / parallax: the simulator's 0.6 px on 190 px fish-eyes
  // at the 1.5 degree minimum parallax gives sigma ~ 12 % of the range; 2 sigma of the worst case.
  const double kRelativeBound = 2.0 * (0.6 / 190.0) / (1.5 * 3.14159265 / 180.0);
  std::vector<double> relative_errors;
  size_t near = 0;
  std::set<int64_t> distinct;
  for (const map::Landmark& l : m.landmarks()) {
    int best = 0;
    int64_t id = msg::CameraAssociations::kClutterLandmark;
    for (const auto& [candidate, count] : votes[l.id]) {
      if (count > best) {
        best = count;
        id = candidate;
      }
    }
    if (id < 0) continue;
    distinct.insert(id);
    const double error = (l.position_in_map - world.at(static_cast<size_t>(id))).norm();
    double range = 1e9;
    for (const map::Vertex& v : m.vertices()) {
      range = std::min(range, (v.map_from_body.translation - l.position_in_map).norm());
    }
    relative_errors.push_back(error / range);
    if (error < kRelativeBound * range) ++near;
  }
  ASSERT_FALSE(relative_errors.empty());
  std::nth_element(relative_errors.begin(), relative_errors.begin() + relative_errors.size() / 2,
                   relative_errors.end());
  const double median = relative_errors[relative_errors.size() / 2];
  // Most landmarks are seen over far more than the minimum parallax: a few percent of the range.
  EXPECT_LT(median, 0.03);
  EXPECT_GE(near, 0.95 * static_cast<double>(m.landmarks().size()))
      << near << " of " << m.landmarks().size();
  std::printf("map build on %d frames: %zu landmarks, %zu within %.3f x range of their world "
              "landmark, median relative error %.4f, %zu distinct world landmarks\n",
              kFrames, m.landmarks().size(), near, kRelativeBound, median, distinct.size());
}

TEST_F(MapBuildCli, RejectsBadArguments) {
  const std::filesystem::path sortie = Sortie();
  const std::filesystem::path map_path = *dir_ / "bad.db";
  std::filesystem::remove(map_path);
  EXPECT_NE(RunPerennial("map build --sortie " + sortie.string() + " --poses odometry --out " +
                map_path.string()).status, 0);
  EXPECT_NE(RunPerennial("map build --sortie " + sortie.string() + " --out " + map_path.string() +
                " --frames 1:x").status, 0);
  EXPECT_NE(RunPerennial("map build --sortie " + (*dir_ / "missing.mcap").string() + " --out " +
                map_path.string()).status, 0);
  EXPECT_FALSE(std::filesystem::exists(map_path));
}

}  // namespace
}  // namespace perennial::mapping
