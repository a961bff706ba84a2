#include "perennial/msg/messages_vehicle.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "message_checks.h"
#include "perennial/common/error.h"
#include "perennial/msg/cdr.h"
#include "perennial/msg/messages_testing.h"

namespace perennial::msg::testing {
namespace {

TEST(VehicleMessages, RoundTripAndTruncation) {
  ExpectRoundTrip(ExampleVehicleLink());
  // No budget, no frame: the defaults go through too.
  VehicleLink bare = ExampleVehicleLink("car-1", 0);
  bare.header = Header{};
  ExpectRoundTrip(bare);
  ExpectRoundTrip(ExampleVehicleLink("v", 0xFFFF'FFFFu));
  ExpectEveryTruncationRejected(ExampleVehicleLink());
}

TEST(VehicleMessages, TheBytesAreTheIdlMembersInOrder) {
  CdrWriter w;
  w.Write<std::int64_t>(1'403'715'273'000'000'000);
  w.WriteString("base_link");
  w.WriteString("vehicle-7");
  w.Write<std::uint32_t>(25'000);
  EXPECT_EQ(Encode(ExampleVehicleLink()), w.Finish());
}

TEST(VehicleMessages, ValidationNamesTheField) {
  ExpectEncodeRejects(ExampleVehicleLink(""), "VehicleLink: vehicle_id is empty");

  CdrWriter w;
  w.Write<std::int64_t>(1);
  w.WriteString("base_link");
  w.WriteString("");
  w.Write<std::uint32_t>(25'000);
  ExpectDecodeRejects<VehicleLink>(w.Finish(), "VehicleLink: vehicle_id is empty");
  // Another type's bytes do not decode as a link (here the rig's trailing members are left over).
  EXPECT_THROW(Decode<VehicleLink>(Encode(ExampleRig("vehicle-7"))), InputError);
}

}  // namespace
}  // namespace perennial::msg::testing
