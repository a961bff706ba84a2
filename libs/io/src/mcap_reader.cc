#include "perennial/io/mcap_reader.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <queue>
#include <set>
#include <unordered_map>

#include "mcap_format.h"
#include "perennial/common/error.h"

namespace perennial::io {

using mcap::DecodeError;
using mcap::Decoder;

bool McapReadOptions::Check(std::string* why) const {
  if (start_ns < 0 || end_ns < start_ns) {
    if (why) {
      *why = "time range [" + std::to_string(start_ns) + ", " + std::to_string(end_ns) +
             ") must have 0 <= start_ns <= end_ns";
    }
    return false;
  }
  return true;
}

namespace {

std::string Hex(uint8_t opcode) {
  static constexpr char kDigits[] = "0123456789abcdef";
  return std::string("0x") + kDigits[opcode >> 4] + kDigits[opcode & 15];
}

// A unit of message access: a chunk, or a message record outside chunks (files written without
// chunking). Sources are loaded lazily, in order of their first log time.
struct Source {
  uint64_t offset = 0;  // of the record in the file
  uint64_t length = 0;  // of the whole record
  int64_t start_ns = 0;
  int64_t end_ns = 0;
  bool chunk = true;
  std::string compression;         // as the index or the chunk header says
  std::vector<uint16_t> channels;  // channels with messages in it; empty: unknown
  std::string damage;              // found damaged when scanning: reading it fails with this
};

// A chunk or record failed to decode; `offset` is absolute in the file.
struct RecordDamage {
  uint64_t offset;
  std::string what;
};

}  // namespace

struct McapReader::Impl {
  std::filesystem::path path;
  int fd = -1;
  uint64_t file_size = 0;
  std::string profile;
  std::string library;
  McapReadStatus status;
  std::map<uint16_t, McapSchema> schemas;
  std::map<uint16_t, McapChannel> channels;
  std::optional<McapStatistics> statistics;
  std::vector<McapChunkInfo> chunks;
  std::vector<Source> sources;
  std::vector<std::pair<uint64_t, uint64_t>> metadata_records;  // offset, length (whole record)
  uint64_t data_start = 0;  // first record after the Header
  mcap::Codecs codecs;
  std::vector<uint8_t> record;
  std::vector<uint8_t> decompressed;

  ~Impl() {
    if (fd >= 0) ::close(fd);
  }

  [[noreturn]] void Fail(uint64_t offset, const std::string& what) const {
    throw InputError(path.string() + ": " + what + " at offset " + std::to_string(offset));
  }

  // Reads exactly [offset, offset + n); the caller has checked the range against file_size.
  void ReadAt(uint64_t offset, uint64_t n, std::vector<uint8_t>* out) const {
    out->resize(n);
    uint64_t done = 0;
    while (done < n) {
      const ssize_t got = ::pread(fd, out->data() + done, n - done, static_cast<off_t>(offset + done));
      if (got < 0 && errno == EINTR) continue;
      if (got <= 0) {
        throw InputError(path.string() + ": cannot read " + std::to_string(n) + " bytes at offset " +
                         std::to_string(offset) + (got < 0 ? std::string(": ") + std::strerror(errno)
                                                           : std::string(": the file shrank")));
      }
      done += static_cast<uint64_t>(got);
    }
  }

  void NoteDamage(uint64_t offset, const std::string& what) {
    if (!status.damaged) {
      status.damaged = true;
      status.damage_offset = offset;
    }
    if (!status.message.empty()) status.message += "; ";
    status.message += what + " at offset " + std::to_string(offset);
  }

  void AddSchema(McapSchema schema) { schemas.try_emplace(schema.id, std::move(schema)); }
  void AddChannel(McapChannel channel) { channels.try_emplace(channel.id, std::move(channel)); }

  void ReadHeader() {
    if (file_size < sizeof(mcap::kMagic)) {
      throw InputError(path.string() + ": not an MCAP file: " + std::to_string(file_size) +
                       " bytes, shorter than the 8-byte magic (empty or truncated)");
    }
    std::vector<uint8_t> bytes;
    ReadAt(0, sizeof(mcap::kMagic), &bytes);
    if (!std::equal(bytes.begin(), bytes.end(), std::begin(mcap::kMagic))) {
      throw InputError(path.string() + ": not an MCAP file (bad magic at offset 0)");
    }
    const uint64_t at = sizeof(mcap::kMagic);
    if (file_size - at < mcap::kRecordPrefix) Fail(at, "truncated Header record");
    ReadAt(at, mcap::kRecordPrefix, &bytes);
    Decoder prefix(bytes);
    const uint8_t opcode = prefix.U8("opcode");
    const uint64_t length = prefix.U64("length");
    if (opcode != mcap::kHeader) Fail(at, "expected a Header record (0x01), found opcode " + Hex(opcode));
    if (length > file_size - at - mcap::kRecordPrefix) {
      Fail(at, "Header record declares " + std::to_string(length) + " bytes but only " +
                   std::to_string(file_size - at - mcap::kRecordPrefix) + " remain (truncated or corrupt length)");
    }
    ReadAt(at + mcap::kRecordPrefix, length, &bytes);
    try {
      Decoder d(bytes);
      profile = d.String("header profile");
      library = d.String("header library");
    } catch (const DecodeError& e) {
      Fail(at + mcap::kRecordPrefix + e.position, "bad Header record: " + e.what);
    }
    data_start = at + mcap::kRecordPrefix + length;
  }

