// fuzz_snapshot: the Protobuf payloads of the map (map::DecodeSnapshot, DecodeDelta and
// DecodeCommit), and ApplyDelta of a decoded delta.
//
// Input: a selector byte, then the bytes. Selector % 3 picks snapshot, delta or commit; bit 2
// (selector & 4) says the bytes are a payload's body only, which the target seals in the envelope
// with the right length and CRC-32 first: random damage almost never passes the checksum, so
// without this the fuzzer would test the envelope alone and never the body's decoder.
// fuzz_make_seeds writes both forms.
//
// Beyond not crashing: what decodes encodes to bytes that decode again to the same encoding.
#include <zlib.h>

#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>
#include <utility>

#include "perennial/common/error.h"
#include "perennial/map/commit.h"
#include "perennial/map/delta.h"
#include "perennial/map/snapshot.h"

namespace {

using perennial::InputError;
namespace map = perennial::map;

// The envelope (payload.proto) up to its CRC: 0x0D magic(4) 0x10 format 0x18 kind 0x25 crc(4),
// then 0x2A and the body's length as a varint.
constexpr size_t kCrcOffset = 10;
constexpr size_t kBodyTagOffset = 14;

std::string Seal(std::string_view envelope_of_kind, std::string_view body) {
  std::string out(envelope_of_kind.substr(0, kBodyTagOffset));
  const auto crc = static_cast<uint32_t>(crc32_z(0L, reinterpret_cast<const Bytef*>(body.data()), body.size()));
  for (int i = 0; i < 4; ++i) out[kCrcOffset + static_cast<size_t>(i)] = static_cast<char>((crc >> (8 * i)) & 0xFF);
  out.push_back(0x2A);
  for (uint64_t n = body.size();; n >>= 7) {
    out.push_back(static_cast<char>((n & 0x7F) | (n >= 0x80 ? 0x80 : 0)));
    if (n < 0x80) break;
  }
  out.append(body);
  return out;
}

const std::string& Envelope(int kind) {
  static const std::string kSnapshot = map::EncodeSnapshot(map::Map());
  static const std::string kDelta = map::EncodeDelta(map::MapDelta{});
  static const std::string kCommit = map::EncodeCommit(map::Commit{});
  return kind == 0 ? kSnapshot : kind == 1 ? kDelta : kCommit;
}

void Snapshot(std::string_view bytes) {
  map::MapVersion version = -1;
  map::MapData data;
  try {
    data = map::DecodeSnapshot(bytes, &version);
  } catch (const InputError&) {
    return;
  }
  const std::string encoded = map::EncodeSnapshot(map::Map(data, version));
  map::MapVersion again = -1;
  map::MapData decoded = map::DecodeSnapshot(encoded, &again);
  if (map::EncodeSnapshot(map::Map(std::move(decoded), again)) != encoded) std::abort();
}

void Delta(std::string_view bytes) {
  map::MapDelta delta;
  try {
    delta = map::DecodeDelta(bytes);
  } catch (const InputError&) {
    return;
  }
  const std::string encoded = map::EncodeDelta(delta);
  if (map::EncodeDelta(map::DecodeDelta(encoded)) != encoded) std::abort();
  // The records are checked when the delta is applied: to an empty map of its base version.
  try {
    map::MapVersion next = -1;
    (void)map::ApplyDelta(map::MapData{}, delta.base_version, delta, &next);
  } catch (const InputError&) {
  }
}

void Commit(std::string_view bytes) {
  map::Commit commit;
  try {
    commit = map::DecodeCommit(bytes);
  } catch (const InputError&) {
    return;
  }
  const std::string encoded = map::EncodeCommit(commit);
  if (map::EncodeCommit(map::DecodeCommit(encoded)) != encoded) std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const int kind = data[0] % 3;
  std::string_view bytes(reinterpret_cast<const char*>(data + 1), size - 1);
  std::string sealed;
  if ((data[0] & 4) != 0) {
    sealed = Seal(Envelope(kind), bytes);
    bytes = sealed;
  }
  if (kind == 0) Snapshot(bytes);
  if (kind == 1) Delta(bytes);
  if (kind == 2) Commit(bytes);
  return 0;
}
