// IDL C structs <-> domain structs for idl/perennial/msg/chunk.idl.
#include "convert.h"

namespace perennial::dds::convert {

void ToC(const msg::Chunk& in, perennial_msg_Chunk* out) {
  out->index = in.index;
  out->count = in.count;
  out->offset = in.offset;
  out->total_bytes = in.total_bytes;
  out->crc32 = in.crc32;
  out->total_crc32 = in.total_crc32;
  Borrow(in.data, &out->data);
}

msg::Chunk FromC(const perennial_msg_Chunk& in) {
  msg::Chunk out;
  out.index = in.index;
  out.count = in.count;
  out.offset = in.offset;
  out.total_bytes = in.total_bytes;
  out.crc32 = in.crc32;
  out.total_crc32 = in.total_crc32;
  out.data = Copy<std::uint8_t>(in.data);
  return out;
}

}  // namespace perennial::dds::convert