  // Index-based access through the summary. Returns false with `why` when the summary is absent or
  // unusable; `damaged` tells whether that is damage (rather than a file written without one).
  bool ReadSummary(std::string* why, bool* damaged, uint64_t* damage_at) {
    *damaged = true;
    constexpr uint64_t kTail = mcap::kRecordPrefix + mcap::kFooterBody + sizeof(mcap::kMagic);
    if (file_size < data_start + kTail) {
      *why = "file too short for a footer (truncated)";
      *damage_at = file_size;
      return false;
    }
    const uint64_t footer_at = file_size - kTail;
    std::vector<uint8_t> tail;
    ReadAt(footer_at, kTail, &tail);
    if (!std::equal(tail.end() - sizeof(mcap::kMagic), tail.end(), std::begin(mcap::kMagic))) {
      *why = "no closing magic (truncated, or the writer did not finish)";
      *damage_at = file_size;
      return false;
    }
    Decoder footer(tail);
    const uint8_t opcode = footer.U8("opcode");
    const uint64_t length = footer.U64("length");
    if (opcode != mcap::kFooter || length != mcap::kFooterBody) {
      *why = "no Footer record before the closing magic";
      *damage_at = footer_at;
      return false;
    }
    const uint64_t summary_start = footer.U64("summary_start");
    const uint64_t summary_offset_start = footer.U64("summary_offset_start");
    const uint32_t summary_crc = footer.U32("summary_crc");
    if (summary_start == 0) {
      *damaged = false;
      *why = "the file has no summary section";
      return false;
    }
    if (summary_start < data_start || summary_start > footer_at ||
        (summary_offset_start != 0 &&
         (summary_offset_start < summary_start || summary_offset_start > footer_at))) {
      *why = "footer points at a summary outside the file's summary area";
      *damage_at = footer_at;
      return false;
    }
    std::vector<uint8_t> summary;
    // The CRC covers the summary and the footer up to (not including) the CRC itself.
    ReadAt(summary_start, footer_at + mcap::kRecordPrefix + 16 - summary_start, &summary);
    if (summary_crc != 0 && mcap::Crc32(summary) != summary_crc) {
      *why = "summary CRC mismatch";
      *damage_at = summary_start;
      return false;
    }
    const uint64_t summary_end = footer_at - summary_start;
    std::vector<mcap::ChunkIndexRecord> indexes;
    std::optional<McapStatistics> stats;
    std::map<uint16_t, McapSchema> found_schemas;
    std::map<uint16_t, McapChannel> found_channels;
    std::vector<std::pair<uint64_t, uint64_t>> found_metadata;
    uint64_t pos = 0;
    try {
      while (pos < summary_end) {
        Decoder d(std::span<const uint8_t>(summary).subspan(pos, summary_end - pos));
        const uint8_t op = d.U8("opcode");
        const uint64_t len = d.U64("record length");
        Decoder body(d.Take(len, "record body"));
        switch (op) {
          case mcap::kSchema: {
            McapSchema s = mcap::DecodeSchema(body);
            found_schemas.try_emplace(s.id, std::move(s));
            break;
          }
          case mcap::kChannel: {
            McapChannel c = mcap::DecodeChannel(body);
            found_channels.try_emplace(c.id, std::move(c));
            break;
          }
          case mcap::kChunkIndex:
            indexes.push_back(mcap::DecodeChunkIndex(body));
            break;
          case mcap::kStatistics:
            stats = mcap::DecodeStatistics(body);
            break;
          case mcap::kMetadataIndex: {
            const uint64_t at = body.U64("metadata index offset");
            const uint64_t size = body.U64("metadata index length");
            if (at < data_start || size < mcap::kRecordPrefix || at > summary_start ||
                size > summary_start - at) {
              body.Fail("metadata index points outside the data section");
            }
            found_metadata.emplace_back(at, size);
            break;
          }
          default:  // attachment indexes, summary offsets, records of later versions
            break;
        }
        pos += mcap::kRecordPrefix + len;
      }
    } catch (const DecodeError& e) {
      *why = "malformed summary record (" + e.what + ")";
      *damage_at = summary_start + pos;
      return false;
    }
    for (const auto& index : indexes) {
      if (index.chunk_start_offset < data_start || index.chunk_length < mcap::kRecordPrefix ||
          index.chunk_length > summary_start ||
          index.chunk_start_offset > summary_start - index.chunk_length) {
        *why = "chunk index points outside the data section (chunk at " +
               std::to_string(index.chunk_start_offset) + ")";
        *damage_at = summary_start;
        return false;
      }
    }
    if (indexes.empty() && (!stats || stats->message_count > 0)) {
      // Messages outside chunks have no index: only a scan finds them.
      *damaged = false;
      *why = "the summary has no chunk indexes";
      return false;
    }
    const bool summary_has_schemas = !found_schemas.empty();
    const bool summary_has_channels = !found_channels.empty();
    schemas = std::move(found_schemas);
    channels = std::move(found_channels);
    metadata_records = std::move(found_metadata);
    statistics = stats;
    CompleteDefinitions(indexes, summary_start, summary_has_schemas, summary_has_channels);
    for (const auto& index : indexes) {
      chunks.push_back({index.chunk_start_offset, index.chunk_length, index.message_start_ns,
                        index.message_end_ns, index.compression, index.compressed_size,
                        index.uncompressed_size});
      Source s;
      s.offset = index.chunk_start_offset;
      s.length = index.chunk_length;
      s.start_ns = index.message_start_ns;
      s.end_ns = index.message_end_ns;
      s.compression = index.compression;
      for (const auto& [channel, offset] : index.message_index_offsets) s.channels.push_back(channel);
      sources.push_back(std::move(s));
    }
    return true;
  }

