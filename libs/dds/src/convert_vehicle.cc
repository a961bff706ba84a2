// IDL C structs <-> domain structs for idl/perennial/msg/vehicle.idl.
#include "convert.h"

namespace perennial::dds {

using convert::Borrow;
using convert::Copy;

void TopicTraits<msg::VehicleLink>::ToC(const msg::VehicleLink& in, CType* out, BorrowArena*) {
  convert::ToC(in.header, &out->header);
  out->vehicle_id = Borrow(in.vehicle_id);
  out->downlink_budget = in.downlink_budget;
}

msg::VehicleLink TopicTraits<msg::VehicleLink>::FromC(const CType& in) {
  msg::VehicleLink out;
  out.header = convert::FromC(in.header);
  out.vehicle_id = Copy(in.vehicle_id);
  out.downlink_budget = in.downlink_budget;
  msg::Validate(out);
  return out;
}

}  // namespace perennial::dds
