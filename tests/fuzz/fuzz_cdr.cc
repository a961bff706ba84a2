// fuzz_cdr: the CDR decoders of every topic type (msg::Decode<T>, which validates), and the packed
// id lists. The first byte picks the type (modulo the number of types, cdr_types.h), the rest is
// the CDR sample as DDS delivers it.
//
// Beyond not crashing: a sample that decodes is valid, so Encode must take it, and its encoding
// must decode again to a message that encodes to the same bytes (a decoder that accepts what the
// encoder could never write, or reads a field differently, breaks this).
#include <cstdint>
#include <cstdlib>
#include <span>
#include <utility>
#include <vector>

#include "cdr_types.h"
#include "perennial/common/error.h"
#include "perennial/msg/packed_ids.h"

namespace {

using perennial::InputError;

template <typename T>
void DecodeOne(std::span<const uint8_t> bytes) {
  T message;
  try {
    message = perennial::msg::Decode<T>(bytes);
  } catch (const InputError&) {
    return;
  }
  const std::vector<uint8_t> encoded = Encode(message);
  if (Encode(perennial::msg::Decode<T>(encoded)) != encoded) std::abort();
}

template <size_t... I>
void Dispatch(size_t selector, std::span<const uint8_t> bytes, std::index_sequence<I...>) {
  ((selector == I ? DecodeOne<std::tuple_element_t<I, perennial::fuzz::CdrTypes>>(bytes) : void()), ...);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const size_t selector = data[0] % (perennial::fuzz::kCdrTypeCount + 1);
  const std::span<const uint8_t> bytes(data + 1, size - 1);
  if (selector == perennial::fuzz::kPackedIdsSelector) {
    try {
      const std::vector<int64_t> ids = perennial::msg::UnpackIds(bytes, "fuzz");
      if (perennial::msg::UnpackIds(perennial::msg::PackIds(ids), "fuzz") != ids) std::abort();
    } catch (const InputError&) {
    }
    return 0;
  }
  Dispatch(selector, bytes, std::make_index_sequence<perennial::fuzz::kCdrTypeCount>());
  return 0;
}
