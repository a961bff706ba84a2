#include "perennial/dds/topic.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <chrono>
#include <map>
#include <string>
#include <vector>

#include "dds_test_support.h"
#include "perennial/msg/messages_testing.h"

namespace perennial::dds {
namespace {

using namespace std::chrono_literals;
using ::testing::HasSubstr;
namespace ex = ::perennial::msg::testing;
using testing::kPatience;
using testing::TwoDomains;
using testing::UniqueTopic;

TEST_F(TwoDomains, ExchangeKeyedSamples) {
  const std::string name = UniqueTopic("imu");
  Topic<msg::Imu> topic_a(a_, name, "queue", testing::PatientQos());
  Topic<msg::Imu> topic_b(b_, name, "queue", testing::PatientQos());
  Writer<msg::Imu> writer(a_, topic_a);
  Reader<msg::Imu> reader(b_, topic_b);
  ASSERT_TRUE(writer.WaitForReaders(1, kPatience)) << "no discovery across the two domains";
  ASSERT_TRUE(reader.WaitForWriters(1, kPatience));

  constexpr int kPerVehicle = 20;
  for (int i = 0; i < kPerVehicle; ++i) {
    for (const char* vehicle : {"v1", "v2", "v3"}) {
      msg::Imu m = ex::ExampleImu();
      m.vehicle_id = vehicle;
      m.header.stamp_ns = i;
      m.angular_velocity.z() = i * 0.5;
      writer.Write(m);
    }
  }
  const std::vector<msg::Imu> got = TakeAtLeast(reader, 3 * kPerVehicle);
  ASSERT_EQ(got.size(), 3u * kPerVehicle);
  std::map<std::string, std::vector<std::int64_t>> stamps;
  for (const msg::Imu& m : got) {
    EXPECT_EQ(m.angular_velocity.z(), m.header.stamp_ns * 0.5);
    EXPECT_EQ(m.linear_acceleration, ex::ExampleImu().linear_acceleration);
    stamps[m.vehicle_id].push_back(m.header.stamp_ns);
  }
  ASSERT_EQ(stamps.size(), 3u);
  for (const auto& [vehicle, s] : stamps) {
    // Reliable delivery from one writer keeps each instance's order.
    ASSERT_EQ(s.size(), static_cast<std::size_t>(kPerVehicle)) << vehicle;
    for (int i = 0; i < kPerVehicle; ++i) EXPECT_EQ(s[i], i) << vehicle;
  }
}

TEST_F(TwoDomains, LateJoiningStateReaderGetsTheNewestSamplePerKey) {
  const std::string name = UniqueTopic("map_version");
  Topic<msg::MapVersion> topic_a(a_, name, "state", testing::PatientQos());
  Writer<msg::MapVersion> writer(a_, topic_a);
  for (std::uint64_t v = 1; v <= 3; ++v) writer.Write(ex::ExampleMapVersion("tile-a", v));
  for (std::uint64_t v = 1; v <= 5; ++v) writer.Write(ex::ExampleMapVersion("tile-b", v));

  // Created after every write, in the other domain.
  Topic<msg::MapVersion> topic_b(b_, name, "state", testing::PatientQos());
  Reader<msg::MapVersion> reader(b_, topic_b);
  std::vector<msg::MapVersion> got = TakeAtLeast(reader, 2);
  ASSERT_EQ(got.size(), 2u);
  std::map<std::string, msg::MapVersion> by_key;
  for (msg::MapVersion& m : got) by_key[m.map_id] = std::move(m);
  ASSERT_EQ(by_key.count("tile-a"), 1u);
  ASSERT_EQ(by_key.count("tile-b"), 1u);
  EXPECT_TRUE(by_key["tile-a"] == ex::ExampleMapVersion("tile-a", 3));
  EXPECT_TRUE(by_key["tile-b"] == ex::ExampleMapVersion("tile-b", 5));
  // Keep-last 1 per key: the writer holds no older version to send.
  EXPECT_FALSE(reader.WaitForData(200ms));

  // And the latch keeps following: a new version replaces the old for late and live readers.
  writer.Write(ex::ExampleMapVersion("tile-a", 4));
  got = TakeAtLeast(reader, 1);
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].version, 4u);
}

TEST_F(TwoDomains, AMalformedSampleIsCountedAndSkippedNotThrown) {
  msg::Image bad = ex::ExampleImage(4, 2);
  bad.data.resize(5);
  ExpectRejectedAndSkipped(bad, ex::ExampleImage(4, 2), "Image: data has 5 bytes");
}

