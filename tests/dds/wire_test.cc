// The bytes Cyclone DDS carries between two domains are the bytes perennial::msg::Encode
// produces: a recording made from Encode() output is a recording of the wire, and a capture of
// the wire decodes with perennial::msg::Decode.
#include <gtest/gtest.h>

#include <chrono>
#include <string>
#include <vector>

#include "dds_test_support.h"
#include "perennial/dds/topic.h"
#include "perennial/msg/messages.h"
#include "perennial/msg/messages_testing.h"

namespace perennial::dds {
namespace {

namespace ex = ::perennial::msg::testing;
using testing::kPatience;
using testing::UniqueTopic;
using Bytes = std::vector<std::uint8_t>;

class WireBytes : public testing::TwoDomains {
 protected:
  // Sends `samples` from domain A and returns what domain B received, serialized.
  template <typename T>
  std::vector<Bytes> SendAndCapture(const std::vector<T>& samples) {
    const std::string name = UniqueTopic(std::string(msg::MessageTraits<T>::kTypeName.substr(16)));
    Topic<T> topic_a(a_, name, "queue", testing::PatientQos());
    Topic<T> topic_b(b_, name, "queue", testing::PatientQos());
    Writer<T> writer(a_, topic_a);
    Reader<T> reader(b_, topic_b);
    EXPECT_TRUE(writer.WaitForReaders(1, kPatience));
    for (const T& s : samples) writer.Write(s);
    std::vector<Bytes> captured;
    const auto deadline = std::chrono::steady_clock::now() + kPatience;
    while (captured.size() < samples.size() && std::chrono::steady_clock::now() < deadline) {
      if (!reader.WaitForData(deadline - std::chrono::steady_clock::now())) break;
      for (Bytes& b : reader.TakeSerialized()) captured.push_back(std::move(b));
    }
    return captured;
  }

