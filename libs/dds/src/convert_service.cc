// IDL C structs <-> domain structs for idl/perennial/msg/service.idl.
#include "convert.h"

namespace perennial::dds {

using convert::Borrow;
using convert::Copy;

static_assert(perennial_msg_LIFECYCLE_UNCONFIGURED ==
              static_cast<int>(msg::LifecycleState::kUnconfigured));
static_assert(perennial_msg_LIFECYCLE_INACTIVE == static_cast<int>(msg::LifecycleState::kInactive));
static_assert(perennial_msg_LIFECYCLE_ACTIVE == static_cast<int>(msg::LifecycleState::kActive));
static_assert(perennial_msg_LIFECYCLE_FINALIZED ==
              static_cast<int>(msg::LifecycleState::kFinalized));

void TopicTraits<msg::ServiceStatus>::ToC(const msg::ServiceStatus& in, CType* out, BorrowArena*) {
  convert::ToC(in.header, &out->header);
  out->name = Borrow(in.name);
  out->service = Borrow(in.service);
  out->host = Borrow(in.host);
  out->pid = in.pid;
  out->state = convert::EnumToC<perennial_msg_LifecycleState>(in.state);
  out->samples_in = in.samples_in;
  out->samples_out = in.samples_out;
  out->samples_rejected = in.samples_rejected;
  out->errors = in.errors;
  out->last_error = Borrow(in.last_error);
  out->detail_json = Borrow(in.detail_json);
}

msg::ServiceStatus TopicTraits<msg::ServiceStatus>::FromC(const CType& in) {
  msg::ServiceStatus out;
  out.header = convert::FromC(in.header);
  out.name = Copy(in.name);
  out.service = Copy(in.service);
  out.host = Copy(in.host);
  out.pid = in.pid;
  out.state = convert::EnumFromC<msg::LifecycleState>(in.state);
  out.samples_in = in.samples_in;
  out.samples_out = in.samples_out;
  out.samples_rejected = in.samples_rejected;
  out.errors = in.errors;
  out.last_error = Copy(in.last_error);
  out.detail_json = Copy(in.detail_json);
  msg::Validate(out);
  return out;
}

}  // namespace perennial::dds