TEST_F(TwoDomains, WaitSetWakesForTheReaderWithDataAndTimesOutOtherwise) {
  Topic<msg::Imu> imu_a(a_, UniqueTopic("imu"), "queue", testing::PatientQos());
  Topic<msg::Imu> imu_b(b_, UniqueTopic("imu"), "queue", testing::PatientQos());
  Topic<msg::MapVersion> map_b(b_, UniqueTopic("map"), "state");
  Writer<msg::Imu> writer(a_, imu_a);
  Reader<msg::Imu> imu_reader(b_, imu_b);
  Reader<msg::MapVersion> map_reader(b_, map_b);
  WaitSet waitset(b_);
  waitset.Attach(imu_reader);
  waitset.Attach(map_reader);

  const auto start = std::chrono::steady_clock::now();
  EXPECT_EQ(waitset.Wait(100ms), 0u);
  EXPECT_GE(std::chrono::steady_clock::now() - start, 100ms);

  ASSERT_TRUE(writer.WaitForReaders(1, kPatience));
  writer.Write(ex::ExampleImu());
  EXPECT_EQ(waitset.Wait(kPatience), 1u);
  // Read leaves the sample but marks it read: the wait no longer fires for it.
  EXPECT_EQ(imu_reader.Read().size(), 1u);
  EXPECT_EQ(waitset.Wait(50ms), 0u);
  EXPECT_EQ(imu_reader.Take().size(), 1u);
  EXPECT_TRUE(map_reader.Take().empty());
}

TEST_F(TwoDomains, QueueWriterSignalsBackPressureWhenTheReaderFallsBehind) {
  QosProfileOptions options;
  options.queue_max_samples = 4;
  options.queue_max_blocking_ns = 20'000'000;
  const std::string name = UniqueTopic("queue");
  Topic<msg::MapVersion> topic_a(a_, name, "queue", options);
  Topic<msg::MapVersion> topic_b(b_, name, "queue", options);
  Writer<msg::MapVersion> writer(a_, topic_a);
  Reader<msg::MapVersion> reader(b_, topic_b);  // does not take until the writer is blocked
  ASSERT_TRUE(writer.WaitForReaders(1, kPatience));

  // Cyclone blocks a reliable writer once its unacknowledged bytes pass a high watermark, which
  // it raises adaptively (up to 500 kB by default): with a reader stuck at 4 samples of ~100
  // bytes the writer is held back after some hundreds to thousands of samples, never 100000.
  constexpr int kMaxAttempts = 100'000;
  std::uint64_t next = 1;
  int timeouts = 0;
  std::chrono::nanoseconds blocked{0};
  while (next <= kMaxAttempts && timeouts == 0) {
    const auto start = std::chrono::steady_clock::now();
    if (writer.TryWrite(ex::ExampleMapVersion("q", next))) {
      ++next;
    } else {
      ++timeouts;
      blocked = std::chrono::steady_clock::now() - start;
    }
  }
  ASSERT_EQ(timeouts, 1) << "wrote " << next - 1 << " samples without back-pressure";
  EXPECT_GT(next, static_cast<std::uint64_t>(options.queue_max_samples));
  // The writer waited max_blocking_time before giving up, no less.
  EXPECT_GE(blocked.count(), options.queue_max_blocking_ns);

  // Write() reports the same condition as a DdsError once the watermark stops growing.
  bool threw = false;
  for (int attempt = 0; attempt < kMaxAttempts && !threw; ++attempt) {
    try {
      writer.Write(ex::ExampleMapVersion("q", next));
      ++next;
    } catch (const DdsError& e) {
      EXPECT_EQ(e.code(), DDS_RETCODE_TIMEOUT);
      EXPECT_THAT(e.what(), HasSubstr("dds_write(" + name + "): DDS_RETCODE_TIMEOUT"));
      threw = true;
    }
  }
  EXPECT_TRUE(threw);

  // Nothing was lost or reordered: the reader holds the oldest samples, and taking them lets
  // the rest flow.
  std::vector<msg::MapVersion> got;
  const auto deadline = std::chrono::steady_clock::now() + kPatience;
  while (got.size() < next - 1 && std::chrono::steady_clock::now() < deadline) {
    const std::vector<msg::MapVersion> batch = reader.Take();
    EXPECT_LE(batch.size(), static_cast<std::size_t>(options.queue_max_samples));
    got.insert(got.end(), batch.begin(), batch.end());
    if (batch.empty()) reader.WaitForData(deadline - std::chrono::steady_clock::now());
  }
  ASSERT_EQ(got.size(), next - 1);
  for (std::size_t i = 0; i < got.size(); ++i) ASSERT_EQ(got[i].version, i + 1);
}

}  // namespace
}  // namespace perennial::dds
