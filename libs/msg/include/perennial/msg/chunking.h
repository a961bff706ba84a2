#pragma once
// Buffers too large for one sample (a sortie, a map snapshot, a commit), cut into chunks that
// travel as the Chunk member of SortieChunk, CommitRequest and MapChunk (idl/perennial/msg/
// chunk.idl) and are put together again on the other side, in any order, each one and the whole
// checked by CRC-32. Nothing here knows DDS.
//
//   ChunkSplitter splitter(buffer, 64 * 1024);
//   for (std::uint32_t i = 0; i < splitter.count(); ++i) Send(splitter.chunk(i));
//   ...
//   ChunkAssembler assembler("upload v1/sortie-3");
//   assembler.Add(received);                     // throws InputError for a bad chunk
//   if (assembler.complete()) Store(assembler.Take());
#include <cstddef>
#include <cstdint>
#include <map>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace perennial::msg {

// Chunk `index` of `count`: the bytes [offset, offset + data.size()) of a buffer of total_bytes
// bytes. crc32 is the CRC-32 of data, total_crc32 that of the whole buffer (the same in every
// chunk). Chunks are contiguous and never empty, except the single chunk of an empty buffer.
struct Chunk {
  std::uint32_t index = 0;
  std::uint32_t count = 0;
  std::uint64_t offset = 0;
  std::uint64_t total_bytes = 0;
  std::uint32_t crc32 = 0;
  std::uint32_t total_crc32 = 0;
  std::vector<std::uint8_t> data;
  friend bool operator==(const Chunk&, const Chunk&) = default;
};

// Throws InputError("<where>: ...") when the chunk cannot be one of a buffer as described above:
// count 0, index >= count, bytes past total_bytes, a first chunk that does not start at 0 or a
// last one that does not end at total_bytes, an empty chunk of a non-empty buffer. The CRCs are
// not checked here (ChunkAssembler::Add does, once per chunk).
void Validate(const Chunk& chunk, std::string_view where = "Chunk");

// The CRC-32 of zlib (as in gzip, PNG and MCAP) of `bytes`.
std::uint32_t Crc32(std::span<const std::uint8_t> bytes);

// Cuts a buffer into chunks of max_chunk_bytes (the last one shorter), any of which can be made
// again later (a resumed upload sends only the missing ones). The buffer is read, not copied,
// and must outlive the splitter; the whole buffer's CRC is computed once, at construction.
class ChunkSplitter {
 public:
  // Throws InputError when max_chunk_bytes is 0 or the buffer would need more than 2^32 - 1
  // chunks.
  ChunkSplitter(std::span<const std::uint8_t> buffer, std::size_t max_chunk_bytes);

  std::uint32_t count() const { return count_; }
  std::uint32_t total_crc32() const { return total_crc32_; }
  // Chunk `index` (< count(), else InputError), its data copied out of the buffer.
  Chunk chunk(std::uint32_t index) const;

 private:
  std::span<const std::uint8_t> buffer_;
  std::size_t max_chunk_bytes_;
  std::uint32_t count_;
  std::uint32_t total_crc32_;
};

// Every chunk of `buffer` at once.
std::vector<Chunk> SplitIntoChunks(std::span<const std::uint8_t> buffer,
                                   std::size_t max_chunk_bytes);

// Collects the chunks of one buffer, in any order and with repetitions, and hands the buffer
// over once every chunk arrived and the whole checks against total_crc32. A rejected chunk
// leaves the assembler as it was, so a sender can simply send it again.
class ChunkAssembler {
 public:
  // `what` names the buffer in error messages ("upload v1/sortie-3").
  explicit ChunkAssembler(std::string what = "buffer");

  // Takes one chunk. Returns false for a chunk it already holds (a retransmission: same index,
  // same bytes), true otherwise. Throws InputError naming the buffer, the chunk and the problem
  // for a chunk that does not Validate, whose data does not match its crc32, or that
  // contradicts the chunks held: another count, total_bytes or total_crc32, other bytes under an
  // index already held, an offset that does not meet its neighbours'.
  bool Add(Chunk chunk);

  // 0 until the first chunk arrived.
  std::uint32_t count() const { return count_; }
  std::uint32_t received() const { return static_cast<std::uint32_t>(chunks_.size()); }
  std::uint64_t total_bytes() const { return total_bytes_; }
  bool complete() const { return count_ > 0 && received() == count_; }

  // The indices not received yet, increasing, at most `max` of them (the first ones); empty
  // before the first chunk, when the count is not known yet.
  std::vector<std::uint32_t> Missing(std::size_t max = SIZE_MAX) const;

  // The whole buffer, moved out of the chunks; the assembler is empty afterwards, whatever the
  // outcome. Throws InvariantError when not complete(), and InputError when the whole does not
  // match total_crc32 (every chunk matched its own CRC, so the sender's buffer changed between
  // chunks: start over).
  std::vector<std::uint8_t> Take();

  // Forgets every chunk.
  void Reset();

 private:
  std::string what_;
  std::uint32_t count_ = 0;
  std::uint64_t total_bytes_ = 0;
  std::uint32_t total_crc32_ = 0;
  std::map<std::uint32_t, Chunk> chunks_;
};

}  // namespace perennial::msg