  // The summary should repeat every Schema and Channel record of the data section, but some
  // writers leave them out (all of them, or those of some channels). Finds the channels the
  // summary's chunk indexes and statistics refer to without defining them, and the schemas its
  // channels refer to, reads their records from the data section (chunks included) and says so in
  // status.warnings. When the summary holds no Channel record at all (or no Schema record while one
  // is missing), every one in the file is read; otherwise the walk stops once nothing is missing.
  void CompleteDefinitions(const std::vector<mcap::ChunkIndexRecord>& indexes, uint64_t data_end,
                           bool summary_has_schemas, bool summary_has_channels) {
    std::set<uint16_t> missing_channels;
    for (const auto& index : indexes) {
      for (const auto& [id, offset] : index.message_index_offsets) {
        if (!channels.contains(id)) missing_channels.insert(id);
      }
    }
    if (statistics) {
      for (const auto& [id, n] : statistics->channel_message_counts) {
        if (n > 0 && !channels.contains(id)) missing_channels.insert(id);
      }
    }
    auto schema_missing = [&](uint16_t id) { return id != 0 && !schemas.contains(id); };
    bool schemas_missing = false;
    for (const auto& [id, channel] : channels) schemas_missing |= schema_missing(channel.schema_id);
    const bool all_channels = !summary_has_channels && !indexes.empty();
    if (!all_channels && missing_channels.empty() && !schemas_missing) return;

    // Definitions met in the file, the first of each id (and whether it was inside a chunk).
    std::map<uint16_t, std::pair<McapSchema, bool>> seen_schemas;
    std::map<uint16_t, std::pair<McapChannel, bool>> seen_channels;
    std::vector<std::string> unreadable;  // what the walk could not read
    bool all_schemas = !summary_has_schemas && (schemas_missing || all_channels);
    // Whether the walk has all it needs (only asked when not reading every definition).
    auto complete = [&] {
      if (all_channels || all_schemas) return false;
      for (uint16_t id : missing_channels) {
        if (!seen_channels.contains(id)) return false;
      }
      auto resolved = [&](uint16_t schema_id) {
        return !schema_missing(schema_id) || seen_schemas.contains(schema_id);
      };
      for (const auto& [id, channel] : channels) {
        if (!resolved(channel.schema_id)) return false;
      }
      for (uint16_t id : missing_channels) {
        if (!resolved(seen_channels.at(id).first.schema_id)) return false;
      }
      return true;
    };
    auto note = [&](uint8_t op, Decoder& body, bool in_chunk) {
      if (op == mcap::kSchema) {
        McapSchema s = mcap::DecodeSchema(body);
        const uint16_t id = s.id;
        seen_schemas.try_emplace(id, std::move(s), in_chunk);
      } else if (op == mcap::kChannel) {
        McapChannel c = mcap::DecodeChannel(body);
        const uint16_t id = c.id;
        seen_channels.try_emplace(id, std::move(c), in_chunk);
      }
    };
    std::vector<uint8_t> raw;
    std::vector<uint8_t> inflated;
    uint64_t pos = data_start;
    while (!complete()) {
      if (data_end - pos < mcap::kRecordPrefix) break;
      ReadAt(pos, mcap::kRecordPrefix, &raw);
      uint8_t op;
      uint64_t len;
      std::memcpy(&op, raw.data(), 1);
      std::memcpy(&len, raw.data() + 1, 8);
      if (op == mcap::kDataEnd) break;
      if (len > data_end - pos - mcap::kRecordPrefix) {
        unreadable.push_back("the record at offset " + std::to_string(pos) + " (opcode " + Hex(op) +
                             ") runs past the data section");
        break;
      }
      if (op == mcap::kSchema || op == mcap::kChannel) {
        ReadAt(pos, mcap::kRecordPrefix + len, &raw);
        try {
          Decoder body(std::span<const uint8_t>(raw).subspan(mcap::kRecordPrefix));
          note(op, body, false);
        } catch (const DecodeError& e) {
          unreadable.push_back("the record at offset " + std::to_string(pos) + ": " + e.what);
        }
      } else if (op == mcap::kChunk) {
        ReadAt(pos, mcap::kRecordPrefix + len, &raw);
        try {
          const std::span<const uint8_t> records = DecodeChunkRecord(pos, raw, &inflated);
          uint64_t at = 0;
          try {
            while (at < records.size()) {
              Decoder d(records.subspan(at));
              const uint8_t inner = d.U8("opcode");
              const uint64_t inner_len = d.U64("record length");
              Decoder body(d.Take(inner_len, "record body"));
              note(inner, body, true);
              at += mcap::kRecordPrefix + inner_len;
            }
          } catch (const DecodeError& e) {
            unreadable.push_back("the chunk at offset " + std::to_string(pos) + " (chunk byte " +
                                 std::to_string(at) + ": " + e.what + ")");
          }
        } catch (const RecordDamage& e) {
          unreadable.push_back("the chunk at offset " + std::to_string(pos) + " (" + e.what + ")");
        }
      }
      pos += mcap::kRecordPrefix + len;
    }

    // Adopt what was found; count where it came from for the warning.
    int in_chunks = 0;
    int outside = 0;
    std::vector<std::string> added_channels;
    std::vector<std::string> added_schemas;
    std::vector<std::string> lost;
    auto adopt_channel = [&](const McapChannel& c, bool in_chunk) {
      added_channels.push_back(std::to_string(c.id) + " (" + c.topic + ")");
      (in_chunk ? in_chunks : outside) += 1;
      channels.try_emplace(c.id, c);
    };
    for (const auto& [id, found] : seen_channels) {
      if (!channels.contains(id) && (all_channels || missing_channels.contains(id))) {
        adopt_channel(found.first, found.second);
      }
    }
    for (uint16_t id : missing_channels) {
      if (!channels.contains(id)) {
        lost.push_back("the summary counts messages of channel " + std::to_string(id) +
                       " but no Channel record in the file defines it; they cannot be read");
      }
    }
    for (const auto& [id, found] : seen_schemas) {
      if (schemas.contains(id)) continue;
      bool used = all_schemas;
      for (const auto& [cid, channel] : channels) used |= channel.schema_id == id;
      if (!used) continue;
      added_schemas.push_back(std::to_string(id) + " (" + found.first.name + ")");
      (found.second ? in_chunks : outside) += 1;
      schemas.try_emplace(id, found.first);
    }
    for (const auto& [id, channel] : channels) {
      if (schema_missing(channel.schema_id)) {
        lost.push_back("channel " + std::to_string(id) + " (" + channel.topic + ") refers to schema " +
                       std::to_string(channel.schema_id) +
                       ", which no Schema record in the file defines; it is read without a schema");
      }
    }
    auto list = [](const std::vector<std::string>& items) {
      constexpr size_t kShown = 10;
      std::string out;
      for (size_t i = 0; i < items.size() && i < kShown; ++i) out += (i ? ", " : "") + items[i];
      if (items.size() > kShown) out += " and " + std::to_string(items.size() - kShown) + " more";
      return out;
    };
    if (!added_channels.empty() || !added_schemas.empty()) {
      std::string w = "the summary lacks the ";
      if (!added_channels.empty()) {
        w += added_channels.size() == 1 ? "Channel record of channel " : "Channel records of channels ";
        w += list(added_channels);
      }
      if (!added_channels.empty() && !added_schemas.empty()) w += " and the ";
      if (!added_schemas.empty()) {
        w += added_schemas.size() == 1 ? "Schema record of schema " : "Schema records of schemas ";
        w += list(added_schemas);
      }
      w += added_channels.size() + added_schemas.size() == 1 ? "; read it from " : "; read them from ";
      w += outside == 0     ? "the chunks"
           : in_chunks == 0 ? "the data section"
                            : "the data section and its chunks";
      status.warnings.push_back(std::move(w));
    }
    for (std::string& w : lost) {
      if (!unreadable.empty()) w += " (unreadable: " + list(unreadable) + ")";
      status.warnings.push_back(std::move(w));
    }
  }

