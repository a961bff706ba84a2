#pragma once
// Domain mirror of idl/perennial/msg/vehicle.idl: what a vehicle announces about its link, with
// the Validate/Encode/Decode contract of messages.h.
#include <cstdint>
#include <string>
#include <vector>

#include "perennial/msg/messages.h"

namespace perennial::msg {

// The vehicle's downlink, latched per vehicle: downlink_budget is the bytes per second its link
// allows for the landmark selector's answers (0: no budget). The pose solver forwards it in every
// LocalizationRequest.downlink_budget. Valid when vehicle_id is not empty.
struct VehicleLink {
  Header header;
  std::string vehicle_id;
  std::uint32_t downlink_budget = 0;
  friend bool operator==(const VehicleLink&, const VehicleLink&) = default;
};

PERENNIAL_MSG_MESSAGE(VehicleLink, "perennial/msg/vehicle.idl");

// Throws InputError("VehicleLink: <field> ...") when the message breaks its contract above.
void Validate(const VehicleLink& message);
std::vector<std::uint8_t> Encode(const VehicleLink& message);

}  // namespace perennial::msg
