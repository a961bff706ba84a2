// The mesh's topic table and partitions, on real Cyclone DDS over loopback.
#include "perennial/dds/topics.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

#include "dds_test_support.h"
#include "perennial/common/error.h"
#include "perennial/msg/any_message.h"
#include "perennial/msg/chunking.h"
#include "perennial/msg/messages.h"
#include "perennial/msg/messages_testing.h"
#include "perennial/testing/data.h"

namespace perennial::dds {
namespace {

using namespace std::chrono_literals;
using ::testing::ElementsAre;
using ::testing::HasSubstr;
namespace ex = ::perennial::msg::testing;
using testing::kPatience;
using testing::TestDomainOptions;
using testing::TwoDomains;
using testing::UniqueTopic;

TEST(TopicTable, NamesAreUniqueAndEveryClassIsAProfile) {
  const std::vector<std::string_view> profiles = QosProfileNames();
  std::set<std::string_view> names;
  for (const TopicInfo& topic : AllTopics()) {
    EXPECT_TRUE(names.insert(topic.name).second) << topic.name << " twice";
    EXPECT_TRUE(topic.name.starts_with("perennial/")) << topic.name;
    EXPECT_TRUE(topic.type_name.starts_with("perennial::msg::")) << topic.name;
    EXPECT_NE(std::find(profiles.begin(), profiles.end(), topic.qos), profiles.end())
        << topic.name << ": " << topic.qos;
    // The vehicle's own topics and the exchanges with it live in its partition; the cloud's
    // topics in the default one.
    const bool vehicle_side = topic.name.starts_with("perennial/vehicle/") ||
                              topic.name.starts_with("perennial/localization/") ||
                              topic.name.starts_with("perennial/upload/");
    EXPECT_EQ(topic.per_vehicle, vehicle_side) << topic.name;
  }
  EXPECT_EQ(names.size(), 22u);
}

TEST(TopicTable, EverySpecOfTheHeaderIsInTheTable) {
  // kAllTopicSpecs is written out by hand next to the specs; a spec left out of it would be
  // missing from every tool that lists topics.
  std::ifstream in(std::string(perennial::testing::SourceDir()) +
                   "/libs/dds/include/perennial/dds/topics.h");
  ASSERT_TRUE(in);
  std::stringstream text;
  text << in.rdbuf();
  const std::string header = text.str();
  std::size_t specs = 0;
  for (std::size_t at = header.find("inline constexpr TopicSpec<"); at != std::string::npos;
       at = header.find("inline constexpr TopicSpec<", at + 1)) {
    ++specs;
  }
  EXPECT_EQ(specs, AllTopics().size());
}

// Code that holds a sample's bytes and its type's name (a recording, a fuzz input) decodes it
// through msg::DecodeAs: every topic's type is one it knows.
TEST(TopicTable, EveryTopicTypeDecodesByItsName) {
  for (const TopicInfo& t : AllTopics()) EXPECT_TRUE(msg::IsMessageType(t.type_name)) << t.name;
  EXPECT_FALSE(msg::IsMessageType("perennial::msg::NoSuchMessage"));
  msg::PoseStamped fix;
  fix.header.stamp_ns = 1;
  fix.header.frame_id = "map";
  const std::vector<std::uint8_t> bytes = msg::Encode(fix);
  EXPECT_NO_THROW(msg::DecodeAs("perennial::msg::PoseStamped", bytes));
  const std::vector<std::uint8_t> cut(bytes.begin(), bytes.end() - 4);
  EXPECT_THROW(msg::DecodeAs("perennial::msg::PoseStamped", cut), InputError);
  EXPECT_THROW(msg::DecodeAs("perennial::msg::NoSuchMessage", bytes), NotFoundError);
}

TEST(TopicTable, ATopicFromItsSpecHasTheQosOfItsClass) {
  Domain domain(TestDomainOptions(21));
  Participant participant(domain);
  std::apply(
      [&](const auto&... spec) {
        const auto check = [&](const auto& s) {
          Topic topic(participant, s);
          EXPECT_EQ(topic.name(), s.name);
          EXPECT_EQ(topic.per_vehicle(), s.per_vehicle);
          EXPECT_TRUE(dds_qos_equal(topic.qos().get(), QosForProfile(s.qos).get())) << s.name;
        };
        (check(spec), ...);
      },
      topics::kAllTopicSpecs);
}

TEST(TopicTable, VehiclePartitionsAreNamedAndChecked) {
  EXPECT_THAT(VehiclePartition("v7").names, ElementsAre("vehicle/v7"));
  const std::vector<std::string> fleet = {"a", "b"};
  EXPECT_THAT(VehiclePartitions(fleet).names, ElementsAre("vehicle/a", "vehicle/b"));
  EXPECT_THAT(AllVehiclesPartition().names, ElementsAre("vehicle/*"));
  EXPECT_THROW(VehiclePartition(""), InputError);
  EXPECT_THROW(VehiclePartition("v*"), InputError);
  EXPECT_THROW(VehiclePartition("v?"), InputError);
}

TEST_F(TwoDomains, PerVehicleTopicsNeedAPartitionAndWritersRefuseWildcards) {
  Topic pose(a_, topics::kPoseEstimate);
  try {
    Writer<msg::PoseEstimate> writer(a_, pose);
    FAIL() << "a per-vehicle writer in the default partition";
  } catch (const InvariantError& e) {
    EXPECT_THAT(e.what(), HasSubstr("perennial/localization/pose is per vehicle"));
  }
  EXPECT_THROW((Reader<msg::PoseEstimate>{a_, pose}), InvariantError);
  try {
    Writer<msg::PoseEstimate> writer(a_, pose, AllVehiclesPartition());
    FAIL() << "a writer in a wildcard partition";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("partition 'vehicle/*' holds a wildcard"));
  }
  EXPECT_NO_THROW((Writer<msg::PoseEstimate>{a_, pose, VehiclePartition("v7")}));
  EXPECT_NO_THROW((Reader<msg::PoseEstimate>{a_, pose, AllVehiclesPartition()}));
  // The cloud's topics live in the default partition.
  Topic version(a_, topics::kMapVersion);
  EXPECT_NO_THROW((Writer<msg::MapVersion>{a_, version}));
}

TEST_F(TwoDomains, AReaderGetsOnlyItsPartitionsOrEveryVehicleWithAWildcard) {
  const std::string name = UniqueTopic("pose");
  Topic<msg::PoseEstimate> vehicles(a_, name, "queue", testing::PatientQos());
  Topic<msg::PoseEstimate> cloud(b_, name, "queue", testing::PatientQos());
  Writer<msg::PoseEstimate> writer_a(a_, vehicles, VehiclePartition("A"));
  Writer<msg::PoseEstimate> writer_b(a_, vehicles, VehiclePartition("B"));
  Reader<msg::PoseEstimate> only_a(b_, cloud, VehiclePartition("A"));
  Reader<msg::PoseEstimate> every(b_, cloud, AllVehiclesPartition());
  const std::vector<std::string> fleet = {"A", "B"};
  Reader<msg::PoseEstimate> both(b_, cloud, VehiclePartitions(fleet));
  Reader<msg::PoseEstimate> other(b_, cloud, VehiclePartition("C"));

  ASSERT_TRUE(writer_a.WaitForReaders(3, kPatience));  // only_a, every, both
  ASSERT_TRUE(writer_b.WaitForReaders(2, kPatience));  // every, both
  ASSERT_TRUE(every.WaitForWriters(2, kPatience));
  ASSERT_TRUE(both.WaitForWriters(2, kPatience));
  // Discovery of both writers reached domain B (every matched them); partitions decide matching.
  EXPECT_EQ(only_a.MatchedWriters(), 1u);
  EXPECT_EQ(other.MatchedWriters(), 0u);
  EXPECT_EQ(writer_b.MatchedReaders(), 2u);

  msg::PoseEstimate from_a = ex::ExamplePoseEstimate();
  from_a.vehicle_id = "A";
  msg::PoseEstimate from_b = ex::ExamplePoseEstimate();
  from_b.vehicle_id = "B";
  writer_a.Write(from_a);
  writer_b.Write(from_b);

  for (Reader<msg::PoseEstimate>* reader : {&every, &both}) {
    std::set<std::string> vehicles_seen;
    for (const msg::PoseEstimate& m : TakeAtLeast(*reader, 2)) vehicles_seen.insert(m.vehicle_id);
    EXPECT_EQ(vehicles_seen, (std::set<std::string>{"A", "B"}));
  }
  const std::vector<msg::PoseEstimate> got = TakeAtLeast(only_a, 1);
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].vehicle_id, "A");
  // B's sample reached this domain (every and both took it) but not this reader.
  EXPECT_FALSE(only_a.WaitForData(200ms));
  EXPECT_FALSE(other.WaitForData(0ms));
}

