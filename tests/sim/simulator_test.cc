#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iostream>
#include <map>
#include <set>
#include <sstream>
#include <unordered_set>

#include "perennial/common/error.h"
#include "perennial/io/recording.h"
#include "perennial/msg/messages_sim.h"
#include "perennial/sim/simulator.h"
#include "perennial/testing/data.h"
#include "perennial/testing/mcap_js.h"
#include "perennial/testing/suite_set_up.h"

namespace perennial::sim {
namespace {

namespace fs = std::filesystem;

std::string ReadAll(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

struct Sortie {
  std::vector<msg::FeatureFrame> frames;
  std::vector<msg::FeatureAssociations> associations;
  std::vector<msg::PoseStamped> poses;
  std::vector<msg::WheelOdometry> odometry;
  std::vector<msg::RigDescription> rig;
  std::vector<msg::PoseStamped> gnss;
  std::vector<msg::PoseStamped> reference;
};

Sortie ReadSortie(const fs::path& path) {
  io::McapReader reader = io::McapReader::Open(path);
  EXPECT_TRUE(reader.status().indexed) << path << ": " << reader.status().message;
  EXPECT_FALSE(reader.status().damaged) << path << ": " << reader.status().message;
  Sortie s;
  s.frames = io::ReadTopic<msg::FeatureFrame>(reader, io::topics::kFeatures);
  s.associations = io::ReadTopic<msg::FeatureAssociations>(reader, io::topics::kGroundTruthAssociations);
  s.poses = io::ReadTopic<msg::PoseStamped>(reader, io::topics::kGroundTruthPose);
  s.odometry = io::ReadTopic<msg::WheelOdometry>(reader, io::topics::kWheelOdometry);
  s.rig = io::ReadTopic<msg::RigDescription>(reader, io::topics::kRig);
  s.gnss = io::ReadTopic<msg::PoseStamped>(reader, io::topics::kGnssFix);
  s.reference = io::ReadTopic<msg::PoseStamped>(reader, io::topics::kReferencePose);
  return s;
}

// The quick scenario is generated once for the whole suite (it takes about a second); if that
// throws or fails, every test of the suite fails with its error (testing::SuiteSetUp).
class QuickScenario : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(fs::temp_directory_path() / ("perennial_sim_quick_" + std::to_string(::getpid())));
    set_up_.Run([] {
      fs::remove_all(*dir_);
      SimulateOptions options;
      options.show_progress = false;
      options.sync_files = false;
      summary_ = new SimulationSummary(Simulate(LoadScenario("quick"), 7, *dir_ / "a", options));
      sorties_ = new std::vector<Sortie>();
      for (const SortieSummary& s : summary_->sorties) sorties_->push_back(ReadSortie(*dir_ / "a" / s.file));
    });
  }
  void SetUp() override { set_up_.Check(); }
  static void TearDownTestSuite() {
    fs::remove_all(*dir_);
    delete dir_;
    delete summary_;
    delete sorties_;
  }

