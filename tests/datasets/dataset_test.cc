// Dataset importers on the real EuRoC V1_01 and KITTI 07 excerpts, and their bad-input errors.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <fstream>
#include <opencv2/imgcodecs.hpp>

#include "perennial/common/error.h"
#include "perennial/datasets/dataset.h"
#include "perennial/io/recording.h"
#include "perennial/testing/data.h"

namespace perennial::datasets {
namespace {

namespace fs = std::filesystem;
using io::McapCompression;
using io::McapReader;
using io::ReadTopic;
namespace topics = io::topics;

size_t CountDataLines(const fs::path& path) {
  std::ifstream in(path);
  size_t n = 0;
  for (std::string line; std::getline(in, line);) {
    if (!line.empty() && line[0] != '#') ++n;
  }
  return n;
}

size_t CountPngs(const fs::path& dir) {
  size_t n = 0;
  for (const auto& entry : fs::directory_iterator(dir)) n += entry.path().extension() == ".png";
  return n;
}

// A writable copy of a dataset folder (the shared data is read-only), for damaging it.
fs::path CopyDataset(const fs::path& from, const std::string& name) {
  const fs::path to = testing::TempDir(name) / from.filename();
  fs::copy(from, to, fs::copy_options::recursive);
  for (const auto& entry : fs::recursive_directory_iterator(to)) {
    fs::permissions(entry.path(), fs::perms::owner_write, fs::perm_options::add);
  }
  fs::permissions(to, fs::perms::owner_write, fs::perm_options::add);
  return to;
}

TEST(DatasetImport, EurocRecordsEveryStreamWithItsCalibration) {
  PERENNIAL_REQUIRE_DATA(dir, "euroc_v101");
  const fs::path out = testing::TempDir("euroc") / "v101.mcap";
  DatasetImportOptions options;
  options.show_progress = false;
  const DatasetImportSummary summary = ImportEuroc(dir, out, options);

  // The excerpt keeps cam1's data.csv longer than its images: what is absent is counted, not read.
  const size_t cam0 = CountPngs(dir / "mav0/cam0/data");
  const size_t cam1 = CountPngs(dir / "mav0/cam1/data");
  EXPECT_EQ(summary.images, cam0 + cam1);
  EXPECT_EQ(summary.images + summary.missing_images,
            CountDataLines(dir / "mav0/cam0/data.csv") + CountDataLines(dir / "mav0/cam1/data.csv"));
  EXPECT_EQ(summary.imu, CountDataLines(dir / "mav0/imu0/data.csv"));
  EXPECT_EQ(summary.ground_truth, CountDataLines(dir / "groundtruth_tum.txt"));
  EXPECT_EQ(summary.cameras, (std::vector<std::string>{"cam0", "cam1"}));

  McapReader reader = McapReader::Open(out);
  EXPECT_TRUE(reader.status().indexed);
  const auto rigs = ReadTopic<msg::RigDescription>(reader, topics::kRig);
  ASSERT_EQ(rigs.size(), 1u);
  const msg::CameraDescription& c0 = rigs[0].cameras.at(0);
  // Values exactly as written in mav0/cam0/sensor.yaml.
  EXPECT_EQ(c0.model, msg::CameraModel::kPinholeRadtan);
  EXPECT_EQ(c0.width, 752u);
  EXPECT_EQ(c0.height, 480u);
  EXPECT_EQ(c0.intrinsics, (std::vector<double>{458.654, 457.296, 367.215, 248.375}));
  EXPECT_EQ(c0.distortion, (std::vector<double>{-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05}));
  // T_BS translation; the rotation is re-orthonormalized, so compare the translation exactly only.
  EXPECT_EQ(c0.body_from_camera.position, Eigen::Vector3d(-0.0216401454975, -0.064676986768, 0.00981073058949));

  const auto images = ReadTopic<msg::Image>(reader, topics::CameraImage("cam0"));
  ASSERT_EQ(images.size(), cam0);
  // Pixels are the decoded PNG, bit for bit.
  const cv::Mat png = cv::imread((dir / "mav0/cam0/data" / (std::to_string(images[0].header.stamp_ns) + ".png")).string(),
                                 cv::IMREAD_UNCHANGED);
  ASSERT_FALSE(png.empty());
  ASSERT_EQ(images[0].encoding, "mono8");
  EXPECT_EQ(0, std::memcmp(png.data, images[0].data.data(), images[0].data.size()));
  const auto truth = ReadTopic<msg::PoseStamped>(reader, topics::kGroundTruthPose);
  EXPECT_EQ(truth.size(), summary.ground_truth);
}

TEST(DatasetImport, KittiRecordsImagesCalibrationAndGroundTruth) {
  PERENNIAL_REQUIRE_DATA(dir, "kitti07");
  const fs::path out = testing::TempDir("kitti") / "07.mcap";
  DatasetImportOptions options;
  options.show_progress = false;
  options.compression = McapCompression::kLz4;
  const DatasetImportSummary summary = ImportKitti(dir, out, options);
  const size_t frames = CountDataLines(dir / "times.txt");
  EXPECT_EQ(summary.images, frames);  // image_0 only in this excerpt
  EXPECT_EQ(summary.ground_truth, frames);

  McapReader reader = McapReader::Open(out);
  const auto rigs = ReadTopic<msg::RigDescription>(reader, topics::kRig);
  ASSERT_EQ(rigs.size(), 1u);
  const msg::CameraDescription& c0 = rigs[0].cameras.at(0);
  EXPECT_EQ(c0.model, msg::CameraModel::kPinhole);
  // P0 of calib.txt: fx = fy = 707.0912, cx = 601.8873, cy = 183.1104.
  EXPECT_EQ(c0.intrinsics, (std::vector<double>{707.0912, 707.0912, 601.8873, 183.1104}));
  EXPECT_EQ(c0.width, 1226u);
  EXPECT_EQ(c0.height, 370u);
  // The rate is the inverse of the median interval of times.txt (about 0.104 s in this sequence):
  // it lies between the inverses of the shortest and longest interval.
  {
    std::ifstream in(dir / "times.txt");
    std::vector<double> t;
    for (double v; in >> v;) t.push_back(v);
    double lo = 1e9, hi = 0.0;
    for (size_t i = 1; i < t.size(); ++i) {
      lo = std::min(lo, t[i] - t[i - 1]);
      hi = std::max(hi, t[i] - t[i - 1]);
    }
    EXPECT_GE(c0.rate_hz, 1.0 / hi);
    EXPECT_LE(c0.rate_hz, 1.0 / lo);
  }
  const auto truth = ReadTopic<msg::PoseStamped>(reader, topics::kGroundTruthPose);
  ASSERT_EQ(truth.size(), frames);
  // poses.txt row 2 (frame 1): translation (-0.004596714, -0.002001524, 0.09154274).
  EXPECT_NEAR(truth[1].pose.position.x(), -0.004596714, 1e-12);
  EXPECT_NEAR(truth[1].pose.position.z(), 0.09154274, 1e-12);
}

TEST(DatasetImport, MissingCalibrationIsNamed) {
  PERENNIAL_REQUIRE_DATA(dir, "euroc_v101");
  const fs::path copy = CopyDataset(dir, "euroc_nocalib");
  fs::remove(copy / "mav0/cam1/sensor.yaml");
  const fs::path out = copy.parent_path() / "out.mcap";
  DatasetImportOptions options;
  options.show_progress = false;
  try {
    ImportEuroc(copy, out, options);
    FAIL() << "import without calibration succeeded";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("cam1/sensor.yaml"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(out));
  EXPECT_FALSE(fs::exists(out.string() + ".tmp"));
}

TEST(DatasetImport, ImageThatDoesNotDecodeIsNamed) {
  PERENNIAL_REQUIRE_DATA(dir, "kitti07");
  const fs::path copy = CopyDataset(dir, "kitti_badpng");
  std::ofstream(copy / "image_0/000003.png", std::ios::trunc) << "not a png";
  const fs::path out = copy.parent_path() / "out.mcap";
  DatasetImportOptions options;
  options.show_progress = false;
  try {
    ImportKitti(copy, out, options);
    FAIL() << "import with a broken image succeeded";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("000003.png"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(out));
  EXPECT_FALSE(fs::exists(out.string() + ".tmp"));
}

TEST(DatasetImport, MalformedTimesLineNamesTheLine) {
  PERENNIAL_REQUIRE_DATA(dir, "kitti07");
  const fs::path copy = CopyDataset(dir, "kitti_badtimes");
  {
    std::ofstream times(copy / "times.txt", std::ios::trunc);
    times << "0.0\n0.1\nabc\n";
  }
  DatasetImportOptions options;
  options.show_progress = false;
  try {
    ImportKitti(copy, copy.parent_path() / "out.mcap", options);
    FAIL() << "import with a malformed times.txt succeeded";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("times.txt:3"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace perennial::datasets