  // Decodes the records of a chunk (or of the data section) in `bytes`, adding schemas and
  // channels, and calls on_message(position, channel, sequence, log, publish, data) for messages.
  template <typename OnMessage>
  void DecodeRecords(std::span<const uint8_t> bytes, OnMessage&& on_message) {
    uint64_t pos = 0;
    while (pos < bytes.size()) {
      Decoder d(bytes.subspan(pos));
      try {
        const uint8_t op = d.U8("opcode");
        const uint64_t len = d.U64("record length");
        Decoder body(d.Take(len, "record body"));
        if (op == mcap::kSchema) {
          AddSchema(mcap::DecodeSchema(body));
        } else if (op == mcap::kChannel) {
          AddChannel(mcap::DecodeChannel(body));
        } else if (op == mcap::kMessage) {
          const uint16_t channel = body.U16("message channel_id");
          const uint32_t sequence = body.U32("message sequence");
          const int64_t log_ns = body.Time("message log_time");
          const int64_t publish_ns = body.Time("message publish_time");
          if (!channels.contains(channel)) {
            body.Fail("message refers to unknown channel id " + std::to_string(channel));
          }
          on_message(pos, channel, sequence, log_ns, publish_ns, body.Rest());
        }
        pos += mcap::kRecordPrefix + len;
      } catch (const DecodeError& e) {
        throw RecordDamage{pos, "record at chunk byte " + std::to_string(pos) + ": " + e.what};
      }
    }
  }

