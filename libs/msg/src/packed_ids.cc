#include "perennial/msg/packed_ids.h"

#include <limits>
#include <string>

#include "perennial/common/error.h"

namespace perennial::msg {
namespace {

constexpr std::uint64_t kMaxId =
    static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max());
// A uint64 takes at most 10 LEB128 bytes (7 * 9 = 63 bits, the tenth byte holds bit 63).
constexpr std::size_t kMaxVarintBytes = 10;

void PutVarint(std::uint64_t value, std::vector<std::uint8_t>* out) {
  while (value >= 0x80) {
    out->push_back(static_cast<std::uint8_t>(value | 0x80));
    value >>= 7;
  }
  out->push_back(static_cast<std::uint8_t>(value));
}

[[noreturn]] void Fail(std::string_view where, const std::string& why) {
  throw InputError(std::string(where) + ": " + why);
}

}  // namespace

std::vector<std::uint8_t> PackIds(std::span<const std::int64_t> ids) {
  std::vector<std::uint8_t> out;
  out.reserve(ids.size() + 8);
  for (std::size_t i = 0; i < ids.size(); ++i) {
    if (ids[i] < 0) {
      Fail("PackIds", "ids[" + std::to_string(i) + "] is " + std::to_string(ids[i]) +
                          ", not a landmark id (>= 0)");
    }
    if (i == 0) {
      PutVarint(static_cast<std::uint64_t>(ids[0]), &out);
      continue;
    }
    if (ids[i] <= ids[i - 1]) {
      Fail("PackIds", "ids[" + std::to_string(i) + "] = " + std::to_string(ids[i]) +
                          " does not ascend from ids[" + std::to_string(i - 1) +
                          "] = " + std::to_string(ids[i - 1]));
    }
    PutVarint(static_cast<std::uint64_t>(ids[i]) - static_cast<std::uint64_t>(ids[i - 1]) - 1,
              &out);
  }
  return out;
}

std::vector<std::int64_t> UnpackIds(std::span<const std::uint8_t> packed, std::string_view where) {
  std::vector<std::int64_t> ids;
  ids.reserve(PackedIdCount(packed));
  std::size_t at = 0;
  while (at < packed.size()) {
    const std::size_t start = at;
    const std::string which =
        "id " + std::to_string(ids.size()) + " (byte " + std::to_string(start) + ")";
    std::uint64_t value = 0;
    bool beyond_uint64 = false;
    for (std::size_t k = 0;; ++k) {
      if (k == kMaxVarintBytes) Fail(where, which + " is a varint longer than 10 bytes");
      if (at == packed.size()) {
        Fail(where, which + " is truncated: the packed ids end inside its varint");
      }
      const std::uint8_t byte = packed[at++];
      const std::uint64_t bits = byte & 0x7f;
      // The tenth byte holds bit 63 alone; more is past 2^64 (and so past INT64_MAX).
      if (k == kMaxVarintBytes - 1 && bits > 1) beyond_uint64 = true;
      value |= bits << (7 * k);
      if ((byte & 0x80) == 0) break;
    }
    if (beyond_uint64) Fail(where, which + " is beyond INT64_MAX");
    std::uint64_t id = value;
    if (!ids.empty()) {
      const auto previous = static_cast<std::uint64_t>(ids.back());
      // id = previous + 1 + value, which must not pass INT64_MAX.
      if (value >= kMaxId - previous) {
        Fail(where, which + ": the gap " + std::to_string(value) + " + 1 after " +
                        std::to_string(previous) + " is beyond INT64_MAX");
      }
      id = previous + 1 + value;
    }
    if (id > kMaxId) Fail(where, which + " " + std::to_string(id) + " is beyond INT64_MAX");
    ids.push_back(static_cast<std::int64_t>(id));
  }
  return ids;
}

std::size_t PackedIdCount(std::span<const std::uint8_t> packed) {
  std::size_t count = 0;
  for (const std::uint8_t byte : packed) count += (byte & 0x80) == 0 ? 1 : 0;
  return count;
}

}  // namespace perennial::msg
