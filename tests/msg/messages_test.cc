#include "perennial/msg/messages.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include "message_checks.h"
#include "perennial/common/error.h"
#include "perennial/msg/cdr.h"
#include "perennial/msg/messages_testing.h"

namespace perennial::msg {
namespace {

using ::testing::HasSubstr;
namespace ex = ::perennial::msg::testing;
using ex::Bytes;
using ex::ExpectEveryTruncationRejected;
using ex::ExpectRoundTrip;

TEST(Messages, RoundTripEveryType) {
  ExpectRoundTrip(ex::ExamplePoseStamped());
  ExpectRoundTrip(ex::ExampleImage(5, 3));
  ExpectRoundTrip(ex::ExampleImage(1, 1, 0));
  ExpectRoundTrip(ex::ExampleImu());
  ExpectRoundTrip(ex::ExampleWheelOdometry());
  ExpectRoundTrip(ex::ExampleCamera("cam0", CameraModel::kPinholeRadtan));
  ExpectRoundTrip(ex::ExampleRig("vehicle-1"));
  ExpectRoundTrip(ex::ExampleFeatureFrame(17));
  ExpectRoundTrip(ex::ExampleFeatureFrame(0));
  ExpectRoundTrip(ex::ExampleFeatureFrame(3).cameras[1]);
  ExpectRoundTrip(ex::ExampleMapVersion("map-a", 12));
}

TEST(Messages, EmptyOptionalFeatureColumnsStayEmpty) {
  const FeatureFrame frame = ex::ExampleFeatureFrame(4);
  ASSERT_TRUE(frame.cameras[1].size.empty());
  const FeatureFrame decoded = Decode<FeatureFrame>(Encode(frame));
  EXPECT_TRUE(decoded.cameras[1].size.empty());
  EXPECT_EQ(decoded.cameras[0].size.size(), 4u);
}

// These 68 bytes are what Cyclone DDS 0.10.2 returned from dds_takecdr for this sample of
// perennial_msg_MapVersion; tests/dds checks the same identity live for larger types.
TEST(Messages, MapVersionMatchesGoldenBytesFromCycloneDds) {
  MapVersion m;
  m.header.stamp_ns = 0x0102030405060708;
  m.header.frame_id = "w";
  m.map_id = "ab";
  m.version = 3;
  m.session_count = 2;
  m.vertex_count = 5;
  m.landmark_count = 9;
  m.change = "x";
  const Bytes golden = {
      0x00, 0x01, 0x00, 0x02,                          // CDR_LE, 2 bytes of end padding
      0x08, 0x07, 0x06, 0x05, 0x04, 0x03, 0x02, 0x01,  // header.stamp_ns
      0x02, 0x00, 0x00, 0x00, 0x77, 0x00, 0x00, 0x00,  // header.frame_id "w" + 2 pad
      0x03, 0x00, 0x00, 0x00, 0x61, 0x62, 0x00, 0x00,  // map_id "ab" + 1 pad (to 8)
      0x03, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,  // version
      0x02, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,  // session_count + 4 pad
      0x05, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,  // vertex_count
      0x09, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,  // landmark_count
      0x02, 0x00, 0x00, 0x00, 0x78, 0x00, 0x00, 0x00,  // change "x" + 2 end padding
  };
  EXPECT_EQ(Encode(m), golden);
  EXPECT_TRUE(Decode<MapVersion>(golden) == m);
}

TEST(Messages, ImuGoldenLayoutAlignsDoublesToEight) {
  Imu m;
  m.header.stamp_ns = -1;
  m.header.frame_id = "";
  m.vehicle_id = "v";
  m.angular_velocity = Eigen::Vector3d(1.0, 2.0, 3.0);
  m.linear_acceleration = Eigen::Vector3d(-1.0, 0.0, 0.5);
  Bytes expected = {0x00, 0x01, 0x00, 0x00,                           //
                    0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff,   // stamp_ns -1
                    0x01, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,   // "" + 3 pad
                    0x02, 0x00, 0x00, 0x00, 0x76, 0x00, 0x00, 0x00};  // "v" + 2 pad to 24
  for (double v : {1.0, 2.0, 3.0, -1.0, 0.0, 0.5}) {
    std::uint8_t raw[8];
    std::memcpy(raw, &v, 8);
    expected.insert(expected.end(), raw, raw + 8);
  }
  EXPECT_EQ(Encode(m), expected);
}

TEST(Messages, EveryTruncatedPrefixIsRejected) {
  ExpectEveryTruncationRejected(ex::ExamplePoseStamped());
  ExpectEveryTruncationRejected(ex::ExampleImage(4, 2));
  ExpectEveryTruncationRejected(ex::ExampleImu());
  ExpectEveryTruncationRejected(ex::ExampleWheelOdometry());
  ExpectEveryTruncationRejected(ex::ExampleRig("vehicle-1"));
  ExpectEveryTruncationRejected(ex::ExampleFeatureFrame(3));
  ExpectEveryTruncationRejected(ex::ExampleMapVersion("m", 1));
}

TEST(Messages, TrailingBytesAreRejected) {
  Bytes bytes = Encode(ex::ExampleImu());
  bytes.insert(bytes.end(), {0, 0, 0, 0});
  EXPECT_THROW(Decode<Imu>(bytes), InputError);
}

TEST(Messages, BytesOfAnotherTypeAreRejected) {
  // An Imu is 76 bytes of payload; read as a RigDescription its doubles become string lengths.
  EXPECT_THROW(Decode<RigDescription>(Encode(ex::ExampleImu())), InputError);
  EXPECT_THROW(Decode<Imu>(Encode(ex::ExampleMapVersion("m", 1))), InputError);
}

// Builds an Image's bytes field by field so that a test can break one of them.
Bytes ImageBytes(std::uint32_t width, std::uint32_t height, std::uint32_t step,
                 std::uint32_t declared_data_length, std::size_t actual_data_length) {
  CdrWriter w;
  w.Write<std::int64_t>(5);
  w.WriteString("cam0");
  w.WriteString("v");
  w.WriteString("cam0");
  w.Write<std::uint32_t>(width);
  w.Write<std::uint32_t>(height);
  w.WriteString("mono8");
  w.Write<std::uint32_t>(step);
  w.Write<std::uint32_t>(declared_data_length);
  for (std::size_t i = 0; i < actual_data_length; ++i) w.Write<std::uint8_t>(0x11);
  return w.Finish();
}

TEST(Messages, ImageDecodeChecksDataSizeAgainstStepTimesHeight) {
  EXPECT_EQ(Decode<Image>(ImageBytes(4, 2, 4, 8, 8)).data.size(), 8u);
  try {
    Decode<Image>(ImageBytes(4, 2, 5, 8, 8));
    FAIL() << "accepted 8 data bytes for step 5 x height 2";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("Image: data has 8 bytes, step * height = 10"));
  }
  EXPECT_THROW(Decode<Image>(ImageBytes(4, 2, 3, 6, 6)), InputError);  // step < width
  // A length field that promises more than the message holds: malformed, no allocation.
  try {
    Decode<Image>(ImageBytes(4, 2, 4, 0x7fffffff, 8));
    FAIL() << "accepted a data length larger than the message";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("truncated/malformed CDR: Image.data"));
  }
}