  // Reads the chunk record of `source` into `*raw` and returns its uncompressed records: a span of
  // `*raw` itself when the chunk is uncompressed, else of `*out`.
  std::span<const uint8_t> LoadChunk(const Source& source, std::vector<uint8_t>* raw,
                                     std::vector<uint8_t>* out) {
    if (!source.damage.empty()) throw RecordDamage{source.offset, source.damage};
    ReadAt(source.offset, source.length, raw);
    return DecodeChunkRecord(source.offset, *raw, out);
  }

  // Decodes a whole Chunk record (prefix included) at file offset `at`, checks the CRC of its
  // records and returns them (inside `bytes` when uncompressed, else decompressed into `out`).
  std::span<const uint8_t> DecodeChunkRecord(uint64_t at, std::span<const uint8_t> bytes,
                                             std::vector<uint8_t>* out) {
    Decoder d(bytes);
    mcap::ChunkHeader header;
    std::span<const uint8_t> records;
    try {
      const uint8_t op = d.U8("opcode");
      const uint64_t len = d.U64("record length");
      if (op != mcap::kChunk) d.Fail("expected a Chunk record (0x06), found opcode " + Hex(op));
      if (len != bytes.size() - mcap::kRecordPrefix) {
        d.Fail("Chunk record length " + std::to_string(len) + " differs from the index's " +
               std::to_string(bytes.size() - mcap::kRecordPrefix));
      }
      Decoder body(d.Take(len, "chunk body"));
      header = mcap::DecodeChunk(body);
      if (header.compression.empty()) {
        if (header.records.size() != header.uncompressed_size) {
          d.Fail("uncompressed chunk holds " + std::to_string(header.records.size()) +
                 " bytes but declares " + std::to_string(header.uncompressed_size));
        }
        records = header.records;
      } else {
        codecs.Decompress(header.compression, header.records, header.uncompressed_size, out);
        records = *out;
      }
    } catch (const DecodeError& e) {
      throw RecordDamage{at, "chunk: " + e.what};
    }
    if (header.uncompressed_crc != 0) {
      const uint32_t crc = mcap::Crc32(records);
      if (crc != header.uncompressed_crc) {
        throw RecordDamage{at, "chunk CRC mismatch (stored " + std::to_string(header.uncompressed_crc) +
                                   ", computed " + std::to_string(crc) + ")"};
      }
    }
    return records;
  }

