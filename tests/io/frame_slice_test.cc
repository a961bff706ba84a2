#include "perennial/io/frame_slice.h"

#include <gtest/gtest.h>

#include "perennial/common/error.h"

namespace perennial::io {
namespace {

std::vector<size_t> Slice(const char* text, size_t n) { return ParseFrameSlice(text).Indices(n); }

// Expected values are those of Python's list(range(n))[text].
TEST(FrameSlice, MatchesPythonSemantics) {
  EXPECT_EQ(Slice("0:5", 10), (std::vector<size_t>{0, 1, 2, 3, 4}));
  EXPECT_EQ(Slice("::2", 5), (std::vector<size_t>{0, 2, 4}));
  EXPECT_EQ(Slice("1::2", 6), (std::vector<size_t>{1, 3, 5}));
  EXPECT_EQ(Slice("-3:", 10), (std::vector<size_t>{7, 8, 9}));
  EXPECT_EQ(Slice(":-8", 10), (std::vector<size_t>{0, 1}));
  EXPECT_EQ(Slice("5:100", 8), (std::vector<size_t>{5, 6, 7}));
  EXPECT_EQ(Slice("-100:2", 8), (std::vector<size_t>{0, 1}));
  EXPECT_EQ(Slice("::-1", 4), (std::vector<size_t>{3, 2, 1, 0}));
  EXPECT_EQ(Slice("5:1:-2", 10), (std::vector<size_t>{5, 3}));
  EXPECT_EQ(Slice("2:-1:-1", 10), (std::vector<size_t>{}));
  EXPECT_EQ(Slice("7:3", 10), (std::vector<size_t>{}));
  EXPECT_EQ(Slice("", 3), (std::vector<size_t>{0, 1, 2}));
  EXPECT_EQ(Slice(":", 0), (std::vector<size_t>{}));
}

TEST(FrameSlice, RejectsMalformedText) {
  EXPECT_THROW(ParseFrameSlice("5"), InputError);
  EXPECT_THROW(ParseFrameSlice("1:2:3:4"), InputError);
  EXPECT_THROW(ParseFrameSlice("a:3"), InputError);
  EXPECT_THROW(ParseFrameSlice("1:3:0"), InputError);
  EXPECT_THROW(ParseFrameSlice("1.5:3"), InputError);
}

}  // namespace
}  // namespace perennial::io
