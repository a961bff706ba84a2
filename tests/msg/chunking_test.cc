#include "perennial/msg/chunking.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <string>
#include <vector>

#include "perennial/common/error.h"
#include "perennial/msg/messages_testing.h"

namespace perennial::msg::testing {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;
using Bytes = std::vector<std::uint8_t>;

// Adds `chunk` expecting an InputError that contains `what`.
void ExpectRejected(ChunkAssembler& assembler, const Chunk& chunk, const std::string& what) {
  const std::uint32_t received = assembler.received();
  try {
    assembler.Add(chunk);
    ADD_FAILURE() << "accepted; expected '" << what << "'";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr(what));
  }
  EXPECT_EQ(assembler.received(), received) << "a rejected chunk changed the assembler";
}

TEST(Crc32, IsZlibsCrc) {
  const std::string check = "123456789";  // the CRC catalogue's check input
  EXPECT_EQ(Crc32(Bytes(check.begin(), check.end())), 0xcbf43926u);
  EXPECT_EQ(Crc32({}), 0u);
}

TEST(ChunkSplitter, CutsIntoContiguousChunksOfAtMostTheLimit) {
  const Bytes buffer = ExampleBuffer(2500);
  const std::vector<Chunk> chunks = SplitIntoChunks(buffer, 1000);
  ASSERT_EQ(chunks.size(), 3u);
  std::uint64_t offset = 0;
  for (std::uint32_t i = 0; i < 3; ++i) {
    const Chunk& c = chunks[i];
    EXPECT_EQ(c.index, i);
    EXPECT_EQ(c.count, 3u);
    EXPECT_EQ(c.offset, offset);
    EXPECT_EQ(c.total_bytes, 2500u);
    EXPECT_EQ(c.crc32, Crc32(c.data));
    EXPECT_EQ(c.total_crc32, Crc32(buffer));
    EXPECT_NO_THROW(Validate(c));
    offset += c.data.size();
  }
  EXPECT_EQ(chunks[2].data.size(), 500u);
  EXPECT_EQ(SplitIntoChunks(buffer, 2500).size(), 1u);
  EXPECT_EQ(SplitIntoChunks(buffer, 1250).size(), 2u);
  EXPECT_THROW(ChunkSplitter(buffer, 0), InputError);
  EXPECT_THROW(ChunkSplitter(buffer, 1000).chunk(3), InputError);
}

TEST(ChunkSplitter, AnEmptyBufferIsOneEmptyChunk) {
  const std::vector<Chunk> chunks = SplitIntoChunks({}, 100);
  ASSERT_EQ(chunks.size(), 1u);
  EXPECT_EQ(chunks[0].count, 1u);
  EXPECT_EQ(chunks[0].total_bytes, 0u);
  EXPECT_NO_THROW(Validate(chunks[0]));
  ChunkAssembler assembler;
  EXPECT_TRUE(assembler.Add(chunks[0]));
  ASSERT_TRUE(assembler.complete());
  EXPECT_TRUE(assembler.Take().empty());
}

