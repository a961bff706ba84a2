// Serialized samples (serialized.h): what a SerializedWriter publishes from bytes is the message
// those bytes encode, a SerializedReader hands back the same bytes and names the writer's
// partitions, and bytes that are not a sample of the topic's type are refused before sending.
#include <gtest/gtest.h>

#include <chrono>
#include <string>
#include <vector>

#include "dds_test_support.h"
#include "perennial/dds/serialized.h"
#include "perennial/msg/messages.h"
#include "perennial/msg/messages_testing.h"

namespace perennial::dds {
namespace {

namespace ex = ::perennial::msg::testing;
using testing::kPatience;
using Bytes = std::vector<std::uint8_t>;

class Serialized : public testing::TwoDomains {};

// The recorder's and replayer's round trip: bytes -> dds_writecdr -> a typed reader decodes the
// message the bytes encode; a serialized reader gets the same bytes and the writer's partition.
TEST_F(Serialized, WrittenBytesArriveAsTheirMessageAndAsThemselves) {
  const TopicInfo info = *FindTopic(topics::kFeatures.name);
  // Reliable ("state") rather than the table's best-effort, so that no sample may be lost here.
  const AnyTopic topic_a(a_, info, "state", testing::PatientQos());
  const AnyTopic topic_b(b_, info, "state", testing::PatientQos());
  SerializedWriter writer(a_, topic_a, VehiclePartition("car-9"));
  SerializedReader raw(b_, topic_b, AllVehiclesPartition());
  const Topic<msg::FeatureFrame> typed_topic(b_, std::string(info.name), "state", testing::PatientQos());
  Reader<msg::FeatureFrame> typed(b_, typed_topic, VehiclePartition("car-9"));
  ASSERT_TRUE(writer.WaitForReaders(2, kPatience));

  msg::FeatureFrame frame = ex::ExampleFeatureFrame(40);
  frame.vehicle_id = "car-9";
  const Bytes bytes = msg::Encode(frame);
  writer.Write(bytes);

  std::vector<msg::FeatureFrame> decoded;
  std::vector<SerializedSample> samples;
  const auto deadline = std::chrono::steady_clock::now() + kPatience;
  while ((decoded.empty() || samples.empty()) && std::chrono::steady_clock::now() < deadline) {
    typed.WaitForData(std::chrono::milliseconds(50));
    for (msg::FeatureFrame& f : typed.Take()) decoded.push_back(std::move(f));
    for (SerializedSample& s : raw.TakeSamples()) samples.push_back(std::move(s));
  }
  ASSERT_EQ(decoded.size(), 1u);
  EXPECT_TRUE(decoded[0] == frame);
  ASSERT_EQ(samples.size(), 1u);
  EXPECT_TRUE(samples[0].cdr == bytes);
  EXPECT_GT(samples[0].source_timestamp_ns, 0);
  EXPECT_EQ(raw.PublicationPartitions(samples[0].publication), std::vector<std::string>{"vehicle/car-9"});
}

TEST_F(Serialized, BytesThatAreNotASampleOfTheTypeAreRefused) {
  const TopicInfo info = *FindTopic(topics::kMapVersion.name);
  const AnyTopic topic(a_, info);
  SerializedWriter writer(a_, topic, Partitions{});
  Bytes bytes = msg::Encode(ex::ExampleMapVersion("map-1", 3));
  writer.Write(bytes);  // valid: accepted even without readers
  const Bytes truncated(bytes.begin(), bytes.begin() + static_cast<std::ptrdiff_t>(bytes.size() / 2));
  EXPECT_THROW(writer.Write(truncated), InputError);
  EXPECT_THROW(writer.Write(Bytes{0x00, 0x01}), InputError);
}

// Every type of the table gets its sertype from the private bootstrap sample.
TEST_F(Serialized, EveryTopicOfTheTableHasAWriter) {
  for (const TopicInfo& info : AllTopics()) {
    const AnyTopic topic(a_, info);
    EXPECT_NO_THROW(SerializedWriter(a_, topic, info.per_vehicle ? VehiclePartition("car-9") : Partitions{}))
        << info.name;
  }
  EXPECT_FALSE(FindTopic("perennial/no/such/topic").has_value());
}

}  // namespace
}  // namespace perennial::dds
