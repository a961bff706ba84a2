// IDL C structs <-> domain structs for idl/perennial/msg/upload.idl.
#include "convert.h"

namespace perennial::dds {

using convert::Borrow;
using convert::Copy;

static_assert(perennial_msg_UPLOAD_RECEIVING == static_cast<int>(msg::UploadState::kReceiving));
static_assert(perennial_msg_UPLOAD_INGESTING == static_cast<int>(msg::UploadState::kIngesting));
static_assert(perennial_msg_UPLOAD_COMMITTED == static_cast<int>(msg::UploadState::kCommitted));
static_assert(perennial_msg_UPLOAD_FAILED == static_cast<int>(msg::UploadState::kFailed));

void TopicTraits<msg::SortieChunk>::ToC(const msg::SortieChunk& in, CType* out, BorrowArena*) {
  convert::ToC(in.header, &out->header);
  out->upload_id = Borrow(in.upload_id);
  out->vehicle_id = Borrow(in.vehicle_id);
  out->sortie_name = Borrow(in.sortie_name);
  convert::ToC(in.chunk, &out->chunk);
}

msg::SortieChunk TopicTraits<msg::SortieChunk>::FromC(const CType& in) {
  msg::SortieChunk out;
  out.header = convert::FromC(in.header);
  out.upload_id = Copy(in.upload_id);
  out.vehicle_id = Copy(in.vehicle_id);
  out.sortie_name = Copy(in.sortie_name);
  out.chunk = convert::FromC(in.chunk);
  msg::Validate(out);
  return out;
}

void TopicTraits<msg::UploadStatus>::ToC(const msg::UploadStatus& in, CType* out, BorrowArena*) {
  convert::ToC(in.header, &out->header);
  out->upload_id = Borrow(in.upload_id);
  out->vehicle_id = Borrow(in.vehicle_id);
  out->state = convert::EnumToC<perennial_msg_UploadState>(in.state);
  out->chunk_count = in.chunk_count;
  out->chunks_received = in.chunks_received;
  Borrow(in.missing, &out->missing);
  out->error = Borrow(in.error);
  out->result_json = Borrow(in.result_json);
}

msg::UploadStatus TopicTraits<msg::UploadStatus>::FromC(const CType& in) {
  msg::UploadStatus out;
  out.header = convert::FromC(in.header);
  out.upload_id = Copy(in.upload_id);
  out.vehicle_id = Copy(in.vehicle_id);
  out.state = convert::EnumFromC<msg::UploadState>(in.state);
  out.chunk_count = in.chunk_count;
  out.chunks_received = in.chunks_received;
  out.missing = Copy<std::uint32_t>(in.missing);
  out.error = Copy(in.error);
  out.result_json = Copy(in.result_json);
  msg::Validate(out);
  return out;
}

}  // namespace perennial::dds