TEST(ChunkAssembler, ReassemblesChunksInAnyOrderWithRetransmissions) {
  for (const std::size_t size : {1u, 999u, 1000u, 1001u, 65'536u}) {
    const Bytes buffer = ExampleBuffer(size);
    std::vector<Chunk> chunks = SplitIntoChunks(buffer, 100);
    std::mt19937 rng(static_cast<unsigned>(size));
    std::shuffle(chunks.begin(), chunks.end(), rng);
    ChunkAssembler assembler("buffer of " + std::to_string(size));
    for (std::size_t i = 0; i < chunks.size(); ++i) {
      EXPECT_FALSE(assembler.complete());
      EXPECT_TRUE(assembler.Add(chunks[i]));
      // A retransmission of a chunk already held is no news, and no error.
      EXPECT_FALSE(assembler.Add(chunks[i / 2]));
    }
    ASSERT_TRUE(assembler.complete()) << size;
    EXPECT_TRUE(assembler.Missing().empty());
    EXPECT_EQ(assembler.Take(), buffer) << size;
    EXPECT_EQ(assembler.count(), 0u) << "Take() leaves the assembler empty";
  }
}

TEST(ChunkAssembler, ReportsWhatIsMissing) {
  const std::vector<Chunk> chunks = SplitIntoChunks(ExampleBuffer(1000), 100);
  ChunkAssembler assembler;
  EXPECT_TRUE(assembler.Missing().empty()) << "the count is not known before a chunk";
  for (std::uint32_t i : {0u, 3u, 4u, 9u}) assembler.Add(chunks[i]);
  EXPECT_EQ(assembler.count(), 10u);
  EXPECT_EQ(assembler.received(), 4u);
  EXPECT_EQ(assembler.total_bytes(), 1000u);
  EXPECT_THAT(assembler.Missing(), ElementsAre(1u, 2u, 5u, 6u, 7u, 8u));
  EXPECT_THAT(assembler.Missing(3), ElementsAre(1u, 2u, 5u));
  EXPECT_THROW(assembler.Take(), InvariantError);
}

TEST(ChunkAssembler, RejectsACorruptChunkAndKeepsGoing) {
  const std::vector<Chunk> chunks = SplitIntoChunks(ExampleBuffer(1000), 250);
  ChunkAssembler assembler("upload v1/s3");
  assembler.Add(chunks[0]);
  Chunk corrupt = chunks[1];
  corrupt.data[17] ^= 0x40;
  ExpectRejected(assembler, corrupt, "upload v1/s3: chunk 1 of 4 has CRC-32");
  // The good copy still goes in, and the buffer completes.
  for (std::size_t i = 1; i < chunks.size(); ++i) assembler.Add(chunks[i]);
  EXPECT_EQ(assembler.Take(), ExampleBuffer(1000));
}

TEST(ChunkAssembler, RejectsChunksThatContradictTheOthers) {
  const std::vector<Chunk> chunks = SplitIntoChunks(ExampleBuffer(1000), 250);
  const std::vector<Chunk> other = SplitIntoChunks(ExampleBuffer(1100), 250);
  ChunkAssembler assembler;
  assembler.Add(chunks[1]);

  ExpectRejected(assembler, other[2], "contradicts the chunk count 4");
  Chunk c = chunks[2];
  c.total_bytes = 1001;
  c.offset = 500;
  ExpectRejected(assembler, c, "has total_bytes 1001, earlier chunks 1000");
  c = chunks[2];
  c.total_crc32 ^= 1;
  ExpectRejected(assembler, c, "has total_crc32");
  // Other bytes under an index already held, with a CRC that matches them.
  c = chunks[1];
  c.data[0] ^= 1;
  c.crc32 = Crc32(c.data);
  ExpectRejected(assembler, c, "differs from the chunk of that index already held");
  // An offset that leaves a gap after chunk 1 (which ends at 500).
  c = chunks[2];
  c.offset = 501;
  c.data.resize(249);
  c.crc32 = Crc32(c.data);
  ExpectRejected(assembler, c, "starts at 501, chunk 1 ends at 500");
  // Chunk 0 must end where chunk 1 starts.
  c = chunks[0];
  c.data.resize(200);
  c.crc32 = Crc32(c.data);
  ExpectRejected(assembler, c, "ends at 200, chunk 1 starts at 250");
  c = chunks[2];
  c.index = 4;
  ExpectRejected(assembler, c, "index 4 is not below count 4");

  for (const Chunk& good : chunks) assembler.Add(good);
  EXPECT_EQ(assembler.Take(), ExampleBuffer(1000));
}

TEST(ChunkAssembler, AWholeThatFailsItsCrcIsRejectedAndForgotten) {
  // Every chunk is sound, but they announce the CRC of another buffer (the sender's file
  // changed between chunks).
  std::vector<Chunk> chunks = SplitIntoChunks(ExampleBuffer(1000), 300);
  for (Chunk& c : chunks) c.total_crc32 ^= 0xffu;
  ChunkAssembler assembler("map snapshot");
  for (const Chunk& c : chunks) assembler.Add(c);
  ASSERT_TRUE(assembler.complete());
  try {
    assembler.Take();
    FAIL() << "accepted a whole with a wrong CRC";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("map snapshot: the whole buffer has CRC-32"));
  }
  EXPECT_EQ(assembler.received(), 0u);
}

TEST(Chunk, ValidateNamesWhatDoesNotAddUp) {
  const auto expect = [](const Chunk& c, const std::string& what) {
    try {
      Validate(c, "SortieChunk.chunk");
      ADD_FAILURE() << "valid; expected '" << what << "'";
    } catch (const InputError& e) {
      EXPECT_THAT(e.what(), HasSubstr("SortieChunk.chunk: " + what));
    }
  };
  Chunk c = ExampleChunk(2500, 1000, 1);
  EXPECT_NO_THROW(Validate(c));
  c.count = 0;
  expect(c, "count is 0");
  c = ExampleChunk(2500, 1000, 1);
  c.offset = 2000;
  expect(c, "chunk 1 of 3 holds bytes [2000, 3000) past total_bytes 2500");
  c = ExampleChunk(2500, 1000, 0);
  c.offset = 1;
  expect(c, "the first chunk starts at offset 1");
  c = ExampleChunk(2500, 1000, 2);
  c.data.pop_back();
  expect(c, "the last chunk ends at 2499");
  c = ExampleChunk(2500, 1000, 1);
  c.data.clear();
  expect(c, "chunk 1 of 3 is empty");
  c = ExampleChunk(2, 1, 0);
  c.count = 3;
  expect(c, "count 3 exceeds the 2 bytes");
}

}  // namespace
}  // namespace perennial::msg::testing
