// The fleet's DDS Security policy (deploy/security/make-fleet.sh: governance and grants) enforced by
// Cyclone DDS's plugins, with participants of several identities in one process, each in a domain
// of its own (Cyclone's access control keeps one set of local permissions per domain), on the
// loopback profile under this process's discovery tag. Each refusal has its control: the same
// thing done by the identity that is allowed, or without security, works.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <ctime>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "../dds/dds_test_support.h"
#include "perennial/dds/topics.h"
#include "perennial/msg/messages_testing.h"
#include "perennial/testing/suite_set_up.h"
#include "security_fleet.h"

namespace perennial::dds {
namespace {

namespace fs = std::filesystem;
namespace ex = ::perennial::msg::testing;
using testing::kPatience;
using testing::TestDomainOptions;

// How long a test watches for something that must not happen. Discovery and delivery on
// loopback take well under a second when they are allowed (the controls wait for them first),
// so 3 s without them is a refusal, not a slow machine.
constexpr auto kQuiet = std::chrono::seconds(3);

class SecurityFleet : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { set_up_.Run(&Prepare); }
  static void Prepare() {
    if (!perennial::testing::HaveOpenssl()) GTEST_SKIP() << "openssl is absent (make-fleet.sh needs it)";
    dir_ = new fs::path(fs::temp_directory_path() / ("perennial_security_fleet_" + std::to_string(::getpid())));
    fs::remove_all(*dir_);
    const std::string out = " --out " + perennial::testing::ShellQuote(dir_->string());
    perennial::testing::MakeFleet(out + " --vehicle car-a --vehicle car-b");
    // The same CAs, one more vehicle whose grant ended years ago.
    perennial::testing::MakeFleet(out +
                                  " --no-cloud --vehicle car-expired --grant-not-before 2020-01-01T00:00:00 "
                                  "--grant-not-after 2021-01-01T00:00:00");
  }
  static void TearDownTestSuite() {
    if (dir_ != nullptr) fs::remove_all(*dir_);
    delete dir_;
    dir_ = nullptr;
  }
  void SetUp() override { set_up_.Check(); }

  // A DDS stack with `identity`'s credentials ("" for none: the plain loopback profile).
  struct Stack {
    Stack(std::uint32_t local_id, const std::string& identity)
        : domain(Options(local_id, identity)), participant(domain) {}
    static DomainOptions Options(std::uint32_t local_id, const std::string& identity) {
      DomainOptions options = TestDomainOptions(local_id);
      if (!identity.empty()) options.config = perennial::testing::IdentityConfig(*dir_, identity);
      return options;
    }
    Domain domain;
    Participant participant;
  };
  std::unique_ptr<Stack> Make(const std::string& identity) {
    return std::make_unique<Stack>(next_domain_++, identity);
  }

  // Takes from `reader` until a sample arrives or `patience` passed.
  template <TopicType T>
  static std::vector<T> TakeWithin(Reader<T>& reader, std::chrono::nanoseconds patience) {
    const auto deadline = std::chrono::steady_clock::now() + patience;
    std::vector<T> got;
    while (got.empty() && std::chrono::steady_clock::now() < deadline) {
      if (!reader.WaitForData(deadline - std::chrono::steady_clock::now())) break;
      got = reader.Take();
    }
    return got;
  }

  // The endpoints on `topic` a DCPSPublication or DCPSSubscription reader knows.
  static int EndpointsOn(dds_entity_t builtin_reader, std::string_view topic) {
    void* samples[64] = {};
    dds_sample_info_t infos[64];
    const dds_return_t n = DdsCheck(dds_read(builtin_reader, samples, infos, 64, 64), "dds_read(builtin)");
    int count = 0;
    for (dds_return_t i = 0; i < n; ++i) {
      const auto* e = static_cast<const dds_builtintopic_endpoint_t*>(samples[i]);
      if (infos[i].valid_data && e->topic_name != nullptr && topic == e->topic_name) ++count;
    }
    dds_return_loan(builtin_reader, samples, n);
    return count;
  }