  static testing::SuiteSetUp set_up_;
  static fs::path* dir_;
  static SimulationSummary* summary_;
  static std::vector<Sortie>* sorties_;
};
testing::SuiteSetUp QuickScenario::set_up_;
fs::path* QuickScenario::dir_ = nullptr;
SimulationSummary* QuickScenario::summary_ = nullptr;
std::vector<Sortie>* QuickScenario::sorties_ = nullptr;

TEST_F(QuickScenario, SameSeedGivesIdenticalBytesAndAnotherSeedDoesNot) {
  SimulateOptions options;
  options.show_progress = false;
  options.sync_files = false;
  Simulate(LoadScenario("quick"), 7, *dir_ / "b", options);
  Simulate(LoadScenario("quick"), 8, *dir_ / "c", options);
  std::set<std::string> names;
  for (const auto& entry : fs::directory_iterator(*dir_ / "a")) names.insert(entry.path().filename().string());
  std::set<std::string> names_b;
  for (const auto& entry : fs::directory_iterator(*dir_ / "b")) names_b.insert(entry.path().filename().string());
  ASSERT_EQ(names, names_b);
  EXPECT_EQ(names.size(), summary_->sorties.size() + 3);  // + manifest, world, landmarks
  for (const std::string& name : names) {
    EXPECT_TRUE(ReadAll(*dir_ / "a" / name) == ReadAll(*dir_ / "b" / name)) << name << " differs";
  }
  const std::string first = summary_->sorties[0].file;
  EXPECT_FALSE(ReadAll(*dir_ / "a" / first) == ReadAll(*dir_ / "c" / first));
  EXPECT_FALSE(ReadAll(*dir_ / "a" / "landmarks.csv") == ReadAll(*dir_ / "c" / "landmarks.csv"));
}

TEST_F(QuickScenario, ManifestListsTheSortiesInOrder) {
  const nlohmann::json m = nlohmann::json::parse(ReadAll(*dir_ / "a" / "manifest.json"));
  EXPECT_EQ(m["scenario"], "quick");
  ASSERT_EQ(m["sorties"].size(), 6u);
  int64_t previous = 0;
  for (size_t i = 0; i < m["sorties"].size(); ++i) {
    const nlohmann::json& s = m["sorties"][i];
    EXPECT_GT(s["start_stamp_ns"].get<int64_t>(), previous);
    previous = s["start_stamp_ns"].get<int64_t>();
    EXPECT_EQ(s["frame_count"].get<size_t>(), (*sorties_)[i].frames.size());
    EXPECT_TRUE(fs::exists(*dir_ / "a" / s["file"].get<std::string>()));
    // The route is about 120 m less the corner; the vehicle weaves by centimetres around it.
    EXPECT_NEAR(s["length_m"].get<double>(), summary_->route_length_m, 3.0);
    EXPECT_TRUE(s["condition"].contains("daylight"));
  }
  EXPECT_EQ(m["world"]["landmarks"].get<uint64_t>(), summary_->landmark_count);
}

TEST_F(QuickScenario, EverySortieIsAValidRecordingOfTheRig) {
  const Scenario sc = LoadScenario("quick");
  for (const Sortie& s : *sorties_) {
    ASSERT_EQ(s.rig.size(), 1u);
    ASSERT_EQ(s.rig[0].cameras.size(), 4u);
    for (const msg::CameraDescription& c : s.rig[0].cameras) {
      EXPECT_EQ(c.model, msg::CameraModel::kEquidistant);
      EXPECT_EQ(c.width, 640u);
      EXPECT_EQ(c.height, 400u);
      EXPECT_DOUBLE_EQ(c.rate_hz, 12.5);
    }
    ASSERT_FALSE(s.frames.empty());
    ASSERT_EQ(s.associations.size(), s.frames.size());
    ASSERT_EQ(s.poses.size(), s.frames.size());
    for (size_t k = 0; k < s.frames.size(); ++k) {
      msg::CheckParallel(s.frames[k], s.associations[k]);
      EXPECT_EQ(s.poses[k].header.stamp_ns, s.frames[k].header.stamp_ns);
      if (k > 0) {
        EXPECT_EQ(s.frames[k].header.stamp_ns - s.frames[k - 1].header.stamp_ns, 80000000);
      }
      for (const msg::CameraFeatures& c : s.frames[k].cameras) {
        EXPECT_LE(c.count(), static_cast<size_t>(sc.camera.max_keypoints));
        EXPECT_EQ(c.descriptor_bytes, 64u);
      }
    }
    // 50 Hz odometry over the sortie: one increment per 20 ms after the first stamp.
    const double duration_s = 1e-9 * static_cast<double>(s.frames.back().header.stamp_ns - s.frames[0].header.stamp_ns);
    EXPECT_NEAR(static_cast<double>(s.odometry.size()), duration_s * 50.0, 1.0);
  }
}

// The reference TypeScript reader (as Foxglove uses it) opens the first sortie and decodes every
// message with the IDL schema the file carries, seeing the same frames as our reader.
TEST_F(QuickScenario, TheReferenceReaderDecodesASortie) {
  const testing::McapJsTool tool = testing::FindMcapJsTool();
  if (!tool.missing.empty()) GTEST_SKIP() << tool.missing;
  const fs::path file = *dir_ / "a" / summary_->sorties.at(0).file;
  const nlohmann::json doc = testing::DumpWithReferenceReader(tool, file);
  ASSERT_FALSE(doc.is_null());
  const Sortie& ours = sorties_->at(0);
  const size_t total = ours.frames.size() + ours.associations.size() + ours.poses.size() +
                       ours.odometry.size() + ours.rig.size() + ours.gnss.size() + ours.reference.size();
  const nlohmann::json& messages = doc["indexed"]["messages"];
  ASSERT_EQ(messages.size(), total);
  size_t frame = 0;
  for (const nlohmann::json& m : messages) {
    ASSERT_TRUE(m.contains("decoded")) << m["topic"];
    if (m["topic"] != io::topics::kFeatures) continue;
    const msg::FeatureFrame& want = ours.frames.at(frame++);
    const nlohmann::json& d = m["decoded"];
    EXPECT_EQ(d["header"]["stamp_ns"], std::to_string(want.header.stamp_ns));
    EXPECT_EQ(d["frame_index"], std::to_string(want.frame_index));
    ASSERT_EQ(d["cameras"].size(), want.cameras.size());
    for (size_t c = 0; c < want.cameras.size(); ++c) {
      EXPECT_EQ(d["cameras"][c]["x"].size(), want.cameras[c].count());
      EXPECT_EQ(d["cameras"][c]["descriptors"], nlohmann::json(want.cameras[c].descriptors));
    }
  }
  EXPECT_EQ(frame, ours.frames.size());
}

// Keypoints lie where their landmark projects, up to the pixel noise: checks poses, rig and
// associations against each other through the reference camera model.
TEST_F(QuickScenario, LandmarkKeypointsReprojectWithinThePixelNoise) {
  std::vector<Eigen::Vector3d> landmarks;
  {
    std::ifstream in(*dir_ / "a" / "landmarks.csv");
    std::string line;
    std::getline(in, line);
    while (std::getline(in, line)) {
      std::stringstream row(line);
      std::string id, kind, x, y, z;
      std::getline(row, id, ',');
      std::getline(row, kind, ',');
      std::getline(row, x, ',');
      std::getline(row, y, ',');
      std::getline(row, z, ',');
      landmarks.emplace_back(std::stod(x), std::stod(y), std::stod(z));
    }
  }
  ASSERT_EQ(landmarks.size(), summary_->landmark_count);
  // Through the rig the simulator projects through (the recorded one is off by the calibration
  // error, asserted below).
  const geometry::CameraRig rig = TrueRig(LoadScenario("quick"), 7);
  const geometry::CameraRig recorded = MakeRig(LoadScenario("quick").camera);
  const Sortie& noon = (*sorties_)[0];
  double sum2 = 0.0, recorded_sum2 = 0.0;
  size_t n = 0;
  for (size_t k = 0; k < noon.frames.size(); ++k) {
    const geometry::Rigid3d world_from_body(noon.poses[k].pose.orientation, noon.poses[k].pose.position);
    for (size_t c = 0; c < noon.frames[k].cameras.size(); ++c) {
      const msg::CameraFeatures& f = noon.frames[k].cameras[c];
      const geometry::Rigid3d camera_from_world =
          (world_from_body * rig.at(f.camera_index).body_from_camera).Inverse();
      for (size_t i = 0; i < f.count(); ++i) {
        const int64_t id = noon.associations[k].cameras[c].landmark_ids[i];
        if (id < 0) continue;
        const geometry::Projection p =
            rig.at(f.camera_index).camera.Project(camera_from_world * landmarks[static_cast<size_t>(id)]);
        ASSERT_NE(p.status, geometry::ProjectionStatus::kBehindCamera);
        sum2 += (p.pixel - Eigen::Vector2d(f.x[i], f.y[i])).squaredNorm();
        const geometry::Projection q = recorded.at(f.camera_index).camera.Project(
            (world_from_body * recorded.at(f.camera_index).body_from_camera).Inverse() *
            landmarks[static_cast<size_t>(id)]);
        recorded_sum2 += (q.pixel - Eigen::Vector2d(f.x[i], f.y[i])).squaredNorm();
        ++n;
      }
    }
  }
  ASSERT_GT(n, 1000u);
  // Per-axis noise 0.6 px by day gives an RMS 2D residual of 0.6 * sqrt(2) = 0.85 px; the
  // landmarks.csv positions are rounded to millimetres (a few hundredths of a pixel at 1 m).
  const double rms = std::sqrt(sum2 / static_cast<double>(n));
  EXPECT_NEAR(rms, 0.6 * std::sqrt(2.0), 0.1);
  // Through the recorded rig the keypoints are also off by the calibration error: ~0.1 degree a
  // camera axis is ~0.3 px at 190 px focal length, which adds to the noise.
  EXPECT_GT(std::sqrt(recorded_sum2 / static_cast<double>(n)), rms + 0.02);
}

// Each sortie records the receiver's fixes (at gnss.rate_hz, less its outages) and a reference pose
// at every ground-truth stamp, off the truth by the reference's smooth error; sim/gnss.h's models
// are asserted in gnss_test.cc. The other topics do not depend on them.
TEST_F(QuickScenario, SortiesRecordGnssFixesAndAReferenceTrajectoryOffTheTruth) {
  const Scenario sc = LoadScenario("quick");
  size_t fixes = 0, slots = 0;
  for (const Sortie& s : *sorties_) {
    ASSERT_FALSE(s.poses.empty());
    ASSERT_EQ(s.reference.size(), s.poses.size());
    double max_axis = 0.0, sum2 = 0.0;
    for (size_t i = 0; i < s.poses.size(); ++i) {
      ASSERT_EQ(s.reference[i].header.stamp_ns, s.poses[i].header.stamp_ns);
      const Eigen::Vector3d e = s.reference[i].pose.position - s.poses[i].pose.position;
      max_axis = std::max(max_axis, e.cwiseAbs().maxCoeff());
      sum2 += e.squaredNorm();
    }
    // Bounded by 2.45 sigma per axis (three unit-variance sinusoids), and not the truth.
    EXPECT_LE(max_axis, 3.0 * std::sqrt(2.0 / 3.0) * sc.reference.position_std_m + 1e-9);
    EXPECT_GT(std::sqrt(sum2 / static_cast<double>(s.poses.size())), 0.01);
    const int64_t start = s.poses.front().header.stamp_ns;
    const int64_t period = static_cast<int64_t>(std::llround(1e9 / sc.gnss.rate_hz));
    slots += static_cast<size_t>((s.poses.back().header.stamp_ns - start) / period) + 1;
    for (const msg::PoseStamped& fix : s.gnss) {
      EXPECT_EQ(fix.child_frame_id, msg::kGnssFrame);
      EXPECT_EQ((fix.header.stamp_ns - start) % period, 0) << "a fix off the receiver's clock";
      ++fixes;
    }
  }
  // Some fixes are missing (outages cover about 12 % of the time) but most come.
  EXPECT_LT(fixes, slots);
  EXPECT_GT(fixes, slots / 2);

  Scenario other = sc;
  other.gnss.outages_per_min = 0.0;
  other.gnss.bias_std_m = 5.0;
  other.reference.position_std_m = 0.0;
  SimulateOptions options;
  options.show_progress = false;
  options.sync_files = false;
  const SimulationSummary summary = Simulate(other, 7, *dir_ / "gnss", options);
  const Sortie s = ReadSortie(*dir_ / "gnss" / summary.sorties[0].file);
  const Sortie& a = (*sorties_)[0];
  EXPECT_TRUE(s.frames == a.frames);
  EXPECT_TRUE(s.poses == a.poses);
  EXPECT_TRUE(s.odometry == a.odometry);
  EXPECT_GE(s.gnss.size(), a.gnss.size());  // no outage now
  for (size_t i = 0; i < s.poses.size(); ++i) {
    EXPECT_LT((s.reference[i].pose.position - s.poses[i].pose.position).norm(), 1e-12);
  }
}

// The true rig is off the recorded one by the documented calibration error: per camera axis a
// translation of standard deviation calibration_error_mm and a rotation of calibration_error_deg,
// fixed per (seed, vehicle). Over 300 seeds x 4 cameras x 3 axes = 3600 draws the sample standard
// deviation has a relative standard error of 1 / sqrt(2 x 3600) = 1.2 %; 6 % is five of them.
TEST(Calibration, TheTrueRigIsOffTheRecordedOneByTheCalibrationError) {
  const Scenario sc = LoadScenario("quick");
  const geometry::CameraRig recorded = MakeRig(sc.camera);
  double t2 = 0.0, w2 = 0.0;
  int draws = 0;
  for (std::uint64_t seed = 1; seed <= 300; ++seed) {
    const geometry::CameraRig truth = TrueRig(sc, seed);
    ASSERT_EQ(truth.size(), recorded.size());
    for (size_t c = 0; c < truth.size(); ++c) {
      const geometry::Rigid3d error = recorded.at(c).body_from_camera.Inverse() * truth.at(c).body_from_camera;
      const Eigen::AngleAxisd aa(error.rotation);
      const Eigen::Vector3d w = aa.angle() * aa.axis();
      t2 += error.translation.squaredNorm();
      w2 += w.squaredNorm();
      draws += 3;
    }
  }
  EXPECT_NEAR(std::sqrt(t2 / draws) * 1e3, sc.camera.calibration_error_mm, 0.06 * sc.camera.calibration_error_mm);
  EXPECT_NEAR(std::sqrt(w2 / draws) * 180.0 / M_PI, sc.camera.calibration_error_deg,
              0.06 * sc.camera.calibration_error_deg);
  // Fixed per vehicle: the same seed and vehicle give the same rig, another vehicle another one;
  // no error gives the recorded rig.
  EXPECT_EQ(TrueRig(sc, 5).at(0).body_from_camera.translation, TrueRig(sc, 5).at(0).body_from_camera.translation);
  Scenario other = sc;
  other.vehicle.id = "another";
  EXPECT_NE(TrueRig(other, 5).at(0).body_from_camera.translation, TrueRig(sc, 5).at(0).body_from_camera.translation);
  Scenario exact = sc;
  exact.camera.calibration_error_mm = 0.0;
  exact.camera.calibration_error_deg = 0.0;
  for (size_t c = 0; c < recorded.size(); ++c) {
    EXPECT_TRUE(TrueRig(exact, 5).at(c).body_from_camera.translation.isApprox(recorded.at(c).body_from_camera.translation));
    EXPECT_LT(TrueRig(exact, 5).at(c).body_from_camera.rotation.angularDistance(recorded.at(c).body_from_camera.rotation), 1e-12);
  }
}

// The per-observation descriptor noise, asserted on the descriptors themselves: two observations
// of one landmark in one sortie (one condition, so one condition descriptor) are two independent
// noisy copies of it. By day each flips about 512 p bits, p = descriptor_noise (0.03) x (1 +
// distance / range), so p is in [0.03, 0.06] and two copies differ in about 2 x 512 p (1 - p):
// 30 to 58 bits. Without the noise they would be equal; a clutter keypoint is unrelated (~256).
TEST_F(QuickScenario, TwoObservationsOfALandmarkDifferByTheDescriptorNoise) {
  const Sortie& noon = (*sorties_)[0];
  std::map<int64_t, std::vector<uint8_t>> first;
  std::vector<int> same, clutter;
  std::vector<uint8_t> a_clutter;
  const auto hamming = [](const uint8_t* a, const uint8_t* b, size_t bytes) {
    int bits = 0;
    for (size_t i = 0; i < bytes; ++i) bits += __builtin_popcount(static_cast<unsigned>(a[i] ^ b[i]));
    return bits;
  };
  for (size_t k = 0; k < noon.frames.size(); ++k) {
    for (size_t c = 0; c < noon.frames[k].cameras.size(); ++c) {
      const msg::CameraFeatures& f = noon.frames[k].cameras[c];
      ASSERT_EQ(f.descriptor_bytes, 64u);
      for (size_t i = 0; i < f.count(); ++i) {
        const uint8_t* d = f.descriptors.data() + i * f.descriptor_bytes;
        const int64_t id = noon.associations[k].cameras[c].landmark_ids[i];
        if (id < 0) {
          if (a_clutter.empty()) {
            a_clutter.assign(d, d + f.descriptor_bytes);
          } else if (clutter.size() < 2000) {
            clutter.push_back(hamming(d, a_clutter.data(), f.descriptor_bytes));
          }
          continue;
        }
        const auto [it, inserted] = first.try_emplace(id, d, d + f.descriptor_bytes);
        if (!inserted) same.push_back(hamming(d, it->second.data(), f.descriptor_bytes));
      }
    }
  }
  ASSERT_GT(same.size(), 1000u);
  ASSERT_GT(clutter.size(), 100u);
  const auto median = [](std::vector<int> v) {
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
    return v[v.size() / 2];
  };
  const int noise = median(same), unrelated = median(clutter);
  std::cout << "two observations of one landmark: median " << noise << " bits apart; clutter: " << unrelated << "\n";
  // The bounds of the model above, widened by two bits for the sampling of the flip counts.
  EXPECT_GE(noise, 28);
  EXPECT_LE(noise, 60);
  EXPECT_NEAR(unrelated, 256, 16);  // 512 fair bits: sd 11
  EXPECT_EQ(std::count(same.begin(), same.end(), 0), 0) << "a noise-free observation";
}

// Landmarks observed in a sortie, and its landmark and total keypoint counts.
struct Observed {
  std::unordered_set<int64_t> landmarks;
  size_t landmark_keypoints = 0;
  size_t keypoints = 0;
};
Observed Observe(const Sortie& s) {
  Observed o;
  for (const msg::FeatureAssociations& a : s.associations) {
    for (const msg::CameraAssociations& c : a.cameras) {
      for (int64_t id : c.landmark_ids) {
        ++o.keypoints;
        if (id < 0) continue;
        o.landmarks.insert(id);
        ++o.landmark_keypoints;
      }
    }
  }
  return o;
}

// The quick traversals are 11:48, 12:30, 16:45, 17:15 and 18:30 of one November day: each
// further from the first in appearance (daylight falls from 16:30 and is gone by 18:00).
TEST_F(QuickScenario, SharedLandmarksFallAsConditionsMoveApart) {
  std::vector<Observed> obs;
  for (const Sortie& s : *sorties_) obs.push_back(Observe(s));
  const auto shared = [&](size_t a, size_t b) {
    size_t n = 0;
    for (const msg::FeatureAssociations& f : (*sorties_)[b].associations) {
      for (const msg::CameraAssociations& c : f.cameras) {
        for (int64_t id : c.landmark_ids) n += (id >= 0 && obs[a].landmarks.contains(id)) ? 1 : 0;
      }
    }
    return static_cast<double>(n) / static_cast<double>(obs[b].keypoints);
  };
  const double near = shared(0, 1), dusk = shared(0, 2), late_dusk = shared(0, 3), night = shared(0, 4);
  // Margins: with thousands of keypoints per sortie, sampling noise on these fractions is about
  // 1 %, well under the 5 % steps required here.
  std::cout << "shared with 11:48: 12:30 " << near << ", 16:45 " << dusk << ", 17:15 " << late_dusk
            << ", 18:30 " << night << "\n";
  EXPECT_GT(near, dusk + 0.05) << near << " " << dusk;
  EXPECT_GT(dusk, late_dusk + 0.05) << dusk << " " << late_dusk;
  EXPECT_GT(late_dusk, night + 0.05) << late_dusk << " " << night;
  // Night frames carry far fewer landmark keypoints than day frames.
  const double day_per_frame = static_cast<double>(obs[0].landmark_keypoints) / (*sorties_)[0].frames.size();
  const double night_per_frame = static_cast<double>(obs[4].landmark_keypoints) / (*sorties_)[4].frames.size();
  EXPECT_LT(night_per_frame, 0.3 * day_per_frame) << night_per_frame << " vs " << day_per_frame;
  EXPECT_GT(night_per_frame, 0.0);  // night leaves few landmarks, not none (lamps, lit texture)
}

TEST(Simulate, AFailedRunLeavesNoManifest) {
  const fs::path dir = perennial::testing::TempDir("sim_fail");
  std::ofstream(dir / "manifest.json") << "{\"stale\": true}\n";
  // A folder where the second sortie must go makes its final rename fail.
  const Scenario sc = LoadScenario("quick");
  char name[64];
  std::snprintf(name, sizeof(name), "sortie_01_%sT%c%c-%c%c.mcap", sc.traversals[1].date.c_str(),
                sc.traversals[1].time[0], sc.traversals[1].time[1], sc.traversals[1].time[3],
                sc.traversals[1].time[4]);
  fs::create_directories(dir / name / "occupied");
  SimulateOptions options;
  options.show_progress = false;
  options.sync_files = false;
  EXPECT_THROW(Simulate(sc, 7, dir, options), std::exception);
  EXPECT_FALSE(fs::exists(dir / "manifest.json"));
  fs::remove_all(dir);
}

}  // namespace
}  // namespace perennial::sim
