#pragma once
// Landmark ids packed for the downlink (idl/perennial/msg/localization.idl): a strictly ascending
// list of ids >= 0 as LEB128 varints (7 bits a byte, the high bit set on every byte but the last),
// the first id itself, then each gap minus one. Ids of one map region are dense, so most take one
// or two bytes instead of the eight of an int64.
#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

namespace perennial::msg {

// Throws InputError when `ids` is not strictly ascending or holds a negative id.
std::vector<std::uint8_t> PackIds(std::span<const std::int64_t> ids);
// Throws InputError("<where>: ...") for a truncated varint, one longer than 10 bytes, or an id
// beyond INT64_MAX.
std::vector<std::int64_t> UnpackIds(std::span<const std::uint8_t> packed, std::string_view where);
// How many ids `packed` holds (its bytes without the high bit); no check.
std::size_t PackedIdCount(std::span<const std::uint8_t> packed);

}  // namespace perennial::msg
