#pragma once
// Domain mirror of idl/perennial/msg/service.idl: the status every service publishes, with the
// Validate/Encode/Decode contract of messages.h.
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "perennial/msg/messages.h"

namespace perennial::msg {

// Values match the IDL enum (they are on the wire).
enum class LifecycleState : std::uint32_t {
  kUnconfigured = 0,
  kInactive = 1,
  kActive = 2,
  kFinalized = 3
};

// "unconfigured", "inactive", "active", "finalized".
std::string_view LifecycleStateName(LifecycleState state);

// Valid when name and service are not empty, pid > 0, state is a LifecycleState and detail_json
// is empty or a JSON object.
struct ServiceStatus {
  Header header;
  std::string name;
  std::string service;
  std::string host;
  std::int32_t pid = 0;
  LifecycleState state = LifecycleState::kUnconfigured;
  std::uint64_t samples_in = 0;
  std::uint64_t samples_out = 0;
  std::uint64_t samples_rejected = 0;
  std::uint64_t errors = 0;
  std::string last_error;
  std::string detail_json;
  friend bool operator==(const ServiceStatus&, const ServiceStatus&) = default;
};

PERENNIAL_MSG_MESSAGE(ServiceStatus, "perennial/msg/service.idl");

// Throws InputError("ServiceStatus: <field> ...") when the message breaks its contract above.
void Validate(const ServiceStatus& message);
std::vector<std::uint8_t> Encode(const ServiceStatus& message);

}  // namespace perennial::msg
