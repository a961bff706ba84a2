#include "perennial/msg/chunking.h"

#include <zlib.h>

#include <algorithm>
#include <cstdio>
#include <iterator>
#include <limits>
#include <utility>

#include "perennial/common/error.h"

namespace perennial::msg {
namespace {

std::string Hex(std::uint32_t value) {
  char text[11];
  std::snprintf(text, sizeof(text), "0x%08x", static_cast<unsigned>(value));
  return text;
}

std::string Name(const Chunk& c) {
  return "chunk " + std::to_string(c.index) + " of " + std::to_string(c.count);
}

}  // namespace

std::uint32_t Crc32(std::span<const std::uint8_t> bytes) {
  // crc32_z takes a size_t length: no 4 GiB limit.
  return static_cast<std::uint32_t>(crc32_z(crc32_z(0L, Z_NULL, 0), bytes.data(), bytes.size()));
}

void Validate(const Chunk& c, std::string_view where) {
  const auto reject = [&](const std::string& why) {
    throw InputError(std::string(where) + ": " + why);
  };
  if (c.count == 0) reject("count is 0");
  if (c.index >= c.count)
    reject("index " + std::to_string(c.index) + " is not below count " + std::to_string(c.count));
  const std::uint64_t size = c.data.size();
  if (size > c.total_bytes || c.offset > c.total_bytes - size) {
    reject(Name(c) + " holds bytes [" + std::to_string(c.offset) + ", " +
           std::to_string(c.offset + size) + ") past total_bytes " + std::to_string(c.total_bytes));
  }
  if (c.index == 0 && c.offset != 0) {
    reject("the first chunk starts at offset " + std::to_string(c.offset) + ", not 0");
  }
  if (c.index + 1 == c.count && c.offset + size != c.total_bytes) {
    reject("the last chunk ends at " + std::to_string(c.offset + size) + ", not at total_bytes " +
           std::to_string(c.total_bytes));
  }
  if (size == 0 && c.total_bytes != 0) reject(Name(c) + " is empty");
  if (c.count > std::max<std::uint64_t>(c.total_bytes, 1)) {
    reject("count " + std::to_string(c.count) + " exceeds the " + std::to_string(c.total_bytes) +
           " bytes of the buffer (chunks are never empty)");
  }
}

ChunkSplitter::ChunkSplitter(std::span<const std::uint8_t> buffer, std::size_t max_chunk_bytes)
    : buffer_(buffer), max_chunk_bytes_(max_chunk_bytes) {
  if (max_chunk_bytes == 0) throw InputError("ChunkSplitter: max_chunk_bytes is 0");
  const std::uint64_t count = buffer.empty() ? 1 : (buffer.size() - 1) / max_chunk_bytes + 1;
  if (count > std::numeric_limits<std::uint32_t>::max()) {
    throw InputError("ChunkSplitter: " + std::to_string(buffer.size()) + " bytes in chunks of " +
                     std::to_string(max_chunk_bytes) + " need more than 2^32 - 1 chunks");
  }
  count_ = static_cast<std::uint32_t>(count);
  total_crc32_ = Crc32(buffer);
}

Chunk ChunkSplitter::chunk(std::uint32_t index) const {
  if (index >= count_) {
    throw InputError("ChunkSplitter: chunk " + std::to_string(index) + " of " +
                     std::to_string(count_) + " does not exist");
  }
  const std::size_t offset = static_cast<std::size_t>(index) * max_chunk_bytes_;
  const std::span<const std::uint8_t> data =
      buffer_.subspan(offset, std::min(max_chunk_bytes_, buffer_.size() - offset));
  Chunk c;
  c.index = index;
  c.count = count_;
  c.offset = offset;
  c.total_bytes = buffer_.size();
  c.crc32 = Crc32(data);
  c.total_crc32 = total_crc32_;
  c.data.assign(data.begin(), data.end());
  return c;
}

std::vector<Chunk> SplitIntoChunks(std::span<const std::uint8_t> buffer,
                                   std::size_t max_chunk_bytes) {
  const ChunkSplitter splitter(buffer, max_chunk_bytes);
  std::vector<Chunk> chunks;
  chunks.reserve(splitter.count());
  for (std::uint32_t i = 0; i < splitter.count(); ++i) chunks.push_back(splitter.chunk(i));
  return chunks;
}

ChunkAssembler::ChunkAssembler(std::string what) : what_(std::move(what)) {}

bool ChunkAssembler::Add(Chunk chunk) {
  Validate(chunk, what_);
  const auto reject = [&](const std::string& why) {
    throw InputError(what_ + ": " + Name(chunk) + " " + why);
  };
  const std::uint32_t crc = Crc32(chunk.data);
  if (crc != chunk.crc32) {
    reject("has CRC-32 " + Hex(crc) + ", it announces " + Hex(chunk.crc32));
  }
  if (count_ > 0) {
    if (chunk.count != count_) reject("contradicts the chunk count " + std::to_string(count_));
    if (chunk.total_bytes != total_bytes_) {
      reject("has total_bytes " + std::to_string(chunk.total_bytes) + ", earlier chunks " +
             std::to_string(total_bytes_));
    }
    if (chunk.total_crc32 != total_crc32_) {
      reject("has total_crc32 " + Hex(chunk.total_crc32) + ", earlier chunks " + Hex(total_crc32_));
    }
  }
  const auto held = chunks_.find(chunk.index);
  if (held != chunks_.end()) {
    if (held->second == chunk) return false;
    reject("differs from the chunk of that index already held");
  }
  // Contiguity with the neighbours held so far: every inconsistency shows at the chunk that
  // brings it, not only when the last one arrives.
  const auto next = chunks_.upper_bound(chunk.index);
  if (next != chunks_.end() && next->first == chunk.index + 1 &&
      chunk.offset + chunk.data.size() != next->second.offset) {
    reject("ends at " + std::to_string(chunk.offset + chunk.data.size()) + ", chunk " +
           std::to_string(next->first) + " starts at " + std::to_string(next->second.offset));
  }
  if (next != chunks_.begin()) {
    const auto previous = std::prev(next);
    const std::uint64_t end = previous->second.offset + previous->second.data.size();
    if (previous->first + 1 == chunk.index && end != chunk.offset) {
      reject("starts at " + std::to_string(chunk.offset) + ", chunk " +
             std::to_string(previous->first) + " ends at " + std::to_string(end));
    }
  }
  count_ = chunk.count;
  total_bytes_ = chunk.total_bytes;
  total_crc32_ = chunk.total_crc32;
  chunks_.emplace(chunk.index, std::move(chunk));
  return true;
}

std::vector<std::uint32_t> ChunkAssembler::Missing(std::size_t max) const {
  std::vector<std::uint32_t> missing;
  auto held = chunks_.begin();
  for (std::uint32_t i = 0; i < count_ && missing.size() < max; ++i) {
    if (held != chunks_.end() && held->first == i) {
      ++held;
    } else {
      missing.push_back(i);
    }
  }
  return missing;
}

std::vector<std::uint8_t> ChunkAssembler::Take() {
  if (!complete()) {
    throw InvariantError(what_ + ": Take() with " + std::to_string(received()) + " of " +
                         std::to_string(count_) + " chunks");
  }
  // Contiguous and complete (Add checked every pair of neighbours), so the chunks fill the
  // buffer exactly.
  std::vector<std::uint8_t> buffer;
  buffer.reserve(total_bytes_);
  for (auto& [index, chunk] : chunks_) {
    buffer.insert(buffer.end(), chunk.data.begin(), chunk.data.end());
    std::vector<std::uint8_t>().swap(chunk.data);
  }
  const std::uint32_t expected = total_crc32_;
  Reset();
  const std::uint32_t crc = Crc32(buffer);
  if (crc != expected) {
    throw InputError(what_ + ": the whole buffer has CRC-32 " + Hex(crc) +
                     ", its chunks announce " + Hex(expected));
  }
  return buffer;
}

void ChunkAssembler::Reset() {
  chunks_.clear();
  count_ = 0;
  total_bytes_ = 0;
  total_crc32_ = 0;
}

}  // namespace perennial::msg