TEST_F(TwoDomains, AChunkedSortieOf200kBSamplesCrossesAReliableQueue) {
  // Cyclone fragments each ~200 kB sample under the loopback profile's message size; the
  // reliable queue delivers every one whole, and the assembler checks them and the whole.
  const std::vector<std::uint8_t> sortie = ex::ExampleBuffer(1'000'000);
  const msg::ChunkSplitter splitter(sortie, 200'000);
  ASSERT_EQ(splitter.count(), 5u);
  Topic vehicle(a_, topics::kUploadChunk, testing::PatientQos());
  Topic cloud(b_, topics::kUploadChunk, testing::PatientQos());
  Writer<msg::SortieChunk> writer(a_, vehicle, VehiclePartition("vehicle-7"));
  Reader<msg::SortieChunk> reader(b_, cloud, AllVehiclesPartition());
  ASSERT_TRUE(writer.WaitForReaders(1, kPatience));

  for (std::uint32_t i = 0; i < splitter.count(); ++i) {
    msg::SortieChunk m = ex::ExampleSortieChunk();
    m.chunk = splitter.chunk(i);
    writer.Write(m);
  }
  msg::ChunkAssembler assembler("upload vehicle-7/sortie_03");
  for (const msg::SortieChunk& m : TakeAtLeast(reader, splitter.count())) {
    EXPECT_EQ(m.chunk.data.size(), 200'000u);
    EXPECT_TRUE(assembler.Add(m.chunk));
  }
  ASSERT_TRUE(assembler.complete());
  EXPECT_EQ(assembler.Take(), sortie);
}

TEST_F(TwoDomains, AVehicleLinkIsLatchedPerVehicleForALatePoseSolver) {
  Topic vehicles(a_, topics::kVehicleLink, testing::PatientQos());
  Writer<msg::VehicleLink> car_1(a_, vehicles, VehiclePartition("car-1"));
  Writer<msg::VehicleLink> car_2(a_, vehicles, VehiclePartition("car-2"));
  car_1.Write(ex::ExampleVehicleLink("car-1", 10'000));
  car_1.Write(ex::ExampleVehicleLink("car-1", 25'000));
  car_2.Write(ex::ExampleVehicleLink("car-2", 0));

  // A pose solver of car-1 that starts after the announcements gets the newest one of its own
  // vehicle only; a reader of every vehicle gets each vehicle's newest.
  Topic solver(b_, topics::kVehicleLink, testing::PatientQos());
  Reader<msg::VehicleLink> own(b_, solver, VehiclePartition("car-1"));
  Reader<msg::VehicleLink> every(b_, solver, AllVehiclesPartition());
  const std::vector<msg::VehicleLink> got = TakeAtLeast(own, 1);
  ASSERT_EQ(got.size(), 1u);
  EXPECT_TRUE(got[0] == ex::ExampleVehicleLink("car-1", 25'000));
  std::map<std::string, std::uint32_t> budgets;
  for (const msg::VehicleLink& m : TakeAtLeast(every, 2)) {
    budgets[m.vehicle_id] = m.downlink_budget;
  }
  EXPECT_EQ(budgets, (std::map<std::string, std::uint32_t>{{"car-1", 25'000}, {"car-2", 0}}));
  EXPECT_FALSE(own.WaitForData(200ms));
}

TEST_F(TwoDomains, AnInvalidMeshSampleIsCountedAndSkipped) {
  msg::LandmarkSelection bad = ex::ExampleLandmarkSelection(4, 10);
  bad.records.positions.pop_back();
  ExpectRejectedAndSkipped(bad, ex::ExampleLandmarkSelection(4, 10),
                           "LandmarkSelection.records: positions has 11");
  msg::LandmarkSelection shared = ex::ExampleLandmarkSelection(4, 10);
  shared.evicted = shared.added;
  ExpectRejectedAndSkipped(shared, ex::ExampleLandmarkSelection(4, 10),
                           "LandmarkSelection: landmark 1000 is both evicted and added");
  msg::PoseEstimate lost = ex::ExamplePoseEstimate();
  lost.solve_seconds = -1.0;
  ExpectRejectedAndSkipped(lost, ex::ExamplePoseEstimate(), "PoseEstimate: solve_seconds");
}

// A faulty writer's malformed sample must not displace another writer's valid answer of the
// same instance before it is taken. In a reader's history it did, at the state class's keep-last
// 1 (bench/malformed found plays that waited a whole selection timeout for a selection that had
// been delivered); a typed reader now admits only what it converts, so the refused sample takes
// no place in the history and even keep-last 1 keeps the answer. The refusal is still counted.
TEST_F(TwoDomains, AFaultyWritersSampleDoesNotDisplaceAValidAnswer) {
  const std::string name = UniqueTopic("Answer");
  Topic<msg::LandmarkSelection> topic_a(a_, name, "state", testing::PatientQos());
  Topic<msg::LandmarkSelection> topic_b(b_, name, "state", testing::PatientQos());
  Writer<msg::LandmarkSelection> selector(a_, topic_a);
  Writer<msg::LandmarkSelection> faulty(a_, topic_a);
  Reader<msg::LandmarkSelection> shallow(b_, topic_b);  // the class's history
  Reader<msg::LandmarkSelection> deep(b_, topic_b, Partitions{}, KeepLast(topic_b.qos(), kAnswerReaderDepth));
  ASSERT_TRUE(selector.WaitForReaders(2, kPatience));
  ASSERT_TRUE(faulty.WaitForReaders(2, kPatience));
  const msg::LandmarkSelection good = ex::ExampleLandmarkSelection(4, 10);
  msg::LandmarkSelection bad = good;
  bad.records.positions.pop_back();
  selector.Write(good);
  ASSERT_TRUE(deep.WaitForData(kPatience));  // the answer is at B, neither reader took it
  BorrowArena arena;
  TopicTraits<msg::LandmarkSelection>::CType sample{};
  TopicTraits<msg::LandmarkSelection>::ToC(bad, &sample, &arena);
  ASSERT_EQ(dds_write(faulty.handle(), &sample), DDS_RETCODE_OK);  // as another implementation could
  const auto take_both = [](Reader<msg::LandmarkSelection>& reader, TakeStats* stats) {
    std::vector<msg::LandmarkSelection> delivered;
    const auto deadline = std::chrono::steady_clock::now() + kPatience;
    while (stats->rejected == 0 && std::chrono::steady_clock::now() < deadline) {
      reader.WaitForData(std::chrono::milliseconds(50));
      for (msg::LandmarkSelection& m : reader.Take(64, stats)) delivered.push_back(std::move(m));
    }
    return delivered;
  };
  TakeStats deep_stats;
  const std::vector<msg::LandmarkSelection> kept = take_both(deep, &deep_stats);
  ASSERT_EQ(kept.size(), 1u);
  EXPECT_TRUE(kept[0] == good);
  EXPECT_EQ(deep_stats.rejected, 1u);
  TakeStats shallow_stats;
  const std::vector<msg::LandmarkSelection> kept_at_depth_1 = take_both(shallow, &shallow_stats);
  ASSERT_EQ(kept_at_depth_1.size(), 1u) << "the malformed sample displaced the answer at keep-last 1";
  EXPECT_TRUE(kept_at_depth_1[0] == good);
  EXPECT_EQ(shallow_stats.rejected, 1u);
  // Refused by the admission, so not lost (Cyclone counts what a topic filter drops as lost).
  EXPECT_EQ(shallow.DroppedByDds().lost, 0u);
  EXPECT_EQ(deep.DroppedByDds().lost, 0u);
}

}  // namespace
}  // namespace perennial::dds
