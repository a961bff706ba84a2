#include "perennial/features/extractor.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <random>

#include "perennial/common/error.h"
#include "perennial/features/matching.h"
#include "perennial/testing/data.h"
#include "real_pairs.h"

namespace perennial::features {
namespace {

// Largest share of the keypoints that falls in one cell of a cols x rows grid over the image.
double LargestCellShare(const msg::CameraFeatures& f, int width, int height, int cols, int rows) {
  std::vector<int> count(static_cast<size_t>(cols * rows), 0);
  for (size_t i = 0; i < f.count(); ++i) {
    const int c = std::clamp(static_cast<int>(f.x[i] * cols / width), 0, cols - 1);
    const int r = std::clamp(static_cast<int>(f.y[i] * rows / height), 0, rows - 1);
    ++count[r * cols + c];
  }
  return static_cast<double>(*std::max_element(count.begin(), count.end())) /
         static_cast<double>(std::max<size_t>(1, f.count()));
}

int EmptyCells(const msg::CameraFeatures& f, int width, int height, int cols, int rows) {
  std::vector<int> count(static_cast<size_t>(cols * rows), 0);
  for (size_t i = 0; i < f.count(); ++i) {
    const int c = std::clamp(static_cast<int>(f.x[i] * cols / width), 0, cols - 1);
    const int r = std::clamp(static_cast<int>(f.y[i] * rows / height), 0, rows - 1);
    ++count[r * cols + c];
  }
  return static_cast<int>(std::count(count.begin(), count.end(), 0));
}

TEST(ExtractorOptions, RejectsBadValues) {
  std::string why;
  ExtractorOptions o;
  EXPECT_TRUE(o.Check(&why)) << why;
  o.max_keypoints = 0;
  EXPECT_FALSE(o.Check(&why));
  EXPECT_NE(why.find("max_keypoints"), std::string::npos);
  o = {};
  o.descriptor = Descriptor::kAkaze;
  EXPECT_FALSE(o.Check(&why));
  EXPECT_NE(why.find("akaze"), std::string::npos);
  EXPECT_THROW(FeatureExtractor{o}, InputError);
  EXPECT_THROW(ParseDetector("sift"), InputError);
  EXPECT_EQ(ParseDescriptor("brisk"), Descriptor::kBrisk);
}

TEST(FeatureExtractor, RejectsMalformedImage) {
  msg::Image image;
  image.width = 10;
  image.height = 10;
  image.step = 10;
  image.encoding = "mono8";
  image.data.resize(50);  // half an image
  FeatureExtractor extractor;
  EXPECT_THROW(extractor.Extract(image), InputError);
}

TEST(FeatureExtractor, FlatImageHasNoKeypoints) {
  msg::Image image;
  image.width = 200;
  image.height = 100;
  image.step = 200;
  image.encoding = "mono8";
  image.data.assign(200 * 100, 128);
  FeatureExtractor extractor;
  const msg::CameraFeatures f = extractor.Extract(image, 3);
  EXPECT_EQ(f.count(), 0u);
  EXPECT_EQ(f.camera_index, 3u);
  EXPECT_EQ(f.descriptor_bytes, 64u);
  EXPECT_NO_THROW(msg::Validate(f));
}

TEST(FeatureExtractor, KittiBudgetSpreadAndDeterminism) {
  PERENNIAL_REQUIRE_DATA(dir, "kitti07");
  const msg::Image image = ReadImageFile(dir / "image_0" / "000000.png");
  for (int budget : {100, 500}) {
    ExtractorOptions o;
    o.max_keypoints = budget;
    FeatureExtractor extractor(o);
    const msg::CameraFeatures f = extractor.Extract(image);
    EXPECT_NO_THROW(msg::Validate(f));
    // A textured 1226x370 street scene has far more than 500 FAST corners: the budget is reached.
    EXPECT_EQ(f.count(), static_cast<size_t>(budget));
    EXPECT_EQ(f.descriptors.size(), f.count() * 64);
    for (size_t i = 0; i < f.count(); ++i) {
      ASSERT_GE(f.x[i], -0.5f);
      ASSERT_LT(f.x[i], image.width - 0.5f);
      ASSERT_GE(f.y[i], -0.5f);
      ASSERT_LT(f.y[i], image.height - 0.5f);
    }
    EXPECT_EQ(extractor.Extract(image), f);
  }

  // Spreading against the same detector without it (one cell = strongest first): the grid must
  // lower the share of the busiest region and leave fewer regions of the image empty.
  ExtractorOptions spread;
  ExtractorOptions unspread;
  unspread.cell_size_px = 100000;
  const msg::CameraFeatures a = FeatureExtractor(spread).Extract(image);
  const msg::CameraFeatures b = FeatureExtractor(unspread).Extract(image);
  const int w = static_cast<int>(image.width);
  const int h = static_cast<int>(image.height);
  const double share_spread = LargestCellShare(a, w, h, 8, 4);
  const double share_unspread = LargestCellShare(b, w, h, 8, 4);
  std::printf("busiest region %.3f (unspread %.3f), empty regions %d (unspread %d)\n", share_spread,
              share_unspread, EmptyCells(a, w, h, 8, 4), EmptyCells(b, w, h, 8, 4));
  // Unspread, ORB's strongest corners crowd into the tree line (about a fifth of all keypoints in
  // one of the 32 regions, several regions empty); spread, the busiest region must hold clearly
  // less (at most 2/3 of it, measured 1/2), and most empty regions must fill (measured 17 -> 3;
  // the rest are corner regions where BRISK's pattern does not fit around a large keypoint).
  EXPECT_LT(share_spread, share_unspread * 2.0 / 3.0)
      << share_spread << " vs " << share_unspread;
  EXPECT_LE(EmptyCells(a, w, h, 8, 4), EmptyCells(b, w, h, 8, 4) / 4);
}

TEST(FeatureExtractor, ColourImageGivesTheSameFeaturesAsItsGrey) {
  PERENNIAL_REQUIRE_DATA(dir, "kitti07");
  const msg::Image grey = ReadImageFile(dir / "image_0" / "000010.png");
  msg::Image bgr = grey;
  bgr.encoding = "bgr8";
  bgr.step = grey.width * 3;
  bgr.data.resize(static_cast<size_t>(bgr.step) * bgr.height);
  for (size_t r = 0; r < grey.height; ++r) {
    for (size_t c = 0; c < grey.width; ++c) {
      for (int k = 0; k < 3; ++k) bgr.data[r * bgr.step + c * 3 + k] = grey.data[r * grey.step + c];
    }
  }
  FeatureExtractor extractor;
  EXPECT_EQ(extractor.Extract(bgr), extractor.Extract(grey));
}

TEST(FeatureExtractor, NordlandColourFramesGiveTheBudget) {
  PERENNIAL_REQUIRE_DATA(dir, "nordland");
  const msg::Image image = ReadImageFile(dir / "summer" / "images-00900.png");
  EXPECT_EQ(image.encoding, "bgr8");
  const msg::CameraFeatures f = FeatureExtractor().Extract(image);
  EXPECT_GT(f.count(), 0u);
  EXPECT_LE(f.count(), 500u);
}

TEST(ReadImageFile, MissingFileIsNotFound) {
  EXPECT_THROW(ReadImageFile("/nonexistent/image.png"), NotFoundError);
}

// Consecutive KITTI frames matched by brute force: the true relative pose must confirm most
// matches. The chance level is the fraction of random keypoint pairs that pass the same 2 px
// epipolar test (about 0.02 on these frames: the epipole is inside the image under forward
// motion). bench_features_choice measures 0.91 over 16 pairs; 0.75 leaves room for a change of
// detector parameters while a broken descriptor or matcher (near chance level) fails by far.
TEST(FeatureExtractor, KittiConsecutiveFramesMatchEpipolarConsistently) {
  PERENNIAL_REQUIRE_DATA(dir, "kitti07");
  FeatureExtractor extractor;
  for (int i : {0, 50, 100, 150}) {
    const testing::ImagePair pair = testing::KittiPair(dir, i, i + 1);
    const msg::CameraFeatures a = extractor.Extract(pair.a);
    const msg::CameraFeatures b = extractor.Extract(pair.b);
    const std::vector<Match> matches = MatchBruteForce(a.descriptors, b.descriptors, 64);
    ASSERT_GT(matches.size(), 100u) << pair.name;
    const double ratio = testing::InlierRatio(pair, a, b, matches, 2.0);

    std::mt19937 rng(1);
    std::vector<Match> random(2000);
    for (Match& m : random) {
      m.query = static_cast<uint32_t>(rng() % a.count());
      m.train = static_cast<uint32_t>(rng() % b.count());
    }
    const double chance = testing::InlierRatio(pair, a, b, random, 2.0);
    EXPECT_GT(ratio, 0.75) << pair.name;
    EXPECT_GT(ratio, 10.0 * chance) << pair.name << " chance " << chance;
  }
}

}  // namespace
}  // namespace perennial::features