  // Reads the data section record by record (no usable summary), rebuilding chunks, sources,
  // schemas, channels and statistics, and noting damage.
  void Scan() {
    McapStatistics stats;
    uint64_t pos = data_start;
    uint32_t data_crc = 0;
    {
      std::vector<uint8_t> head;
      ReadAt(0, data_start, &head);
      data_crc = mcap::Crc32(head);
    }
    int64_t latest_ns = 0;
    bool ended = false;
    auto count = [&](uint16_t channel, int64_t log_ns) {
      if (stats.message_count == 0) {
        stats.message_start_ns = stats.message_end_ns = log_ns;
      } else {
        stats.message_start_ns = std::min(stats.message_start_ns, log_ns);
        stats.message_end_ns = std::max(stats.message_end_ns, log_ns);
      }
      latest_ns = std::max(latest_ns, log_ns);
      ++stats.message_count;
      ++stats.channel_message_counts[channel];
    };
    while (pos < file_size && !ended) {
      if (file_size - pos < mcap::kRecordPrefix) {
        NoteDamage(pos, "truncated record (" + std::to_string(file_size - pos) + " bytes left)");
        break;
      }
      ReadAt(pos, mcap::kRecordPrefix, &record);
      uint8_t op;
      uint64_t len;
      std::memcpy(&op, record.data(), 1);
      std::memcpy(&len, record.data() + 1, 8);
      if (len > file_size - pos - mcap::kRecordPrefix) {
        NoteDamage(pos, "record (opcode " + Hex(op) + ") declares " + std::to_string(len) +
                            " bytes but only " + std::to_string(file_size - pos - mcap::kRecordPrefix) +
                            " remain (truncated or corrupt length)");
        break;
      }
      if (op == mcap::kDataEnd || op == mcap::kFooter) {
        if (op == mcap::kDataEnd) {
          ReadAt(pos, mcap::kRecordPrefix + len, &record);
          Decoder d(std::span<const uint8_t>(record).subspan(mcap::kRecordPrefix));
          try {
            const uint32_t stored = d.U32("data_section_crc");
            if (stored != 0 && stored != data_crc) {
              NoteDamage(pos, "data section CRC mismatch (stored " + std::to_string(stored) +
                                  ", computed " + std::to_string(data_crc) + ")");
            }
          } catch (const DecodeError& e) {
            NoteDamage(pos, "bad DataEnd record: " + e.what);
          }
        }
        ended = true;
        break;
      }
      ReadAt(pos, mcap::kRecordPrefix + len, &record);
      data_crc = mcap::Crc32(record, data_crc);
      Decoder body(std::span<const uint8_t>(record).subspan(mcap::kRecordPrefix));
      try {
        switch (op) {
          case mcap::kSchema:
            AddSchema(mcap::DecodeSchema(body));
            break;
          case mcap::kChannel:
            AddChannel(mcap::DecodeChannel(body));
            break;
          case mcap::kMessage: {
            const uint16_t channel = body.U16("message channel_id");
            body.U32("message sequence");
            const int64_t log_ns = body.Time("message log_time");
            body.Time("message publish_time");
            if (!channels.contains(channel)) {
              body.Fail("message refers to unknown channel id " + std::to_string(channel));
            }
            count(channel, log_ns);
            Source s;
            s.offset = pos;
            s.length = mcap::kRecordPrefix + len;
            s.start_ns = s.end_ns = log_ns;
            s.chunk = false;
            s.channels = {channel};
            sources.push_back(std::move(s));
            break;
          }
          case mcap::kChunk:
            ScanChunk(pos, len, latest_ns, count);
            ++stats.chunk_count;
            break;
          case mcap::kAttachment:
            ++stats.attachment_count;
            break;
          case mcap::kMetadata:
            ++stats.metadata_count;
            metadata_records.emplace_back(pos, mcap::kRecordPrefix + len);
            break;
          default:  // message indexes, and records this reader does not need
            break;
        }
      } catch (const DecodeError& e) {
        NoteDamage(pos, "bad record (opcode " + Hex(op) + "): " + e.what);
      }
      pos += mcap::kRecordPrefix + len;
    }
    if (!ended && !status.damaged) {
      NoteDamage(file_size, "the data section ends without a DataEnd record (truncated)");
    }
    stats.schema_count = static_cast<uint16_t>(std::min<size_t>(schemas.size(), 0xFFFF));
    stats.channel_count = static_cast<uint32_t>(channels.size());
    statistics = stats;
  }