TEST(Messages, EncodeRefusesInvalidMessages) {
  Image image = ex::ExampleImage(4, 2);
  image.data.pop_back();
  EXPECT_THROW(Encode(image), InputError);
  image = ex::ExampleImage(4, 2);
  image.encoding = "yuv422";
  EXPECT_THROW(Encode(image), InputError);

  PoseStamped pose = ex::ExamplePoseStamped();
  pose.pose.position.y() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(Encode(pose), InputError);
  pose = ex::ExamplePoseStamped();
  pose.pose.orientation.coeffs() *= 1.01;
  EXPECT_THROW(Encode(pose), InputError);

  RigDescription rig = ex::ExampleRig("v");
  rig.cameras[1].name = rig.cameras[0].name;
  EXPECT_THROW(Encode(rig), InputError);
  rig = ex::ExampleRig("v");
  rig.cameras[0].distortion.pop_back();
  EXPECT_THROW(Encode(rig), InputError);
  rig = ex::ExampleRig("v");
  rig.cameras[2].intrinsics[0] = -1.0;
  EXPECT_THROW(Encode(rig), InputError);

  FeatureFrame frame = ex::ExampleFeatureFrame(3);
  frame.cameras[0].descriptors.pop_back();
  EXPECT_THROW(Encode(frame), InputError);
  frame = ex::ExampleFeatureFrame(3);
  frame.cameras[0].angle.pop_back();
  EXPECT_THROW(Encode(frame), InputError);
  frame = ex::ExampleFeatureFrame(3);
  frame.cameras[1].camera_index = 0;
  EXPECT_THROW(Encode(frame), InputError);

  WheelOdometry odometry = ex::ExampleWheelOdometry();
  odometry.covariance(0, 5) += 1e-3;
  EXPECT_THROW(Encode(odometry), InputError);
  odometry = ex::ExampleWheelOdometry();
  odometry.start_stamp_ns = odometry.header.stamp_ns + 1;
  EXPECT_THROW(Encode(odometry), InputError);

  EXPECT_THROW(Encode(ex::ExampleMapVersion("", 1)), InputError);
}

