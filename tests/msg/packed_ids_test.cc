#include "perennial/msg/packed_ids.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "perennial/common/error.h"

namespace perennial::msg {
namespace {

using Bytes = std::vector<std::uint8_t>;
using Ids = std::vector<std::int64_t>;
using ::testing::HasSubstr;

constexpr std::int64_t kMax = std::numeric_limits<std::int64_t>::max();

void ExpectRoundTrip(const Ids& ids) {
  const Bytes packed = PackIds(ids);
  EXPECT_EQ(PackedIdCount(packed), ids.size());
  EXPECT_EQ(UnpackIds(packed, "test"), ids);
}

std::string UnpackError(const Bytes& packed) {
  try {
    UnpackIds(packed, "LandmarkSelection.added");
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no error)";
}

std::string PackError(const Ids& ids) {
  try {
    PackIds(ids);
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(PackedIds, RoundTripsDenseSparseAndExtremeIds) {
  Ids dense;
  for (std::int64_t id = 0; id < 1000; ++id) dense.push_back(id);
  ExpectRoundTrip(dense);
  ExpectRoundTrip({1000, 1003, 1006, 90'000, 90'001, 1'000'000'000'000});
  ExpectRoundTrip({});
  ExpectRoundTrip({0});
  ExpectRoundTrip({kMax});
  ExpectRoundTrip({0, kMax});
  ExpectRoundTrip({kMax - 1, kMax});
  ExpectRoundTrip({0, 1, kMax - 2, kMax});
}

TEST(PackedIds, TheEncodingIsTheFirstIdThenEachGapMinusOne) {
  // 300 = 0b10'0101100: 0xac 0x02. 301 follows with gap 0, 305 with 3, 433 with 127, 562 with 128.
  EXPECT_EQ(PackIds(Ids{300, 301, 305, 433, 562}),
            (Bytes{0xac, 0x02, 0x00, 0x03, 0x7f, 0x80, 0x01}));
  EXPECT_EQ(PackIds(Ids{0}), Bytes{0x00});
  EXPECT_EQ(PackIds(Ids{}), Bytes{});
  // INT64_MAX: nine bytes of seven one-bits, the last without the high bit.
  EXPECT_EQ(PackIds(Ids{kMax}), (Bytes{0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0x7f}));
}

TEST(PackedIds, DenseIdsTakeOneByteEach) {
  Ids ids;
  for (std::int64_t id = 0; id < 128; ++id) ids.push_back(id);
  EXPECT_EQ(PackIds(ids).size(), 128u);
  // Gaps up to 128 (gap - 1 <= 127) still take one byte; the first id 1000 takes two.
  Ids sparse;
  for (std::int64_t i = 0; i < 100; ++i) sparse.push_back(1000 + 128 * i);
  EXPECT_EQ(PackIds(sparse).size(), 2u + 99u);
  sparse.push_back(sparse.back() + 129);  // gap - 1 = 128: two bytes
  EXPECT_EQ(PackIds(sparse).size(), 2u + 99u + 2u);
}

TEST(PackedIds, PackRejectsIdsThatDoNotStrictlyAscend) {
  EXPECT_THAT(PackError({5, 3}), HasSubstr("PackIds: ids[1] = 3 does not ascend from ids[0] = 5"));
  EXPECT_THAT(PackError({1, 2, 2}), HasSubstr("ids[2] = 2 does not ascend from ids[1] = 2"));
  EXPECT_THAT(PackError({-1}), HasSubstr("PackIds: ids[0] is -1, not a landmark id"));
  EXPECT_THAT(PackError({0, 4, std::numeric_limits<std::int64_t>::min()}),
              HasSubstr("ids[2] is -9223372036854775808"));
}

TEST(PackedIds, UnpackRejectsATruncatedVarint) {
  EXPECT_THAT(UnpackError({0x80}),
              HasSubstr("LandmarkSelection.added: id 0 (byte 0) is truncated"));
  EXPECT_THAT(UnpackError({0x05, 0x01, 0xff, 0xff}), HasSubstr("id 2 (byte 2) is truncated"));
  Bytes packed = PackIds(Ids{kMax});
  packed.pop_back();
  EXPECT_THAT(UnpackError(packed), HasSubstr("is truncated"));
}

TEST(PackedIds, UnpackRejectsAVarintLongerThanTenBytes) {
  // Zero in eleven bytes: ten continuation bytes, then 0x00.
  Bytes eleven(10, 0x80);
  eleven.push_back(0x00);
  EXPECT_THAT(UnpackError(eleven), HasSubstr("id 0 (byte 0) is a varint longer than 10 bytes"));
  // Ten bytes (an overlong encoding of 0) still decode.
  Bytes ten(9, 0x80);
  ten.push_back(0x00);
  EXPECT_EQ(UnpackIds(ten, "test"), Ids{0});
}

TEST(PackedIds, UnpackRejectsIdsBeyondInt64Max) {
  // 2^63 as the first id: nine bytes of 0x80 then 0x01.
  Bytes two_to_63(9, 0x80);
  two_to_63.push_back(0x01);
  EXPECT_THAT(UnpackError(two_to_63), HasSubstr("id 0 (byte 0) 9223372036854775808 is beyond"));
  // Past 2^64: the tenth byte holds more than bit 63.
  Bytes past_64(9, 0xff);
  past_64.push_back(0x7f);
  EXPECT_THAT(UnpackError(past_64), HasSubstr("id 0 (byte 0) is beyond INT64_MAX"));
  // INT64_MAX - 1 then a gap of 1 (id INT64_MAX + 1).
  Bytes gap = PackIds(Ids{kMax - 1});
  gap.push_back(0x01);
  EXPECT_THAT(UnpackError(gap), HasSubstr("id 1 (byte 9): the gap 1 + 1 after"));
  // INT64_MAX then anything.
  gap = PackIds(Ids{kMax});
  gap.push_back(0x00);
  EXPECT_THAT(UnpackError(gap), HasSubstr("is beyond INT64_MAX"));
  // A large gap that wraps uint64 when added.
  gap = PackIds(Ids{10});
  const Bytes max_gap = PackIds(Ids{kMax});
  gap.insert(gap.end(), max_gap.begin(), max_gap.end());
  EXPECT_THAT(UnpackError(gap), HasSubstr("is beyond INT64_MAX"));
}

TEST(PackedIds, CountIsTheBytesWithoutTheHighBit) {
  EXPECT_EQ(PackedIdCount(Bytes{}), 0u);
  EXPECT_EQ(PackedIdCount(Bytes{0xac, 0x02, 0x00, 0x03}), 3u);
  EXPECT_EQ(PackedIdCount(Bytes{0x80, 0x80}), 0u);  // no check
}

}  // namespace
}  // namespace perennial::msg
