#include "perennial/msg/messages_service.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "message_checks.h"
#include "perennial/common/error.h"
#include "perennial/msg/messages_testing.h"

namespace perennial::msg::testing {
namespace {

TEST(ServiceMessages, RoundTripAndTruncation) {
  ExpectRoundTrip(ExampleServiceStatus());
  ServiceStatus bare = ExampleServiceStatus("odometry-v7");
  bare.host.clear();
  bare.last_error.clear();
  bare.detail_json.clear();
  bare.state = LifecycleState::kUnconfigured;
  ExpectRoundTrip(bare);
  ExpectEveryTruncationRejected(ExampleServiceStatus());
}

TEST(ServiceMessages, ValidationNamesTheField) {
  ServiceStatus m = ExampleServiceStatus();
  m.name.clear();
  ExpectEncodeRejects(m, "ServiceStatus: name is empty");
  m = ExampleServiceStatus();
  m.service.clear();
  ExpectEncodeRejects(m, "ServiceStatus: service is empty");
  m = ExampleServiceStatus();
  m.pid = 0;
  ExpectEncodeRejects(m, "ServiceStatus: pid 0 is not a process id");
  m = ExampleServiceStatus();
  m.detail_json = "vehicles=2";
  ExpectEncodeRejects(m, "ServiceStatus: detail_json is not a JSON object");

  Bytes bytes = Encode(ExampleServiceStatus());
  Patch<std::int32_t>(&bytes, 4242, -1);
  ExpectDecodeRejects<ServiceStatus>(bytes, "ServiceStatus: pid -1");
  bytes = Encode(ExampleServiceStatus());
  Patch<std::uint64_t>(&bytes, 0x0000'0002'0000'1092, 0x0000'0009'0000'1092);  // pid, state
  ExpectDecodeRejects<ServiceStatus>(bytes, "ServiceStatus: state 9");
}

TEST(ServiceMessages, StateNames) {
  EXPECT_EQ(LifecycleStateName(LifecycleState::kUnconfigured), "unconfigured");
  EXPECT_EQ(LifecycleStateName(LifecycleState::kInactive), "inactive");
  EXPECT_EQ(LifecycleStateName(LifecycleState::kActive), "active");
  EXPECT_EQ(LifecycleStateName(LifecycleState::kFinalized), "finalized");
}

}  // namespace
}  // namespace perennial::msg::testing
