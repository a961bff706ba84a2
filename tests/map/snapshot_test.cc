// Map snapshots: exact round trips (the awkward values, a synthetic map through a real store, the
// empty map), refusal of every kind of bad input with a message that names it, and the fuzz
// property: cut or damaged bytes never crash the decoder and are refused with InputError.
#include "perennial/map/snapshot.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>

#include "payload_testing.h"
#include "perennial/common/error.h"
#include "perennial/map/delta.h"
#include "perennial/testing/data.h"

namespace perennial::map {
namespace {

using payload_test::InputErrorOf;
using payload_test::SmallMapData;

MapData RoundTrip(const Map& map, MapVersion* version) {
  return DecodeSnapshot(EncodeSnapshot(map), version);
}

// Bit patterns, which == on doubles does not compare (-0.0 == 0.0).
template <typename T>
auto Bits(T v) {
  std::conditional_t<sizeof(T) == 8, uint64_t, uint32_t> bits;
  std::memcpy(&bits, &v, sizeof(v));
  return bits;
}

TEST(SnapshotTest, SmallMapRoundTripIsExact) {
  const Map map(SmallMapData(), 42);
  const std::string bytes = EncodeSnapshot(map);
  EXPECT_EQ(bytes.substr(0, 5), "\x0DPRNL");  // a payload names itself
  MapVersion version = -1;
  const MapData data = DecodeSnapshot(bytes, &version);
  EXPECT_EQ(version, 42);
  EXPECT_TRUE(data == map.data());
  // Beyond ==: text with NUL and non-UTF-8 bytes, signed zeros and a subnormal float.
  EXPECT_EQ(data.sessions[0].name, std::string("r1\0\xff", 4));
  EXPECT_EQ(Bits(data.vertices[0].map_from_body.translation.y()), Bits(-0.0));
  EXPECT_EQ(Bits(data.landmarks[0].position_in_map.z()), Bits(-0.0));
  EXPECT_EQ(Bits(data.observations[1].x), Bits(-0.0f));
  EXPECT_EQ(Bits(data.observations[4].x), Bits(3.0e-40f));
  EXPECT_EQ(data.marks[1].count, 4000000000u);
  // Deterministic: the same map gives the same bytes.
  EXPECT_EQ(EncodeSnapshot(Map(data, version)), bytes);
  EXPECT_NO_THROW(DecodeSnapshot(bytes, nullptr));
}

TEST(SnapshotTest, EmptyMapRoundTrip) {
  MapVersion version = -1;
  const MapData data = RoundTrip(Map(), &version);
  EXPECT_EQ(version, 0);
  EXPECT_TRUE(data == MapData{});
}

TEST(SnapshotTest, SyntheticMapFromStoreRoundTrip) {
  const auto dir = perennial::testing::TempDir("snapshot");
  SyntheticMapOptions o;
  o.num_vertices = 300;
  o.num_landmarks = 3000;
  {
    payload_test::SyntheticStore s(dir / "map.db", o);
    for (uint32_t k = 0; k < o.num_rich_sessions; ++k) s.AddRich(k);
    for (uint32_t k = 0; k < o.num_observation_sessions; ++k) s.AddObservation(k);
    const Map map = s.Load();
    ASSERT_FALSE(map.marks().empty());
    MapVersion version = -1;
    const MapData data = RoundTrip(map, &version);
    EXPECT_EQ(version, map.version());
    EXPECT_TRUE(data == map.data());
  }
  std::filesystem::remove_all(dir);
}

TEST(SnapshotTest, RefusesWhatIsNotASnapshot) {
  const std::string bytes = EncodeSnapshot(Map(SmallMapData(), 3));
  const auto error = [](std::string_view b) {
    return InputErrorOf([&] { DecodeSnapshot(b, nullptr); });
  };
  EXPECT_EQ(error(""), "map snapshot: the input is empty");
  EXPECT_EQ(error("SQLite format 3"),
            "map snapshot: not a Perennial map payload (it does not start with 0x0D \"PRNL\")");
  EXPECT_EQ(error("\x0DPRNX"), error("SQLite format 3"));
  EXPECT_EQ(error(EncodeDelta(MapDelta{})),
            "map snapshot: the payload is a map delta, not a map snapshot");
  EXPECT_NE(error(bytes.substr(0, 3)).find("map snapshot: truncated"), std::string::npos);
  EXPECT_NE(error(bytes.substr(0, bytes.size() - 1)).find("map snapshot: truncated: the body has"),
            std::string::npos);
  EXPECT_NE(error(bytes + "x").find("map snapshot: damaged: 1 bytes follow the body"),
            std::string::npos);
  std::string flipped = bytes;
  flipped[bytes.size() / 2] ^= 0x10;
  EXPECT_NE(error(flipped).find("map snapshot: damaged: the body's CRC-32 is"), std::string::npos);
  std::string newer = bytes;
  newer[6] = 2;  // the format
  EXPECT_NE(error(newer).find("format 2 is newer than format 1"), std::string::npos);
}

// Protobuf wire bytes by hand, for bodies our encoder never writes.
std::string Varint(uint64_t v) {
  std::string out;
  for (; v >= 0x80; v >>= 7) out.push_back(static_cast<char>((v & 0x7F) | 0x80));
  out.push_back(static_cast<char>(v));
  return out;
}
std::string VarintField(int field, uint64_t v) { return Varint(uint64_t(field) << 3) + Varint(v); }
std::string LenField(int field, const std::string& bytes) {
  return Varint((uint64_t(field) << 3) | 2) + Varint(bytes.size()) + bytes;
}

TEST(SnapshotTest, RefusesWhatTheMapTypesCannotHold) {
  const std::string valid = EncodeSnapshot(Map());
  const auto error = [&](const std::string& body) {
    return InputErrorOf([&] { DecodeSnapshot(payload_test::Resealed(valid, body), nullptr); });
  };
  // Snapshot { version = 1; records = 2 { sessions = 1; ...; observations = 4; marks = 5 } }.
  const auto records = [](const std::string& r) { return LenField(2, r); };
  // Session { id = 1; kind = 2; info = 3 { conditions = 4 } }.
  EXPECT_EQ(error(records(LenField(1, VarintField(1, 7) + VarintField(2, 9)))),
            "map snapshot: session 7 has kind 9, neither rich nor observation");
  const std::string condition = LenField(4, LenField(1, "daylight"));
  EXPECT_EQ(error(records(LenField(
                1, VarintField(1, 7) + VarintField(2, 1) + LenField(3, condition + condition)))),
            "map snapshot: session 7: condition 'daylight' is given twice");
  EXPECT_EQ(error(records(LenField(4, LenField(1, Varint(5)) + LenField(2, Varint(6))))),
            "map snapshot: observations: columns of unequal length (vertex 1, landmark 1, camera "
            "0, keypoint 0, x 0, y 0)");
  EXPECT_EQ(error(records(LenField(5, LenField(3, Varint(1))))),
            "map snapshot: marks: columns of unequal length (landmark 0, session 0, count 1)");
  EXPECT_EQ(error(VarintField(1, static_cast<uint64_t>(-1))), "map snapshot: negative version -1");
  EXPECT_NE(error("\xFF\xFF").find("map snapshot: damaged: the body does not parse"),
            std::string::npos);
}

// A map that violates an invariant encodes as it is and is refused by the decoder, which names
// the violation.
TEST(SnapshotTest, RefusesInvalidMaps) {
  const auto refused = [](void (*damage)(MapData*)) {
    MapData d = SmallMapData();
    damage(&d);
    const std::string bytes = EncodeSnapshot(Map(d, 5));
    return InputErrorOf([&] { DecodeSnapshot(bytes, nullptr); });
  };
  const auto has = [](const std::string& message, const std::string& fragment) {
    EXPECT_EQ(message.rfind("map snapshot: map invariant violated: ", 0), 0u) << message;
    EXPECT_NE(message.find(fragment), std::string::npos) << message;
  };
  constexpr double kNan = std::numeric_limits<double>::quiet_NaN();
  has(refused([](MapData* d) { d->landmarks[1].position_in_map.x() = kNan; }),
      "landmark 1001 has a non-finite position");
  has(refused([](MapData* d) {
        d->vertices[2].map_from_body.translation.z() = std::numeric_limits<double>::infinity();
      }),
      "vertex 102 has a non-finite pose");
  has(refused([](MapData* d) { d->observations[3].y = std::nanf(""); }),
      "non-finite pixel coordinates");
  has(refused([](MapData* d) { d->landmarks[1].descriptors.pop_back(); }),
      "landmark 1001 has 63 descriptor bytes for 2 descriptors");
  has(refused([](MapData* d) { d->observations[0].landmark = LandmarkId(77); }),
      "references missing landmark 77");
  has(refused([](MapData* d) { d->vertices[4].session = SessionId(9); }),
      "vertex 104 references missing session 9");
  has(refused([](MapData* d) { d->marks[0].session = SessionId(8); }),
      "a mark of landmark 1001 references missing session 8");
  has(refused([](MapData* d) { d->vertices[1].id = VertexId(100); }), "two vertices have id 100");
}

TEST(SnapshotTest, CutOrDamagedBytesAreRefused) {
  const std::string bytes = EncodeSnapshot(Map(SmallMapData(), 9));
  const auto resealed = payload_test::ExpectCorruptionRejected(
      bytes, [](std::string_view b) { DecodeSnapshot(b, nullptr); });
  // Behind a valid checksum, damage reaches the body's decoder and the map's checks: most of it
  // is refused, and some is a valid other map (a changed descriptor byte, a moved vertex).
  EXPECT_GT(resealed.refused, resealed.decoded);
  EXPECT_GT(resealed.decoded, 0u);
  std::printf(
      "[ fuzz ] %zu damaged snapshot bodies behind a valid checksum: %zu refused, %zu "
      "decoded as another valid map\n",
      resealed.refused + resealed.decoded, resealed.refused, resealed.decoded);
}

}  // namespace
}  // namespace perennial::map
