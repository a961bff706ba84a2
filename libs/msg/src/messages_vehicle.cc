#include "perennial/msg/messages_vehicle.h"

#include "codec.h"

namespace perennial::msg {
namespace {

void Put(CdrWriter& w, const VehicleLink& m) {
  Put(w, m.header);
  w.WriteString(m.vehicle_id);
  w.Write<std::uint32_t>(m.downlink_budget);
}
void Get(CdrReader& r, VehicleLink* m) {
  Get(r, &m->header);
  m->vehicle_id = r.ReadString("VehicleLink.vehicle_id");
  m->downlink_budget = r.Read<std::uint32_t>("VehicleLink.downlink_budget");
}

}  // namespace

void Validate(const VehicleLink& m) { RequireNotEmpty(m.vehicle_id, "VehicleLink", "vehicle_id"); }

PERENNIAL_MSG_DEFINE_CODEC(VehicleLink, 48 + m.header.frame_id.size() + m.vehicle_id.size())

}  // namespace perennial::msg
