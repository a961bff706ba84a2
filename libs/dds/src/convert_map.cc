// IDL C structs <-> domain structs for idl/perennial/msg/map.idl.
#include "convert.h"

namespace perennial::dds {

using convert::Borrow;
using convert::Copy;
using convert::EnumFromC;
using convert::EnumToC;

static_assert(perennial_msg_COMMIT_OBSERVATION_SESSION ==
              static_cast<int>(msg::CommitKind::kObservationSession));
static_assert(perennial_msg_COMMIT_RICH_SESSION == static_cast<int>(msg::CommitKind::kRichSession));
static_assert(perennial_msg_COMMIT_REMOVAL == static_cast<int>(msg::CommitKind::kRemoval));
static_assert(perennial_msg_SOLVER_CBC == static_cast<int>(msg::SummarizationSolver::kCbc));
static_assert(perennial_msg_SOLVER_IPOPT == static_cast<int>(msg::SummarizationSolver::kIpopt));

void TopicTraits<msg::MapVersion>::ToC(const msg::MapVersion& in, CType* out, BorrowArena*) {
  convert::ToC(in.header, &out->header);
  out->map_id = Borrow(in.map_id);
  out->version = in.version;
  out->session_count = in.session_count;
  out->vertex_count = in.vertex_count;
  out->landmark_count = in.landmark_count;
  out->change = Borrow(in.change);
}

msg::MapVersion TopicTraits<msg::MapVersion>::FromC(const CType& in) {
  msg::MapVersion out;
  out.header = convert::FromC(in.header);
  out.map_id = Copy(in.map_id);
  out.version = in.version;
  out.session_count = in.session_count;
  out.vertex_count = in.vertex_count;
  out.landmark_count = in.landmark_count;
  out.change = Copy(in.change);
  msg::Validate(out);
  return out;
}

void TopicTraits<msg::CommitRequest>::ToC(const msg::CommitRequest& in, CType* out, BorrowArena*) {
  convert::ToC(in.header, &out->header);
  out->commit_id = Borrow(in.commit_id);
  out->sender = Borrow(in.sender);
  out->map_id = Borrow(in.map_id);
  out->base_version = in.base_version;
  out->kind = EnumToC<perennial_msg_CommitKind>(in.kind);
  convert::ToC(in.payload, &out->payload);
}

msg::CommitRequest TopicTraits<msg::CommitRequest>::FromC(const CType& in) {
  msg::CommitRequest out;
  out.header = convert::FromC(in.header);
  out.commit_id = Copy(in.commit_id);
  out.sender = Copy(in.sender);
  out.map_id = Copy(in.map_id);
  out.base_version = in.base_version;
  out.kind = EnumFromC<msg::CommitKind>(in.kind);
  out.payload = convert::FromC(in.payload);
  msg::Validate(out);
  return out;
}

void TopicTraits<msg::CommitResult>::ToC(const msg::CommitResult& in, CType* out, BorrowArena*) {
  convert::ToC(in.header, &out->header);
  out->commit_id = Borrow(in.commit_id);
  out->accepted = in.accepted;
  out->stale = in.stale;
  out->map_version = in.map_version;
  out->reason = Borrow(in.reason);
}

msg::CommitResult TopicTraits<msg::CommitResult>::FromC(const CType& in) {
  msg::CommitResult out;
  out.header = convert::FromC(in.header);
  out.commit_id = Copy(in.commit_id);
  out.accepted = in.accepted;
  out.stale = in.stale;
  out.map_version = in.map_version;
  out.reason = Copy(in.reason);
  msg::Validate(out);
  return out;
}

void TopicTraits<msg::MapRequest>::ToC(const msg::MapRequest& in, CType* out, BorrowArena*) {
  convert::ToC(in.header, &out->header);
  out->requester = Borrow(in.requester);
  out->map_id = Borrow(in.map_id);
  out->have_version = in.have_version;
}

msg::MapRequest TopicTraits<msg::MapRequest>::FromC(const CType& in) {
  msg::MapRequest out;
  out.header = convert::FromC(in.header);
  out.requester = Copy(in.requester);
  out.map_id = Copy(in.map_id);
  out.have_version = in.have_version;
  msg::Validate(out);
  return out;
}

void TopicTraits<msg::MapChunk>::ToC(const msg::MapChunk& in, CType* out, BorrowArena*) {
  convert::ToC(in.header, &out->header);
  out->requester = Borrow(in.requester);
  out->map_id = Borrow(in.map_id);
  out->version = in.version;
  out->base_version = in.base_version;
  out->delta = in.delta;
  convert::ToC(in.data, &out->data);
}

msg::MapChunk TopicTraits<msg::MapChunk>::FromC(const CType& in) {
  msg::MapChunk out;
  out.header = convert::FromC(in.header);
  out.requester = Copy(in.requester);
  out.map_id = Copy(in.map_id);
  out.version = in.version;
  out.base_version = in.base_version;
  out.delta = in.delta;
  out.data = convert::FromC(in.data);
  msg::Validate(out);
  return out;
}

void TopicTraits<msg::SummarizeRequest>::ToC(const msg::SummarizeRequest& in, CType* out,
                                             BorrowArena*) {
  convert::ToC(in.header, &out->header);
  out->request_id = Borrow(in.request_id);
  out->map_id = Borrow(in.map_id);
  out->map_version = in.map_version;
  out->budget = in.budget;
  out->solver = EnumToC<perennial_msg_SummarizationSolver>(in.solver);
  out->time_limit_s = in.time_limit_s;
}

msg::SummarizeRequest TopicTraits<msg::SummarizeRequest>::FromC(const CType& in) {
  msg::SummarizeRequest out;
  out.header = convert::FromC(in.header);
  out.request_id = Copy(in.request_id);
  out.map_id = Copy(in.map_id);
  out.map_version = in.map_version;
  out.budget = in.budget;
  out.solver = EnumFromC<msg::SummarizationSolver>(in.solver);
  out.time_limit_s = in.time_limit_s;
  msg::Validate(out);
  return out;
}

void TopicTraits<msg::SummarizeResult>::ToC(const msg::SummarizeResult& in, CType* out,
                                            BorrowArena*) {
  convert::ToC(in.header, &out->header);
  out->request_id = Borrow(in.request_id);
  out->ok = in.ok;
  out->map_version = in.map_version;
  out->result_json = Borrow(in.result_json);
  out->error = Borrow(in.error);
}

msg::SummarizeResult TopicTraits<msg::SummarizeResult>::FromC(const CType& in) {
  msg::SummarizeResult out;
  out.header = convert::FromC(in.header);
  out.request_id = Copy(in.request_id);
  out.ok = in.ok;
  out.map_version = in.map_version;
  out.result_json = Copy(in.result_json);
  out.error = Copy(in.error);
  msg::Validate(out);
  return out;
}

}  // namespace perennial::dds
