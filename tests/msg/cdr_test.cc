#include "perennial/msg/cdr.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdint>
#include <limits>
#include <vector>

#include "perennial/common/error.h"

namespace perennial::msg {
namespace {

using Bytes = std::vector<std::uint8_t>;
using ::testing::HasSubstr;

TEST(CdrWriter, StartsWithLittleEndianHeaderAndPadsToFourBytes) {
  CdrWriter w;
  w.Write<std::uint8_t>(0xab);
  // One payload byte needs three padding bytes; the options field (big-endian) says so.
  EXPECT_EQ(w.Finish(), (Bytes{0x00, 0x01, 0x00, 0x03, 0xab, 0x00, 0x00, 0x00}));
}

TEST(CdrWriter, AlignsRelativeToTheEndOfTheHeader) {
  CdrWriter w;
  w.Write<std::uint8_t>(1);
  w.Write<std::uint16_t>(0x0302);
  w.Write<std::uint8_t>(4);
  w.Write<std::uint32_t>(0x08070605);
  w.Write<std::uint8_t>(9);
  w.Write<double>(1.0);
  const Bytes expected = {0x00, 0x01, 0x00, 0x00,                           // header
                          0x01, 0x00, 0x02, 0x03,                           // u8, pad, u16
                          0x04, 0x00, 0x00, 0x00, 0x05, 0x06, 0x07, 0x08,   // u8, pad 3, u32
                          0x09, 0x00, 0x00, 0x00,                           // u8, pad 3 to 16
                          0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xf0, 0x3f};  // 1.0
  EXPECT_EQ(w.Finish(), expected);
}

TEST(CdrWriter, StringsCountTheirNulAndSequencesTheirElements) {
  CdrWriter w;
  w.WriteString("ab");
  w.WriteString("");
  w.WriteSequence(std::vector<std::uint16_t>{7, 8});
  // "ab" ends at payload offset 7, "" starts at 8 and ends at 13, the count is aligned to 16;
  // 24 payload bytes need no end padding.
  const Bytes expected = {0x00, 0x01, 0x00, 0x00,  //
                          0x03, 0x00, 0x00, 0x00, 'a',  'b',  0x00, 0x00, 0x01, 0x00, 0x00, 0x00,
                          0x00, 0x00, 0x00, 0x00, 0x02, 0x00, 0x00, 0x00, 0x07, 0x00, 0x08, 0x00};
  EXPECT_EQ(w.Finish(), expected);
}

TEST(CdrWriter, RejectsStringsWithNul) {
  CdrWriter w;
  EXPECT_THROW(w.WriteString(std::string("a\0b", 3)), InputError);
}

TEST(CdrWriter, CanBeReusedAfterFinish) {
  CdrWriter w;
  w.Write<std::uint32_t>(5);
  const Bytes first = w.Finish();
  w.Write<std::uint32_t>(5);
  EXPECT_EQ(w.Finish(), first);
}

TEST(CdrReader, RoundTripsEveryPrimitiveStringAndSequence) {
  CdrWriter w;
  w.Write<bool>(true);
  w.Write<std::int8_t>(-5);
  w.Write<std::int16_t>(-300);
  w.Write<std::uint16_t>(60000);
  w.Write<std::int32_t>(std::numeric_limits<std::int32_t>::min());
  w.Write<std::uint32_t>(4'000'000'000u);
  w.Write<std::int64_t>(std::numeric_limits<std::int64_t>::min());
  w.Write<std::uint64_t>(std::numeric_limits<std::uint64_t>::max());
  w.Write<float>(-1.5f);
  w.Write<double>(3.141592653589793);
  w.WriteString("frame_id");
  w.WriteSequence(std::vector<double>{1.0, -2.0, 1e300});
  w.WriteArray(std::array<float, 3>{0.5f, 0.25f, 0.125f});
  w.WriteSequence(std::vector<std::uint8_t>{});
  const Bytes bytes = w.Finish();

  CdrReader r(bytes);
  EXPECT_TRUE(r.Read<bool>());
  EXPECT_EQ(r.Read<std::int8_t>(), -5);
  EXPECT_EQ(r.Read<std::int16_t>(), -300);
  EXPECT_EQ(r.Read<std::uint16_t>(), 60000);
  EXPECT_EQ(r.Read<std::int32_t>(), std::numeric_limits<std::int32_t>::min());
  EXPECT_EQ(r.Read<std::uint32_t>(), 4'000'000'000u);
  EXPECT_EQ(r.Read<std::int64_t>(), std::numeric_limits<std::int64_t>::min());
  EXPECT_EQ(r.Read<std::uint64_t>(), std::numeric_limits<std::uint64_t>::max());
  EXPECT_EQ(r.Read<float>(), -1.5f);
  EXPECT_EQ(r.Read<double>(), 3.141592653589793);
  EXPECT_EQ(r.ReadString(), "frame_id");
  EXPECT_EQ(r.ReadSequence<double>(), (std::vector<double>{1.0, -2.0, 1e300}));
  std::array<float, 3> array{};
  r.ReadArray(std::span<float>(array));
  EXPECT_EQ(array, (std::array<float, 3>{0.5f, 0.25f, 0.125f}));
  EXPECT_TRUE(r.ReadSequence<std::uint8_t>().empty());
  EXPECT_NO_THROW(r.ExpectEnd("test"));
}

TEST(CdrReader, RejectsHeadersItCannotDecode) {
  EXPECT_THROW(CdrReader(Bytes{0x00, 0x01}), InputError);
  try {
    CdrReader r(Bytes{0x00, 0x00, 0x00, 0x00, 1, 2, 3, 4});  // CDR_BE
    FAIL() << "big-endian CDR accepted";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("0x0000"));
    EXPECT_THAT(e.what(), HasSubstr("truncated/malformed CDR"));
  }
  EXPECT_THROW(CdrReader(Bytes{0x00, 0x07, 0x00, 0x00}), InputError);  // XCDR2 PL_CDR2_LE
  // Announces three padding bytes in a payload of two.
  EXPECT_THROW(CdrReader(Bytes{0x00, 0x01, 0x00, 0x03, 0, 0}), InputError);
}

TEST(CdrReader, NamesTheFieldThatIsTruncated) {
  const Bytes bytes = {0x00, 0x01, 0x00, 0x00, 0x01, 0x00, 0x00, 0x00};
  CdrReader r(bytes);
  r.Read<std::uint32_t>("first");
  try {
    r.Read<double>("Image.stamp");
    FAIL() << "read past the end";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("truncated/malformed CDR: Image.stamp at offset 8"));
  }
}

TEST(CdrReader, RejectsMalformedStrings) {
  const auto read_string = [](const Bytes& payload) {
    Bytes bytes = {0x00, 0x01, 0x00, 0x00};
    bytes.insert(bytes.end(), payload.begin(), payload.end());
    CdrReader r(bytes);
    return r.ReadString("s");
  };
  EXPECT_EQ(read_string({0x02, 0, 0, 0, 'x', 0}), "x");
  EXPECT_THROW(read_string({0x00, 0, 0, 0}), InputError);             // length without the NUL
  EXPECT_THROW(read_string({0x02, 0, 0, 0, 'x', 'y'}), InputError);   // no terminating NUL
  EXPECT_THROW(read_string({0x03, 0, 0, 0, 'x', 0, 0}), InputError);  // embedded NUL
  EXPECT_THROW(read_string({0x09, 0, 0, 0, 'x', 0}), InputError);     // longer than the data
  EXPECT_THROW(read_string({0xff, 0xff, 0xff, 0xff, 'x', 0}), InputError);
}

TEST(CdrReader, RejectsSequenceCountsTheDataCannotHoldBeforeAllocating) {
  // 2^32-1 doubles would be 32 GiB; the reader must refuse from the count alone.
  const Bytes bytes = {0x00, 0x01, 0x00, 0x00, 0xff, 0xff, 0xff, 0xff, 0, 0, 0, 0, 0, 0, 0, 0};
  CdrReader r(bytes);
  try {
    r.ReadSequence<double>("Pose.data");
    FAIL() << "accepted an impossible sequence length";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("4294967295 elements"));
  }
  CdrReader structs(bytes);
  EXPECT_THROW(structs.ReadSequenceLength(1, "cameras"), InputError);
}

TEST(CdrReader, RejectsBooleanBytesOtherThanZeroAndOne) {
  const Bytes bytes = {0x00, 0x01, 0x00, 0x03, 0x02, 0, 0, 0};
  CdrReader r(bytes);
  EXPECT_THROW(r.Read<bool>("flag"), InputError);
}

TEST(CdrReader, ExpectEndChecksTheAnnouncedPadding) {
  CdrWriter w;
  w.Write<std::uint8_t>(1);
  Bytes bytes = w.Finish();  // 1 payload byte + 3 announced padding bytes
  {
    CdrReader r(bytes);
    r.Read<std::uint8_t>();
    EXPECT_NO_THROW(r.ExpectEnd("T"));
  }
  {
    CdrReader r(bytes);
    EXPECT_THROW(r.ExpectEnd("T"), InputError);  // a member was not read: 4 bytes left, not 3
  }
  bytes.push_back(0);
  bytes.push_back(0);
  bytes.push_back(0);
  bytes.push_back(0);
  {
    CdrReader r(bytes);
    r.Read<std::uint8_t>();
    EXPECT_THROW(r.ExpectEnd("T"), InputError);  // trailing data after the padding
  }
  // A producer that pads silently (options 0) is accepted for fewer than 4 zero bytes only.
  const Bytes silent = {0x00, 0x01, 0x00, 0x00, 0x05, 0x00, 0x00, 0x00};
  CdrReader r(silent);
  r.Read<std::uint8_t>();
  EXPECT_NO_THROW(r.ExpectEnd("T"));
  const Bytes garbage = {0x00, 0x01, 0x00, 0x00, 0x05, 0x00, 0x07, 0x00};
  CdrReader g(garbage);
  g.Read<std::uint8_t>();
  EXPECT_THROW(g.ExpectEnd("T"), InputError);
}

}  // namespace
}  // namespace perennial::msg