  template <typename Count>
  void ScanChunk(uint64_t pos, uint64_t len, int64_t latest_ns, Count& count) {
    Source s;
    s.offset = pos;
    s.length = mcap::kRecordPrefix + len;
    s.start_ns = s.end_ns = latest_ns;
    McapChunkInfo info{pos, s.length, latest_ns, latest_ns, "", 0, 0};
    try {
      Decoder body(std::span<const uint8_t>(record).subspan(mcap::kRecordPrefix));
      const mcap::ChunkHeader header = mcap::DecodeChunk(body);
      s.start_ns = info.message_start_ns = header.message_start_ns;
      s.end_ns = info.message_end_ns = header.message_end_ns;
      info.compression = s.compression = header.compression;
      info.compressed_size = header.records.size();
      info.uncompressed_size = header.uncompressed_size;
      // Decompress and count now: without a summary this is the only way to know the channels and
      // statistics; a damaged chunk is recorded and its source fails when read.
      const std::span<const uint8_t> records = DecodeChunkRecord(pos, record, &decompressed);
      std::set<uint16_t> seen;
      uint64_t n = 0;
      int64_t lo = 0;
      int64_t hi = 0;
      std::vector<std::pair<uint16_t, int64_t>> found;
      DecodeRecords(records, [&](uint64_t, uint16_t channel, uint32_t, int64_t log_ns, int64_t,
                                      std::span<const uint8_t>) {
        found.emplace_back(channel, log_ns);
        seen.insert(channel);
        lo = n == 0 ? log_ns : std::min(lo, log_ns);
        hi = n == 0 ? log_ns : std::max(hi, log_ns);
        ++n;
      });
      for (const auto& [channel, log_ns] : found) count(channel, log_ns);
      if (n > 0) {
        // The chunk's own times are not CRC-protected; the messages' are.
        s.start_ns = info.message_start_ns = lo;
        s.end_ns = info.message_end_ns = hi;
      }
      s.channels.assign(seen.begin(), seen.end());
    } catch (const DecodeError& e) {
      s.damage = "chunk: " + e.what;
    } catch (const RecordDamage& e) {
      s.damage = e.what;
    }
    if (!s.damage.empty()) NoteDamage(pos, s.damage);
    chunks.push_back(std::move(info));
    sources.push_back(std::move(s));
  }
};

McapReader::McapReader(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
McapReader::McapReader(McapReader&&) noexcept = default;
McapReader& McapReader::operator=(McapReader&&) noexcept = default;
McapReader::~McapReader() = default;

McapReader McapReader::Open(const std::filesystem::path& path) {
  auto impl = std::make_unique<Impl>();
  impl->path = path;
  impl->fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (impl->fd < 0) throw NotFoundError("cannot open " + path.string() + ": " + std::strerror(errno));
  struct stat st {};
  if (::fstat(impl->fd, &st) != 0) {
    throw NotFoundError("cannot stat " + path.string() + ": " + std::strerror(errno));
  }
  if (!S_ISREG(st.st_mode)) throw InputError(path.string() + ": not a regular file");
  impl->file_size = static_cast<uint64_t>(st.st_size);
  impl->ReadHeader();

  std::string why;
  bool damaged = false;
  uint64_t damage_at = 0;
  if (impl->ReadSummary(&why, &damaged, &damage_at)) {
    impl->status.indexed = true;
  } else {
    impl->schemas.clear();
    impl->channels.clear();
    impl->chunks.clear();
    impl->sources.clear();
    impl->metadata_records.clear();
    impl->Scan();
    const std::string how = why + (damaged ? " at offset " + std::to_string(damage_at) : "") +
                            "; read by scanning the data section";
    if (damaged) {
      if (!impl->status.damaged || damage_at < impl->status.damage_offset) {
        impl->status.damage_offset = damage_at;
      }
      impl->status.damaged = true;
    }
    impl->status.message = impl->status.message.empty() ? how : how + ": " + impl->status.message;
  }
  return McapReader(std::move(impl));
}

const std::filesystem::path& McapReader::path() const { return impl_->path; }
const std::string& McapReader::profile() const { return impl_->profile; }
const std::string& McapReader::library() const { return impl_->library; }
const McapReadStatus& McapReader::status() const { return impl_->status; }
const std::map<uint16_t, McapSchema>& McapReader::schemas() const { return impl_->schemas; }
const std::map<uint16_t, McapChannel>& McapReader::channels() const { return impl_->channels; }
const std::optional<McapStatistics>& McapReader::statistics() const { return impl_->statistics; }
const std::vector<McapChunkInfo>& McapReader::chunks() const { return impl_->chunks; }

std::vector<McapMetadata> McapReader::ReadMetadata() {
  Impl& r = *impl_;
  std::vector<McapMetadata> out;
  std::vector<uint8_t> bytes;
  for (const auto& [offset, length] : r.metadata_records) {
    r.ReadAt(offset, length, &bytes);
    try {
      Decoder d(bytes);
      const uint8_t op = d.U8("opcode");
      const uint64_t len = d.U64("record length");
      if (op != mcap::kMetadata) d.Fail("expected a Metadata record (0x0c), found opcode " + Hex(op));
      Decoder body(d.Take(len, "metadata body"));
      McapMetadata m;
      m.name = body.String("metadata name");
      m.entries = body.StringMap("metadata entries");
      out.push_back(std::move(m));
    } catch (const DecodeError& e) {
      r.Fail(offset, "bad Metadata record: " + e.what);
    }
  }
  return out;
}

McapReadResult McapReader::ReadMessages(
    const McapReadOptions& options, const std::function<bool(const McapMessageView&)>& on_message) {
  std::string why;
  if (!options.Check(&why)) throw InputError("McapReadOptions for " + impl_->path.string() + ": " + why);
  Impl& r = *impl_;
  const std::set<std::string, std::less<>> topics(options.topics.begin(), options.topics.end());
  std::unordered_map<uint16_t, bool> wanted_cache;
  auto wanted = [&](uint16_t channel) {
    if (topics.empty()) return true;
    auto it = wanted_cache.find(channel);
    if (it != wanted_cache.end()) return it->second;
    const auto c = r.channels.find(channel);
    const bool yes = c != r.channels.end() && topics.contains(c->second.topic);
    // Cache only known channels: an unknown one may still be defined by a later chunk.
    if (c != r.channels.end()) wanted_cache[channel] = yes;
    return yes;
  };
  auto may_match = [&](const Source& s) {
    if (s.end_ns < options.start_ns || s.start_ns >= options.end_ns) return false;
    if (topics.empty() || s.channels.empty()) return true;
    for (uint16_t channel : s.channels) {
      if (!r.channels.contains(channel) || wanted(channel)) return true;
    }
    return false;
  };

  std::vector<const Source*> order;
  for (const Source& s : r.sources) {
    if (may_match(s)) order.push_back(&s);
  }
  std::stable_sort(order.begin(), order.end(), [](const Source* a, const Source* b) {
    return a->start_ns != b->start_ns ? a->start_ns < b->start_ns : a->offset < b->offset;
  });

  struct Pending {
    int64_t log_ns;
    uint64_t source_offset;
    uint64_t position;
    uint16_t channel;
    uint32_t sequence;
    int64_t publish_ns;
    uint64_t data_offset;
    uint64_t data_size;
  };
  auto later = [](const Pending& a, const Pending& b) {
    if (a.log_ns != b.log_ns) return a.log_ns > b.log_ns;
    if (a.source_offset != b.source_offset) return a.source_offset > b.source_offset;
    return a.position > b.position;
  };
  std::priority_queue<Pending, std::vector<Pending>, decltype(later)> heap(later);
  struct Buffer {
    std::vector<uint8_t> raw;           // the record, when messages point into it
    std::vector<uint8_t> decompressed;  // the records of a compressed chunk
    std::span<const uint8_t> records;   // what Pending::data_offset counts from
    uint64_t remaining = 0;
  };
  std::unordered_map<uint64_t, Buffer> buffers;  // by source offset

  McapReadResult result;
  std::optional<InputError> deferred;
  std::vector<Pending> staged;
  auto load = [&](const Source& s) {
    Buffer buffer;
    staged.clear();
    try {
      // An uncompressed chunk's messages are read in place; a compressed one's record is only
      // needed until it is decompressed.
      std::vector<uint8_t>& raw = s.chunk && !s.compression.empty() ? r.record : buffer.raw;
      if (s.chunk) {
        buffer.records = r.LoadChunk(s, &raw, &buffer.decompressed);
        if (&raw == &r.record && buffer.records.data() != buffer.decompressed.data()) {
          // The index said compressed but the chunk is not: keep a copy that outlives `record`.
          buffer.decompressed.assign(buffer.records.begin(), buffer.records.end());
          buffer.records = buffer.decompressed;
        }
      } else {
        r.ReadAt(s.offset, s.length, &raw);
        buffer.records = raw;
      }
      const uint8_t* base = buffer.records.data();
      // Staged first so that a chunk damaged half-way adds nothing.
      r.DecodeRecords(buffer.records, [&](uint64_t position, uint16_t channel, uint32_t sequence,
                                          int64_t log_ns, int64_t publish_ns,
                                          std::span<const uint8_t> data) {
        if (log_ns < options.start_ns || log_ns >= options.end_ns || !wanted(channel)) return;
        staged.push_back({log_ns, s.offset, position, channel, sequence, publish_ns,
                          static_cast<uint64_t>(data.data() - base), data.size()});
      });
    } catch (const RecordDamage& e) {
      const uint64_t at = s.chunk ? s.offset : s.offset + e.offset;
      const std::string what =
          r.path.string() + ": damaged " + (s.chunk ? "chunk" : "record") + " at offset " +
          std::to_string(at) + ": " + e.what;
      if (!options.skip_damaged_chunks) {
        deferred.emplace(what);
        return;
      }
      result.skipped.push_back(what);
      return;
    }
    for (const Pending& p : staged) heap.push(p);
    const uint64_t n = staged.size();
    if (n > 0) {
      buffer.remaining = n;
      buffers.emplace(s.offset, std::move(buffer));
    }
  };

  size_t next = 0;
  while (true) {
    while (!deferred && next < order.size() &&
           (heap.empty() || order[next]->start_ns <= heap.top().log_ns)) {
      load(*order[next++]);
    }
    if (heap.empty()) break;
    const Pending p = heap.top();
    heap.pop();
    auto it = buffers.find(p.source_offset);
    const McapChannel& channel = r.channels.at(p.channel);
    const auto schema = r.schemas.find(channel.schema_id);
    McapMessageView view;
    view.channel = &channel;
    view.schema = schema == r.schemas.end() ? nullptr : &schema->second;
    view.sequence = p.sequence;
    view.log_time_ns = p.log_ns;
    view.publish_time_ns = p.publish_ns;
    view.data = it->second.records.subspan(p.data_offset, p.data_size);
    ++result.delivered;
    const bool go_on = on_message(view);
    if (--it->second.remaining == 0) buffers.erase(it);
    if (!go_on) {
      result.stopped = true;
      return result;
    }
  }
  if (deferred) throw *deferred;
  return result;
}

std::vector<McapMessage> McapReader::ReadAll(const McapReadOptions& options) {
  std::vector<McapMessage> out;
  ReadMessages(options, [&out](const McapMessageView& m) {
    out.push_back({m.channel->id, m.sequence, m.log_time_ns, m.publish_time_ns,
                   std::vector<uint8_t>(m.data.begin(), m.data.end())});
    return true;
  });
  return out;
}

}  // namespace perennial::io
