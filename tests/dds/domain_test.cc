#include "perennial/dds/domain.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <string>

#include "dds_test_support.h"
#include "perennial/common/error.h"
#include "perennial/dds/error.h"
#include "perennial/dds/qos.h"

namespace perennial::dds {
namespace {

using ::testing::HasSubstr;

TEST(DdsConfig, LoopbackProfileStaysOnLoopbackWithoutMulticast) {
  const std::string xml(BuiltinConfig("loopback"));
  EXPECT_THAT(xml, HasSubstr("<NetworkInterface name=\"lo\"/>"));
  EXPECT_THAT(xml, HasSubstr("<AllowMulticast>false</AllowMulticast>"));
  EXPECT_THAT(xml, HasSubstr("<Peer address=\"127.0.0.1\"/>"));
  EXPECT_THAT(xml, HasSubstr("<MaxAutoParticipantIndex>32</MaxAutoParticipantIndex>"));
  for (const char* name : {"vehicle", "cloud"}) {
    EXPECT_THAT(std::string(BuiltinConfig(name)), HasSubstr("<AllowMulticast>false"));
  }
  EXPECT_THROW(BuiltinConfig("multicast"), NotFoundError);
}

TEST(DdsConfig, TagAndExternalDomainIdAreAppended) {
  DomainOptions options;
  options.tag = "run-7";
  options.external_domain_id = 12;
  const std::string config = DomainConfig(options);
  EXPECT_EQ(config.rfind(BuiltinConfig("loopback"), 0), 0u);
  EXPECT_THAT(config, HasSubstr(",<Discovery><Tag>run-7</Tag><ExternalDomainId>12</"
                                "ExternalDomainId></Discovery>"));
}

TEST(DdsConfig, OptionsCheckNamesWhatIsWrong) {
  DomainOptions options;
  std::string why;
  EXPECT_TRUE(options.Check(&why));
  options.tag = "a<b";
  EXPECT_FALSE(options.Check(&why));
  EXPECT_THAT(why, HasSubstr("tag 'a<b'"));
  options.tag.clear();
  options.domain_id = 300;
  EXPECT_FALSE(options.Check(&why));
  EXPECT_THAT(why, HasSubstr("domain_id 300"));
  EXPECT_THROW(Domain{options}, InputError);
}

TEST(DdsDomain, InvalidXmlConfigurationGivesAClearDdsError) {
  DomainOptions options = testing::TestDomainOptions(41);
  options.config =
      "<CycloneDDS><Domain><General><NoSuchSetting>1</NoSuchSetting></General>"
      "</Domain></CycloneDDS>";
  try {
    Domain domain(options);
    FAIL() << "Cyclone accepted an unknown element";
  } catch (const DdsError& e) {
    EXPECT_EQ(e.code(), DDS_RETCODE_ERROR);
    EXPECT_THAT(e.what(), HasSubstr("dds_create_domain(41): DDS_RETCODE_ERROR"));
    EXPECT_THAT(e.what(), HasSubstr("rejected the configuration"));
  }
  options.config = "<CycloneDDS><Domain><General>";  // not even well-formed
  EXPECT_THROW(Domain{options}, DdsError);
}

TEST(DdsDomain, EveryBuiltinProfileCreatesADomain) {
  // vehicle and cloud fall back to loopback when their environment variables are unset.
  std::uint32_t id = 44;
  for (const char* profile : {"loopback", "vehicle", "cloud"}) {
    DomainOptions options = testing::TestDomainOptions(id++);
    options.config = profile;
    Domain domain(options);
    EXPECT_NO_THROW(Participant{domain}) << profile;
  }
}

TEST(DdsDomain, SameDomainIdTwiceInOneProcessIsRefused) {
  Domain first(testing::TestDomainOptions(42));
  try {
    Domain second(testing::TestDomainOptions(42));
    FAIL() << "created domain 42 twice";
  } catch (const DdsError& e) {
    EXPECT_EQ(e.code(), DDS_RETCODE_PRECONDITION_NOT_MET);
    EXPECT_THAT(e.what(), HasSubstr("already exists"));
  }
}

TEST(DdsDomain, HandlesAreMoveOnlyAndReleaseTheirEntity) {
  Domain domain(testing::TestDomainOptions(43));
  Participant participant(domain);
  const dds_entity_t handle = participant.handle();
  ASSERT_GT(handle, 0);
  {
    Participant moved = std::move(participant);
    EXPECT_EQ(moved.handle(), handle);
    EXPECT_EQ(participant.handle(), 0);  // NOLINT(bugprone-use-after-move): checking the move
  }
  // The participant is gone with `moved`: asking DDS about it now fails.
  dds_entity_t parent = dds_get_parent(handle);
  EXPECT_LT(parent, 0);
}

TEST(DdsError, NamesTheReturnCodeAndTheCall) {
  try {
    DdsCheck(DDS_RETCODE_INCONSISTENT_POLICY, "dds_create_reader(topic/x)");
    FAIL();
  } catch (const DdsError& e) {
    EXPECT_THAT(e.what(), HasSubstr("dds_create_reader(topic/x): DDS_RETCODE_INCONSISTENT_POLICY"));
  }
  EXPECT_EQ(DdsCheck(5, "count"), 5);
  EXPECT_EQ(RetcodeName(DDS_RETCODE_TIMEOUT), "DDS_RETCODE_TIMEOUT");
}

TEST(DdsQos, ProfilesSetTheDocumentedPolicies) {
  dds_reliability_kind_t reliability;
  dds_duration_t blocking;
  dds_durability_kind_t durability;
  dds_history_kind_t history;
  int32_t depth;

  QosProfileOptions options;
  const Qos stream = QosForProfile("stream", options);
  ASSERT_TRUE(dds_qget_reliability(stream.get(), &reliability, &blocking));
  EXPECT_EQ(reliability, DDS_RELIABILITY_BEST_EFFORT);
  ASSERT_TRUE(dds_qget_history(stream.get(), &history, &depth));
  EXPECT_EQ(history, DDS_HISTORY_KEEP_LAST);
  EXPECT_EQ(depth, options.stream_depth);
  dds_duration_t deadline, lifespan;
  ASSERT_TRUE(dds_qget_deadline(stream.get(), &deadline));
  ASSERT_TRUE(dds_qget_lifespan(stream.get(), &lifespan));
  EXPECT_EQ(deadline, options.stream_deadline_ns);
  EXPECT_EQ(lifespan, options.stream_lifespan_ns);

  // The odometry: as a stream, but reliable (a lost increment is not superseded) and deeper.
  const Qos integrated = QosForProfile("integrated", options);
  ASSERT_TRUE(dds_qget_reliability(integrated.get(), &reliability, &blocking));
  EXPECT_EQ(reliability, DDS_RELIABILITY_RELIABLE);
  ASSERT_TRUE(dds_qget_durability(integrated.get(), &durability));
  EXPECT_EQ(durability, DDS_DURABILITY_VOLATILE);
  ASSERT_TRUE(dds_qget_history(integrated.get(), &history, &depth));
  EXPECT_EQ(history, DDS_HISTORY_KEEP_LAST);
  EXPECT_EQ(depth, options.integrated_depth);
  ASSERT_TRUE(dds_qget_deadline(integrated.get(), &deadline));
  ASSERT_TRUE(dds_qget_lifespan(integrated.get(), &lifespan));
  EXPECT_EQ(deadline, options.stream_deadline_ns);
  EXPECT_EQ(lifespan, options.stream_lifespan_ns);

  const Qos state = QosForProfile("state", options);
  ASSERT_TRUE(dds_qget_reliability(state.get(), &reliability, &blocking));
  EXPECT_EQ(reliability, DDS_RELIABILITY_RELIABLE);
  ASSERT_TRUE(dds_qget_durability(state.get(), &durability));
  EXPECT_EQ(durability, DDS_DURABILITY_TRANSIENT_LOCAL);
  ASSERT_TRUE(dds_qget_history(state.get(), &history, &depth));
  EXPECT_EQ(history, DDS_HISTORY_KEEP_LAST);
  EXPECT_EQ(depth, 1);

  const Qos queue = QosForProfile("queue", options);
  ASSERT_TRUE(dds_qget_reliability(queue.get(), &reliability, &blocking));
  EXPECT_EQ(reliability, DDS_RELIABILITY_RELIABLE);
  EXPECT_EQ(blocking, options.queue_max_blocking_ns);
  ASSERT_TRUE(dds_qget_history(queue.get(), &history, &depth));
  EXPECT_EQ(history, DDS_HISTORY_KEEP_ALL);
  int32_t max_samples, max_instances, max_per_instance;
  ASSERT_TRUE(
      dds_qget_resource_limits(queue.get(), &max_samples, &max_instances, &max_per_instance));
  EXPECT_EQ(max_samples, options.queue_max_samples);

  const Qos copy = queue;  // deep copy
  EXPECT_TRUE(dds_qos_equal(copy.get(), queue.get()));
  EXPECT_FALSE(dds_qos_equal(copy.get(), state.get()));

  EXPECT_THROW(QosForProfile("latched"), InputError);
  options.stream_depth = 0;
  EXPECT_THROW(QosForProfile("stream", options), InputError);
  options.stream_depth = 8;
  options.integrated_depth = 0;
  EXPECT_THROW(QosForProfile("integrated", options), InputError);
}

}  // namespace
}  // namespace perennial::dds
