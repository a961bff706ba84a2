#include "mcap_format.h"

#include <lz4frame.h>
#include <zlib.h>
#define ZSTD_STATIC_LINKING_ONLY  // ZSTD_decompressBound (exported by the shared library too)
#include <zstd.h>

#include <limits>

#include "perennial/common/error.h"

namespace perennial::io {

std::string_view McapCompressionName(McapCompression compression) {
  switch (compression) {
    case McapCompression::kNone:
      return "";
    case McapCompression::kLz4:
      return "lz4";
    case McapCompression::kZstd:
      return "zstd";
  }
  return "";
}

std::optional<McapCompression> ParseMcapCompression(std::string_view name) {
  if (name.empty() || name == "none") return McapCompression::kNone;
  if (name == "lz4") return McapCompression::kLz4;
  if (name == "zstd") return McapCompression::kZstd;
  return std::nullopt;
}

namespace mcap {

uint32_t Crc32(std::span<const uint8_t> bytes, uint32_t crc) {
  // zlib takes uInt lengths; feed large buffers in pieces.
  constexpr size_t kStep = size_t{1} << 30;
  while (!bytes.empty()) {
    const size_t n = std::min(bytes.size(), kStep);
    crc = static_cast<uint32_t>(::crc32(crc, bytes.data(), static_cast<uInt>(n)));
    bytes = bytes.subspan(n);
  }
  return crc;
}

uint32_t Crc32Combine(uint32_t crc_a, uint32_t crc_b, uint64_t length_b) {
  return static_cast<uint32_t>(::crc32_combine(crc_a, crc_b, static_cast<z_off_t>(length_b)));
}

void Encoder::String(std::string_view s) {
  U32(static_cast<uint32_t>(s.size()));
  Raw(s.data(), s.size());
}

void Encoder::Bytes32(std::span<const uint8_t> b) {
  U32(static_cast<uint32_t>(b.size()));
  Raw(b.data(), b.size());
}

void Encoder::StringMap(const std::map<std::string, std::string>& m) {
  const size_t at = size();
  U32(0);
  for (const auto& [key, value] : m) {
    String(key);
    String(value);
  }
  PatchU32(at, static_cast<uint32_t>(size() - at - 4));
}

size_t Encoder::BeginRecord(uint8_t opcode) {
  U8(opcode);
  const size_t at = size();
  U64(0);
  return at;
}

void Encoder::EndRecord(size_t begin) {
  const uint64_t length = size() - begin - 8;
  std::memcpy(out_->data() + begin, &length, 8);
}

void Decoder::Fail(const std::string& what) const { throw DecodeError{pos_, what}; }

void Decoder::Need(uint64_t n, const char* field) const {
  if (n > remaining()) {
    throw DecodeError{pos_, std::string(field) + " needs " + std::to_string(n) + " bytes, " +
                                std::to_string(remaining()) + " left in the record"};
  }
}

uint8_t Decoder::U8(const char* field) {
  Need(1, field);
  return bytes_[pos_++];
}

uint16_t Decoder::U16(const char* field) {
  Need(2, field);
  uint16_t v;
  std::memcpy(&v, bytes_.data() + pos_, 2);
  pos_ += 2;
  return v;
}

uint32_t Decoder::U32(const char* field) {
  Need(4, field);
  uint32_t v;
  std::memcpy(&v, bytes_.data() + pos_, 4);
  pos_ += 4;
  return v;
}

uint64_t Decoder::U64(const char* field) {
  Need(8, field);
  uint64_t v;
  std::memcpy(&v, bytes_.data() + pos_, 8);
  pos_ += 8;
  return v;
}

int64_t Decoder::Time(const char* field) {
  const uint64_t at = pos_;
  const uint64_t v = U64(field);
  if (v > static_cast<uint64_t>(std::numeric_limits<int64_t>::max())) {
    throw DecodeError{at, std::string(field) + " " + std::to_string(v) +
                              " ns is beyond the int64 range this reader supports"};
  }
  return static_cast<int64_t>(v);
}

std::span<const uint8_t> Decoder::Take(uint64_t n, const char* field) {
  Need(n, field);
  auto r = bytes_.subspan(pos_, n);
  pos_ += n;
  return r;
}

std::string Decoder::String(const char* field) {
  const uint32_t n = U32(field);
  const auto b = Take(n, field);
  return std::string(reinterpret_cast<const char*>(b.data()), b.size());
}

std::span<const uint8_t> Decoder::Bytes32(const char* field) { return Take(U32(field), field); }

std::span<const uint8_t> Decoder::Bytes64(const char* field) { return Take(U64(field), field); }

std::map<std::string, std::string> Decoder::StringMap(const char* field) {
  Decoder entries(Bytes32(field));
  std::map<std::string, std::string> m;
  while (entries.remaining() > 0) {
    std::string key = entries.String(field);
    m[std::move(key)] = entries.String(field);
  }
  return m;
}

ChunkHeader DecodeChunk(Decoder& d) {
  ChunkHeader c;
  c.message_start_ns = d.Time("chunk message_start_time");
  c.message_end_ns = d.Time("chunk message_end_time");
  c.uncompressed_size = d.U64("chunk uncompressed_size");
  c.uncompressed_crc = d.U32("chunk uncompressed_crc");
  c.compression = d.String("chunk compression");
  c.records = d.Bytes64("chunk records");
  return c;
}

ChunkIndexRecord DecodeChunkIndex(Decoder& d) {
  ChunkIndexRecord r;
  r.message_start_ns = d.Time("chunk index message_start_time");
  r.message_end_ns = d.Time("chunk index message_end_time");
  r.chunk_start_offset = d.U64("chunk index chunk_start_offset");
  r.chunk_length = d.U64("chunk index chunk_length");
  Decoder offsets(d.Bytes32("chunk index message_index_offsets"));
  while (offsets.remaining() > 0) {
    const uint16_t channel = offsets.U16("chunk index message_index_offsets");
    r.message_index_offsets[channel] = offsets.U64("chunk index message_index_offsets");
  }
  r.message_index_length = d.U64("chunk index message_index_length");
  r.compression = d.String("chunk index compression");
  r.compressed_size = d.U64("chunk index compressed_size");
  r.uncompressed_size = d.U64("chunk index uncompressed_size");
  return r;
}

void EncodeChunkIndex(Encoder& e, const ChunkIndexRecord& r) {
  e.U64(static_cast<uint64_t>(r.message_start_ns));
  e.U64(static_cast<uint64_t>(r.message_end_ns));
  e.U64(r.chunk_start_offset);
  e.U64(r.chunk_length);
  e.U32(static_cast<uint32_t>(r.message_index_offsets.size() * (2 + 8)));
  for (const auto& [channel, offset] : r.message_index_offsets) {
    e.U16(channel);
    e.U64(offset);
  }
  e.U64(r.message_index_length);
  e.String(r.compression);
  e.U64(r.compressed_size);
  e.U64(r.uncompressed_size);
}

McapSchema DecodeSchema(Decoder& d) {
  McapSchema s;
  s.id = d.U16("schema id");
  s.name = d.String("schema name");
  s.encoding = d.String("schema encoding");
  const auto data = d.Bytes32("schema data");
  s.data.assign(reinterpret_cast<const char*>(data.data()), data.size());
  if (s.id == 0) d.Fail("schema id 0 is reserved for \"no schema\"");
  return s;
}

McapChannel DecodeChannel(Decoder& d) {
  McapChannel c;
  c.id = d.U16("channel id");
  c.schema_id = d.U16("channel schema_id");
  c.topic = d.String("channel topic");
  c.message_encoding = d.String("channel message_encoding");
  c.metadata = d.StringMap("channel metadata");
  return c;
}

McapStatistics DecodeStatistics(Decoder& d) {
  McapStatistics s;
  s.message_count = d.U64("statistics message_count");
  s.schema_count = d.U16("statistics schema_count");
  s.channel_count = d.U32("statistics channel_count");
  s.attachment_count = d.U32("statistics attachment_count");
  s.metadata_count = d.U32("statistics metadata_count");
  s.chunk_count = d.U32("statistics chunk_count");
  s.message_start_ns = d.Time("statistics message_start_time");
  s.message_end_ns = d.Time("statistics message_end_time");
  Decoder counts(d.Bytes32("statistics channel_message_counts"));
  while (counts.remaining() > 0) {
    const uint16_t channel = counts.U16("statistics channel_message_counts");
    s.channel_message_counts[channel] = counts.U64("statistics channel_message_counts");
  }
  return s;
}

void EncodeStatistics(Encoder& e, const McapStatistics& s) {
  e.U64(s.message_count);
  e.U16(s.schema_count);
  e.U32(s.channel_count);
  e.U32(s.attachment_count);
  e.U32(s.metadata_count);
  e.U32(s.chunk_count);
  e.U64(static_cast<uint64_t>(s.message_start_ns));
  e.U64(static_cast<uint64_t>(s.message_end_ns));
  e.U32(static_cast<uint32_t>(s.channel_message_counts.size() * (2 + 8)));
  for (const auto& [channel, count] : s.channel_message_counts) {
    e.U16(channel);
    e.U64(count);
  }
}

// A declared chunk size beyond this is taken as damage rather than allocated: chunks are a few
// MiB in practice, and a corrupt length must not make the reader allocate gigabytes.
constexpr uint64_t kMaxChunkBytes = uint64_t{4} << 30;

struct Codecs::State {
  ZSTD_CCtx* zstd_c = nullptr;
  ZSTD_DCtx* zstd_d = nullptr;
  LZ4F_dctx* lz4_d = nullptr;
  ~State() {
    ZSTD_freeCCtx(zstd_c);
    ZSTD_freeDCtx(zstd_d);
    if (lz4_d) LZ4F_freeDecompressionContext(lz4_d);
  }
};

Codecs::Codecs() : state_(std::make_unique<State>()) {}
Codecs::~Codecs() = default;
Codecs::Codecs(Codecs&&) noexcept = default;
Codecs& Codecs::operator=(Codecs&&) noexcept = default;

void Codecs::Compress(McapCompression compression, int level, std::span<const uint8_t> in,
                      std::vector<uint8_t>* out) {
  switch (compression) {
    case McapCompression::kNone:
      out->assign(in.begin(), in.end());
      return;
    case McapCompression::kZstd: {
      if (!state_->zstd_c) state_->zstd_c = ZSTD_createCCtx();
      if (!state_->zstd_c) throw Error("zstd: cannot create a compression context");
      out->resize(ZSTD_compressBound(in.size()));
      const size_t n = ZSTD_compressCCtx(state_->zstd_c, out->data(), out->size(), in.data(),
                                         in.size(), level == 0 ? 1 : level);
      if (ZSTD_isError(n)) throw Error(std::string("zstd compression failed: ") + ZSTD_getErrorName(n));
      out->resize(n);
      return;
    }
    case McapCompression::kLz4: {
      LZ4F_preferences_t prefs{};
      prefs.frameInfo.contentSize = in.size();
      prefs.compressionLevel = level;
      out->resize(LZ4F_compressFrameBound(in.size(), &prefs));
      const size_t n = LZ4F_compressFrame(out->data(), out->size(), in.data(), in.size(), &prefs);
      if (LZ4F_isError(n)) throw Error(std::string("lz4 compression failed: ") + LZ4F_getErrorName(n));
      out->resize(n);
      return;
    }
  }
}

void Codecs::Decompress(std::string_view name, std::span<const uint8_t> in,
                        uint64_t uncompressed_size, std::vector<uint8_t>* out) {
  auto fail = [](const std::string& what) { throw DecodeError{0, what}; };
  if (uncompressed_size > kMaxChunkBytes) {
    fail("declared uncompressed size " + std::to_string(uncompressed_size) +
         " exceeds the 4 GiB this reader accepts for a chunk");
  }
  if (name.empty()) {
    if (in.size() != uncompressed_size) {
      fail("uncompressed chunk holds " + std::to_string(in.size()) + " bytes but declares " +
           std::to_string(uncompressed_size));
    }
    out->assign(in.begin(), in.end());
    return;
  }
  if (name == "zstd") {
    // Check the first frame's stated size before allocating; when it is the only frame (as every
    // known writer makes it) it must be the chunk's.
    const unsigned long long content = ZSTD_getFrameContentSize(in.data(), in.size());
    if (content == ZSTD_CONTENTSIZE_ERROR) fail("zstd data is not a valid zstd frame");
    const size_t frame_size = ZSTD_findFrameCompressedSize(in.data(), in.size());
    const bool single_frame = !ZSTD_isError(frame_size) && frame_size == in.size();
    if (content != ZSTD_CONTENTSIZE_UNKNOWN &&
        (content > uncompressed_size || (single_frame && content != uncompressed_size))) {
      fail("zstd frame holds " + std::to_string(content) + " bytes but the chunk declares " +
           std::to_string(uncompressed_size));
    }
    // Whatever the frames say, the data cannot decompress to more than this (each block holds at
    // most 128 KiB): a larger declared size is refused before it is allocated.
    const unsigned long long bound = ZSTD_decompressBound(in.data(), in.size());
    if (bound == ZSTD_CONTENTSIZE_ERROR) fail("zstd data is not a valid sequence of zstd frames");
    if (uncompressed_size > bound) {
      fail("the chunk declares " + std::to_string(uncompressed_size) + " bytes but its zstd data holds at most " +
           std::to_string(bound));
    }
    if (!state_->zstd_d) state_->zstd_d = ZSTD_createDCtx();
    if (!state_->zstd_d) throw Error("zstd: cannot create a decompression context");
    out->resize(uncompressed_size);
    const size_t n =
        ZSTD_decompressDCtx(state_->zstd_d, out->data(), out->size(), in.data(), in.size());
    if (ZSTD_isError(n)) fail(std::string("zstd decompression failed: ") + ZSTD_getErrorName(n));
    if (n != uncompressed_size) {
      fail("zstd data decompresses to " + std::to_string(n) + " bytes, the chunk declares " +
           std::to_string(uncompressed_size));
    }
    return;
  }
  if (name == "lz4") {
    if (!state_->lz4_d && LZ4F_isError(LZ4F_createDecompressionContext(&state_->lz4_d, LZ4F_VERSION))) {
      throw Error("lz4: cannot create a decompression context");
    }
    LZ4F_resetDecompressionContext(state_->lz4_d);
    size_t src_done = 0;
    if (!in.empty()) {
      // The frame header states the content size: check it before allocating the output. Every
      // known writer puts one frame in a chunk, so the frame's size is the chunk's.
      LZ4F_frameInfo_t info{};
      size_t header_n = in.size();
      const size_t r = LZ4F_getFrameInfo(state_->lz4_d, &info, in.data(), &header_n);
      if (LZ4F_isError(r)) {
        LZ4F_resetDecompressionContext(state_->lz4_d);
        fail(std::string("lz4 frame header is invalid: ") + LZ4F_getErrorName(r));
      }
      if (info.contentSize != 0 && info.contentSize != uncompressed_size) {
        LZ4F_resetDecompressionContext(state_->lz4_d);
        fail("lz4 frame holds " + std::to_string(info.contentSize) +
             " bytes but the chunk declares " + std::to_string(uncompressed_size));
      }
      src_done = header_n;
    }
    out->resize(uncompressed_size);
    size_t dst_done = 0;
    while (src_done < in.size()) {
      size_t src_n = in.size() - src_done;
      size_t dst_n = out->size() - dst_done;
      const size_t hint = LZ4F_decompress(state_->lz4_d, out->data() + dst_done, &dst_n,
                                          in.data() + src_done, &src_n, nullptr);
      if (LZ4F_isError(hint)) {
        LZ4F_resetDecompressionContext(state_->lz4_d);
        fail(std::string("lz4 decompression failed: ") + LZ4F_getErrorName(hint));
      }
      src_done += src_n;
      dst_done += dst_n;
      if (src_n == 0 && dst_n == 0) {
        // No progress: the output is full but the frame wants to go on.
        LZ4F_resetDecompressionContext(state_->lz4_d);
        fail("lz4 data decompresses to more than the declared " +
             std::to_string(uncompressed_size) + " bytes");
      }
      if (hint == 0 && src_done < in.size()) continue;  // next concatenated frame
      if (hint != 0 && src_done == in.size()) {
        LZ4F_resetDecompressionContext(state_->lz4_d);
        fail("lz4 frame is truncated");
      }
    }
    if (dst_done != uncompressed_size) {
      fail("lz4 data decompresses to " + std::to_string(dst_done) + " bytes, the chunk declares " +
           std::to_string(uncompressed_size));
    }
    return;
  }
  fail("unsupported chunk compression \"" + std::string(name) + "\"");
}

}  // namespace mcap
}  // namespace perennial::io