  static perennial::testing::SuiteSetUp set_up_;
  static fs::path* dir_;
  std::uint32_t next_domain_ = 1;
};
perennial::testing::SuiteSetUp SecurityFleet::set_up_;
fs::path* SecurityFleet::dir_ = nullptr;

// The map store's latched version, which any late joiner of an open mesh gets: a participant
// without credentials neither discovers the secured endpoints nor reads it, and what it writes
// reaches no secured reader; the same plain participant reads an open writer on the same topic.
TEST_F(SecurityFleet, AnUnauthenticatedParticipantDiscoversNothingAndReadsNothing) {
  auto store = Make("map-store");
  Topic<msg::MapVersion> store_topic(store->participant, topics::kMapVersion);
  Writer<msg::MapVersion> store_writer(store->participant, store_topic);
  store_writer.Write(ex::ExampleMapVersion("secured", 7));
  auto vehicle = Make("car-a");
  Topic<msg::MapVersion> vehicle_topic(vehicle->participant, topics::kMapVersion);
  Reader<msg::MapVersion> vehicle_reader(vehicle->participant, vehicle_topic);
  // Control: an authenticated reader with a grant gets it (transient-local, as a late joiner).
  const std::vector<msg::MapVersion> granted = TakeWithin(vehicle_reader, kPatience);
  ASSERT_EQ(granted.size(), 1u);
  EXPECT_EQ(granted[0].map_id, "secured");

  auto plain = Make("");
  Topic<msg::MapVersion> plain_topic(plain->participant, topics::kMapVersion);
  Reader<msg::MapVersion> plain_reader(plain->participant, plain_topic);
  Writer<msg::MapVersion> plain_writer(plain->participant, plain_topic);
  // What the plain participant discovers of the map version's endpoints, its own included.
  const Entity publications(DdsCheck(
      dds_create_reader(plain->participant.handle(), DDS_BUILTIN_TOPIC_DCPSPUBLICATION, nullptr, nullptr),
      "dds_create_reader(DCPSPublication)"));
  const Entity subscriptions(DdsCheck(
      dds_create_reader(plain->participant.handle(), DDS_BUILTIN_TOPIC_DCPSSUBSCRIPTION, nullptr, nullptr),
      "dds_create_reader(DCPSSubscription)"));
  plain_writer.Write(ex::ExampleMapVersion("unauthenticated", 9));
  // Everything the plain reader gets for a while: its own participant's sample only.
  std::vector<std::string> seen;
  const auto deadline = std::chrono::steady_clock::now() + kQuiet;
  while (std::chrono::steady_clock::now() < deadline) {
    if (!plain_reader.WaitForData(deadline - std::chrono::steady_clock::now())) break;
    for (const msg::MapVersion& m : plain_reader.Take()) seen.push_back(m.map_id);
  }
  EXPECT_EQ(seen, std::vector<std::string>{"unauthenticated"}) << "the plain participant read a secured writer";
  EXPECT_TRUE(vehicle_reader.Take().empty()) << "a secured reader took the unauthenticated participant's sample";
  EXPECT_EQ(store_writer.MatchedReaders(), 1u) << "the map store matched a reader other than the vehicle's";
  // Discovery: only its own writer and reader of the topic. (Participants themselves announce
  // their existence, identity token and locators in the clear, SPDP, as the DDS Security spec has
  // it, so that peers can start the handshake; every endpoint goes over the encrypted secure
  // discovery, which the plain participant cannot join.)
  EXPECT_EQ(EndpointsOn(publications.handle(), topics::kMapVersion.name), 1) << "it discovered the map store's writer";
  EXPECT_EQ(EndpointsOn(subscriptions.handle(), topics::kMapVersion.name), 1) << "it discovered the vehicle's reader";

  // Control: without security on the writer's side the same plain reader reads.
  auto open = Make("");
  Topic<msg::MapVersion> open_topic(open->participant, topics::kMapVersion);
  Writer<msg::MapVersion> open_writer(open->participant, open_topic);
  open_writer.Write(ex::ExampleMapVersion("open", 3));
  bool read_open = false;
  const auto open_deadline = std::chrono::steady_clock::now() + kPatience;
  while (!read_open && std::chrono::steady_clock::now() < open_deadline) {
    if (!plain_reader.WaitForData(open_deadline - std::chrono::steady_clock::now())) break;
    for (const msg::MapVersion& m : plain_reader.Take()) read_open = read_open || m.map_id == "open";
  }
  EXPECT_TRUE(read_open) << "the plain participant did not read an open writer: the refusal above proves nothing";
  EXPECT_EQ(EndpointsOn(publications.handle(), topics::kMapVersion.name), 2) << "it did not discover the open writer";
}

// Vehicle A's grant is its partition: its reader of the downlink in B's partition (or in every
// vehicle's, "vehicle/*") and a commit writer are refused where they are made; B reads the
// selector's answer to B, and ingest may commit.
TEST_F(SecurityFleet, VehicleACannotReadVehicleBsDownlinkNorWriteACommit) {
  auto selector = Make("landmark-selector");
  Topic<msg::LandmarkSelection> selector_topic(selector->participant, topics::kLandmarkSelection);
  Writer<msg::LandmarkSelection> to_b(selector->participant, selector_topic, VehiclePartition("car-b"));
  auto car_a = Make("car-a");
  Topic<msg::LandmarkSelection> a_topic(car_a->participant, topics::kLandmarkSelection);
  const auto refused = [](auto&& make, const std::string& what) {
    try {
      make();
      ADD_FAILURE() << what << " was allowed";
    } catch (const DdsError& e) {
      EXPECT_EQ(e.code(), DDS_RETCODE_NOT_ALLOWED_BY_SECURITY) << what << ": " << e.what();
    }
  };
  refused([&] { Reader<msg::LandmarkSelection> r(car_a->participant, a_topic, VehiclePartition("car-b")); },
          "car-a's reader of car-b's downlink");
  refused([&] { Reader<msg::LandmarkSelection> r(car_a->participant, a_topic, AllVehiclesPartition()); },
          "car-a's reader of every vehicle's downlink (vehicle/*)");
  refused([&] { Topic<msg::CommitRequest> t(car_a->participant, topics::kMapCommit); }, "car-a's commit topic");
  refused([&] { Writer<msg::LandmarkSelection> w(car_a->participant, a_topic, VehiclePartition("car-a")); },
          "car-a's writer of its own downlink (only the selector answers)");
  // Its own downlink it may read.
  Reader<msg::LandmarkSelection> a_own(car_a->participant, a_topic, VehiclePartition("car-a"));

  // Controls: B reads what the selector sends B; ingest makes a commit writer and it matches the
  // map store's reader.
  auto car_b = Make("car-b");
  Topic<msg::LandmarkSelection> b_topic(car_b->participant, topics::kLandmarkSelection);
  Reader<msg::LandmarkSelection> b_reader(car_b->participant, b_topic, VehiclePartition("car-b"));
  ASSERT_TRUE(to_b.WaitForReaders(1, kPatience)) << "car-b's reader never matched the selector";
  msg::LandmarkSelection answer = ex::ExampleLandmarkSelection(12, 40);
  answer.vehicle_id = "car-b";
  to_b.Write(answer);
  const std::vector<msg::LandmarkSelection> got = TakeWithin(b_reader, kPatience);
  ASSERT_EQ(got.size(), 1u);
  EXPECT_TRUE(got[0] == answer);
  EXPECT_TRUE(a_own.Take().empty()) << "car-a's reader got car-b's downlink";

  auto ingest = Make("ingest");
  auto store = Make("map-store");
  Topic<msg::CommitRequest> ingest_topic(ingest->participant, topics::kMapCommit);
  Writer<msg::CommitRequest> commits(ingest->participant, ingest_topic);
  Topic<msg::CommitRequest> store_topic(store->participant, topics::kMapCommit);
  Reader<msg::CommitRequest> store_reader(store->participant, store_topic);
  EXPECT_TRUE(commits.WaitForReaders(1, kPatience)) << "ingest's commit writer never matched the map store";
  // Only the map store publishes versions and snapshots: ingest's are refused.
  refused([&] {
    Topic<msg::MapVersion> t(ingest->participant, topics::kMapVersion);
    Writer<msg::MapVersion> w(ingest->participant, t);
  }, "ingest's map version writer");
  refused([&] {
    Topic<msg::MapChunk> t(ingest->participant, topics::kMapChunk);
    Writer<msg::MapChunk> w(ingest->participant, t);
  }, "ingest's map chunk writer");
}

// A grant whose validity ended, though signed by the fleet's permissions CA, is refused when the
// participant is made; a vehicle of the same fleet with a current grant is not.
TEST_F(SecurityFleet, AnExpiredGrantIsRefused) {
  try {
    auto expired = Make("car-expired");
    ADD_FAILURE() << "a participant with an expired grant was created";
  } catch (const DdsError& e) {
    EXPECT_NE(std::string(e.what()).find("dds_create_participant"), std::string::npos) << e.what();
  }
  EXPECT_NO_THROW(Make("car-a"));
}

// A grant that ends while its participant runs: Cyclone's access control arms a timer at the
// grant's not_after, and the peers then drop the participant, so the map store's writer loses the
// vehicle's reader and what it writes after that no longer reaches the vehicle.
TEST_F(SecurityFleet, AGrantThatEndsWhileInUseIsRevoked) {
  const auto utc = [](std::chrono::system_clock::time_point t) {
    const std::time_t seconds = std::chrono::system_clock::to_time_t(t);
    std::tm tm{};
    gmtime_r(&seconds, &tm);
    char text[32];
    std::strftime(text, sizeof(text), "%Y-%m-%dT%H:%M:%S", &tm);
    return std::string(text);
  };
  // Long enough to authenticate and match on a loaded machine (the control below), short for a test.
  constexpr auto kValidFor = std::chrono::seconds(6);
  const auto now = std::chrono::system_clock::now();
  // Whole seconds: the grant's times have no fraction.
  const auto ends = std::chrono::floor<std::chrono::seconds>(now + kValidFor);
  perennial::testing::MakeFleet(" --out " + perennial::testing::ShellQuote(dir_->string()) +
                                " --no-cloud --vehicle car-short --grant-not-before " +
                                utc(now - std::chrono::minutes(1)) + " --grant-not-after " + utc(ends));
  auto store = Make("map-store");
  Topic<msg::MapVersion> store_topic(store->participant, topics::kMapVersion);
  Writer<msg::MapVersion> store_writer(store->participant, store_topic);
  auto car = Make("car-short");
  Topic<msg::MapVersion> car_topic(car->participant, topics::kMapVersion);
  Reader<msg::MapVersion> car_reader(car->participant, car_topic);
  ASSERT_TRUE(store_writer.WaitForReaders(1, kPatience)) << "the vehicle never matched while its grant was valid";
  ASSERT_LT(std::chrono::system_clock::now(), ends) << "matched only after the grant ended: a slower machine needs a longer kValidFor";
  store_writer.Write(ex::ExampleMapVersion("before", 1));
  ASSERT_EQ(TakeWithin(car_reader, kPatience).size(), 1u);

  // The writer's matched-reader count, watched on a waitset until it drops to zero.
  const dds_entity_t writer = store_writer.handle();
  DdsCheck(dds_set_status_mask(writer, DDS_PUBLICATION_MATCHED_STATUS), "dds_set_status_mask");
  const Entity waitset(DdsCheck(dds_create_waitset(store->participant.handle()), "dds_create_waitset"));
  DdsCheck(dds_waitset_attach(waitset.handle(), writer, 0), "dds_waitset_attach");
  const auto deadline = std::chrono::system_clock::now() + kValidFor + kPatience;
  bool dropped = false;
  while (!dropped && std::chrono::system_clock::now() < deadline) {
    dds_publication_matched_status_t status{};
    DdsCheck(dds_get_publication_matched_status(writer, &status), "dds_get_publication_matched_status");
    dropped = status.current_count == 0;
    if (!dropped) {
      const auto left = std::chrono::duration_cast<std::chrono::nanoseconds>(deadline - std::chrono::system_clock::now());
      dds_waitset_wait(waitset.handle(), nullptr, 0, std::max<int64_t>(left.count(), 0));
    }
  }
  EXPECT_TRUE(dropped) << "the vehicle's reader still matched " << kPatience.count() << " s after its grant ended";
  EXPECT_GE(std::chrono::system_clock::now(), ends) << "dropped before the grant ended";
  store_writer.Write(ex::ExampleMapVersion("after", 2));
  for (const msg::MapVersion& m : TakeWithin(car_reader, kQuiet)) {
    EXPECT_NE(m.map_id, "after") << "the vehicle read a sample written after its grant ended";
  }
}

// Every topic of the table is granted to some identity, so that a topic added to topics.h without
// a rule in make-fleet.sh fails here rather than as a service that cannot start secured.
TEST_F(SecurityFleet, EveryTopicOfTheMeshIsGrantedToSomeone) {
  std::string grants;
  for (const char* id : {"car-a", "map-store", "landmark-selector", "ingest", "summarizer", "operator"}) {
    grants += perennial::testing::ReadText(*dir_ / "identities" / id / "permissions.xml");
  }
  for (const TopicInfo& info : AllTopics()) {
    EXPECT_NE(grants.find("<topic>" + std::string(info.name) + "</topic>"), std::string::npos)
        << info.name << " is in no grant of deploy/security/make-fleet.sh";
  }
}

}  // namespace
}  // namespace perennial::dds