TEST(Messages, DecodeRejectsANanPose) {
  // Patch the bytes of a valid message: Encode() itself refuses NaN.
  PoseStamped m = ex::ExamplePoseStamped();
  Bytes bytes = Encode(m);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double x = m.pose.position.x();
  std::uint8_t pattern[8];
  std::memcpy(pattern, &x, 8);
  auto at = std::search(bytes.begin(), bytes.end(), pattern, pattern + 8);
  ASSERT_NE(at, bytes.end());
  std::memcpy(&*at, &nan, 8);
  try {
    Decode<PoseStamped>(bytes);
    FAIL() << "accepted a NaN position";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("PoseStamped.pose: position"));
  }
}

TEST(Messages, DecodeRejectsAnUnknownCameraModel) {
  CameraDescription c = ex::ExampleCamera("cam0", CameraModel::kPinhole);
  Bytes bytes = Encode(c);
  // name "cam0" takes payload bytes 0..8 (length + 5 bytes, padded to 12); the model follows.
  const std::size_t model_at = kCdrHeaderBytes + 12;
  ASSERT_EQ(bytes[model_at], 0u);
  bytes[model_at] = 7;
  EXPECT_THROW(Decode<CameraDescription>(bytes), InputError);
}

TEST(Messages, RandomCorruptionIsRejectedOrDecodedNeverCrashes) {
  // Flipping bytes of a valid message must end in a decoded message or an InputError; anything
  // else (a crash, another exception, a huge allocation) is a bug in the bounds checks.
  const Bytes original = Encode(ex::ExampleFeatureFrame(5));
  std::mt19937 rng(7);
  std::uniform_int_distribution<std::size_t> position(0, original.size() - 1);
  std::uniform_int_distribution<int> value(0, 255);
  int rejected = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    Bytes bytes = original;
    for (int flips = 1 + trial % 3; flips > 0; --flips) {
      bytes[position(rng)] = static_cast<std::uint8_t>(value(rng));
    }
    try {
      Decode<FeatureFrame>(bytes);
    } catch (const InputError&) {
      ++rejected;
    }
  }
  // Most flips land in descriptor or coordinate bytes, which stay valid; some must be caught.
  EXPECT_GT(rejected, 0);
}

TEST(Messages, CameraModelNamesRoundTrip) {
  for (CameraModel m :
       {CameraModel::kPinhole, CameraModel::kPinholeRadtan, CameraModel::kEquidistant}) {
    EXPECT_EQ(ParseCameraModel(CameraModelName(m)), m);
  }
  EXPECT_THROW(ParseCameraModel("fisheye"), InputError);
}

}  // namespace
}  // namespace perennial::msg