namespace perennial::features {
namespace {

// The default budget is per rig: 500 a camera on four, 1000 on two, 2000 on one; an uneven split
// rounds up; keypoints_per_rig 0 keeps max_keypoints per image; a negative budget is refused.
TEST(FeatureExtractor, TheDefaultBudgetIsPerRigAndSplitOverItsCameras) {
  const ExtractorOptions defaults;
  EXPECT_EQ(defaults.keypoints_per_rig, kKeypointsPerRig);
  EXPECT_EQ(ForRig(defaults, 4).max_keypoints, 500);
  EXPECT_EQ(ForRig(defaults, 2).max_keypoints, 1000);
  EXPECT_EQ(ForRig(defaults, 1).max_keypoints, 2000);
  EXPECT_EQ(ForRig(defaults, 3).max_keypoints, 667);
  ExtractorOptions per_image;
  per_image.keypoints_per_rig = 0;
  per_image.max_keypoints = 300;
  EXPECT_EQ(ForRig(per_image, 4).max_keypoints, 300);
  ExtractorOptions tiny;
  tiny.keypoints_per_rig = 1;
  EXPECT_EQ(ForRig(tiny, 4).max_keypoints, 1);
  ExtractorOptions negative;
  negative.keypoints_per_rig = -1;
  std::string why;
  EXPECT_FALSE(negative.Check(&why));
  EXPECT_NE(why.find("keypoints_per_rig"), std::string::npos) << why;
}

}  // namespace
}  // namespace perennial::features