  template <typename T>
  void ExpectWireEqualsEncode(const std::vector<T>& samples) {
    const std::vector<Bytes> captured = SendAndCapture(samples);
    ASSERT_EQ(captured.size(), samples.size()) << msg::MessageTraits<T>::kTypeName;
    for (std::size_t i = 0; i < samples.size(); ++i) {
      const Bytes expected = msg::Encode(samples[i]);
      ASSERT_EQ(captured[i].size(), expected.size())
          << msg::MessageTraits<T>::kTypeName << " #" << i;
      // CDR_LE: Cyclone chose plain XCDR1 for the @final type, as the codec assumes.
      EXPECT_EQ(captured[i][0], 0x00);
      EXPECT_EQ(captured[i][1], 0x01);
      EXPECT_TRUE(captured[i] == expected) << msg::MessageTraits<T>::kTypeName << " #" << i;
      EXPECT_TRUE(msg::Decode<T>(captured[i]) == samples[i]);
    }
  }
};

TEST_F(WireBytes, ImageIsEncodeOutput) {
  // A full EuRoC-sized frame (752x480, 361 kB) is fragmented on the wire and reassembled.
  ExpectWireEqualsEncode(std::vector<msg::Image>{
      ex::ExampleImage(752, 480, 0), ex::ExampleImage(3, 2, 1), ex::ExampleImage(1, 1, 0)});
}

TEST_F(WireBytes, RigDescriptionIsEncodeOutput) {
  msg::RigDescription one_camera = ex::ExampleRig("vehicle-2");
  one_camera.cameras.resize(1);
  ExpectWireEqualsEncode(std::vector<msg::RigDescription>{ex::ExampleRig("vehicle-1"), one_camera});
}

TEST_F(WireBytes, VehicleLinkIsEncodeOutput) {
  ExpectWireEqualsEncode(std::vector<msg::VehicleLink>{
      ex::ExampleVehicleLink(), ex::ExampleVehicleLink("car-1", 0),
      ex::ExampleVehicleLink("v", 0xFFFF'FFFFu)});
}

TEST_F(WireBytes, FeatureFrameIsEncodeOutput) {
  msg::FeatureFrame no_cameras = ex::ExampleFeatureFrame(0);
  no_cameras.cameras.clear();
  ExpectWireEqualsEncode(std::vector<msg::FeatureFrame>{ex::ExampleFeatureFrame(500, 1),
                                                        ex::ExampleFeatureFrame(1, 2),
                                                        ex::ExampleFeatureFrame(0, 3), no_cameras});
}

TEST_F(WireBytes, TheOtherTypesAreEncodeOutput) {
  ExpectWireEqualsEncode(std::vector<msg::Imu>{ex::ExampleImu()});
  ExpectWireEqualsEncode(std::vector<msg::WheelOdometry>{ex::ExampleWheelOdometry()});
  ExpectWireEqualsEncode(std::vector<msg::PoseStamped>{ex::ExamplePoseStamped()});
  ExpectWireEqualsEncode(std::vector<msg::MapVersion>{ex::ExampleMapVersion("m", 7),
                                                      ex::ExampleMapVersion("map-b", 1)});
}

TEST_F(WireBytes, LocalizationTypesAreEncodeOutput) {
  msg::LocalizationRequest relocalize = ex::ExampleLocalizationRequest(1);
  relocalize.purpose = msg::RequestPurpose::kRelocalize;
  relocalize.has_prior = false;
  relocalize.feedback_request_id = 0;
  relocalize.feedback_map_version = 0;
  relocalize.observed_landmarks.clear();
  relocalize.downlink_budget = 0;
  ExpectWireEqualsEncode(
      std::vector<msg::LocalizationRequest>{ex::ExampleLocalizationRequest(), relocalize});

  // 2000 records of 64-byte descriptors and float positions: ~154 kB, the size of a selection
  // S_k sent whole; fragmented.
  msg::LandmarkSelection failed = ex::ExampleLandmarkSelection(0, 0);
  failed.status = "no map yet";
  msg::LandmarkSelection unchanged = ex::ExampleLandmarkSelection(4, 10);
  unchanged.records = msg::LandmarkRecords();
  unchanged.added.clear();
  ExpectWireEqualsEncode(std::vector<msg::LandmarkSelection>{
      ex::ExampleLandmarkSelection(2000, 20'000), ex::ExampleLandmarkSelection(5, 9, true), failed,
      unchanged});

  msg::PoseEstimate lost = ex::ExamplePoseEstimate();
  lost.localized = false;
  lost.status = "too few inliers";
  ExpectWireEqualsEncode(std::vector<msg::PoseEstimate>{ex::ExamplePoseEstimate(), lost});
}

TEST_F(WireBytes, MapUploadAndServiceTypesAreEncodeOutput) {
  ExpectWireEqualsEncode(
      std::vector<msg::CommitRequest>{ex::ExampleCommitRequest(0), ex::ExampleCommitRequest(2)});
  ExpectWireEqualsEncode(std::vector<msg::CommitResult>{ex::ExampleCommitResult(true),
                                                        ex::ExampleCommitResult(false)});
  ExpectWireEqualsEncode(std::vector<msg::MapRequest>{ex::ExampleMapRequest()});
  ExpectWireEqualsEncode(
      std::vector<msg::MapChunk>{ex::ExampleMapChunk(true), ex::ExampleMapChunk(false)});
  ExpectWireEqualsEncode(std::vector<msg::SummarizeRequest>{ex::ExampleSummarizeRequest()});
  ExpectWireEqualsEncode(std::vector<msg::SummarizeResult>{ex::ExampleSummarizeResult(true),
                                                           ex::ExampleSummarizeResult(false)});
  ExpectWireEqualsEncode(
      std::vector<msg::SortieChunk>{ex::ExampleSortieChunk(0), ex::ExampleSortieChunk(2)});
  ExpectWireEqualsEncode(std::vector<msg::UploadStatus>{ex::ExampleUploadStatus()});
  ExpectWireEqualsEncode(std::vector<msg::ServiceStatus>{ex::ExampleServiceStatus()});
}

}  // namespace
}  // namespace perennial::dds
