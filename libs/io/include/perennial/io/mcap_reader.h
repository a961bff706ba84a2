#pragma once
// Reads MCAP files: those of McapWriter and those of other tools (rosbag2, the mcap CLI,
// Foxglove), with zstd, LZ4 (frame format) and uncompressed chunks.
//
// Access is index-based when the footer points at a summary whose CRC is valid: schemas,
// channels and statistics come from the summary, messages from the chunk indexes, in log-time
// order across chunks, reading only the chunks that overlap the requested time range and topics.
//
// The spec wants the summary to repeat every Schema and Channel record, but some writers leave
// them out: all of them, or those of some channels. Open then reads the missing ones from the data
// section (from inside the chunks, where such writers put them): those of the channels that the
// chunk indexes or the statistics count messages for and the schemas that channels refer to;
// every one in the file when the summary has no record of that kind. It says so in
// status().warnings; the file is still `indexed` and not `damaged`.
//
// When the summary is absent or unusable (a recorder that crashed, a truncated copy), Open scans
// the data section from the start instead, decompressing every chunk, and rebuilds the same
// information from what it could read. It recovers every message in records and chunks that lie
// before the damage (recovery is per chunk: a truncated or corrupt chunk is lost as a whole), and
// status() says what was damaged and at which byte offset.
//
// CRCs stored as non-zero are verified: the summary's (a mismatch makes the reader fall back to
// scanning), each chunk's (a mismatch makes that chunk an error, see
// McapReadOptions::skip_damaged_chunks) and, when scanning, the data section's.
//
// Errors are InputError naming the file and the byte offset of the bad record. The reader never
// reads outside the file or a record, whatever the lengths stored in it say.
//
// Not thread-safe; the file is read with positioned reads and held open until destruction.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "perennial/io/mcap.h"

namespace perennial::io {

// What Open found. `damaged` false and `message` empty for an intact file.
struct McapReadStatus {
  bool indexed = false;        // summary present, CRC-valid and used for access
  bool damaged = false;        // part of the file could not be read
  uint64_t damage_offset = 0;  // byte offset of the first damaged record (when damaged)
  // Human-readable account: why the summary was not used, what was damaged and where.
  std::string message;
  // What Open had to work around in a readable file, one sentence each: the Schema and Channel
  // records the summary lacks and where they were read from instead, or that no record in the file
  // defines one the index refers to. Empty for a file that follows the spec.
  std::vector<std::string> warnings;
};

// A chunk of the file, from its chunk index (or from the scan when there is no summary).
struct McapChunkInfo {
  uint64_t offset = 0;  // of the Chunk record in the file
  uint64_t length = 0;  // of the whole record (opcode, length and body)
  int64_t message_start_ns = 0;
  int64_t message_end_ns = 0;
  std::string compression;  // "", "lz4", "zstd"
  uint64_t compressed_size = 0;
  uint64_t uncompressed_size = 0;
};

struct McapReadOptions {
  std::vector<std::string> topics;  // empty: every topic
  int64_t start_ns = 0;             // messages with start_ns <= log_time < end_ns
  int64_t end_ns = std::numeric_limits<int64_t>::max();
  // false: a damaged chunk (CRC mismatch, undecodable data, malformed records) throws InputError
  // once the messages before it have been delivered. true: it is skipped and described in
  // McapReadResult::skipped.
  bool skip_damaged_chunks = false;

  bool Check(std::string* why) const;
};

// One message. `channel`, `schema` (nullptr when the channel has none) and `data` are valid only
// during the callback that receives the view.
struct McapMessageView {
  const McapChannel* channel = nullptr;
  const McapSchema* schema = nullptr;
  uint32_t sequence = 0;
  int64_t log_time_ns = 0;
  int64_t publish_time_ns = 0;
  std::span<const uint8_t> data;
};

// An owned copy of a message, for callers that keep messages beyond the callback.
struct McapMessage {
  uint16_t channel_id = 0;
  uint32_t sequence = 0;
  int64_t log_time_ns = 0;
  int64_t publish_time_ns = 0;
  std::vector<uint8_t> data;

  bool operator==(const McapMessage&) const = default;
};

struct McapReadResult {
  uint64_t delivered = 0;
  bool stopped = false;               // the callback returned false
  std::vector<std::string> skipped;   // damaged chunks skipped (skip_damaged_chunks)
};

class McapReader {
 public:
  // Opens and indexes `path` (see the file comment). Throws NotFoundError when it cannot be
  // opened, InputError when it is not an MCAP file (bad magic) or its Header is unreadable.
  // Damage past the Header is reported by status(), not thrown.
  static McapReader Open(const std::filesystem::path& path);

  McapReader(McapReader&&) noexcept;
  McapReader& operator=(McapReader&&) noexcept;
  McapReader(const McapReader&) = delete;
  McapReader& operator=(const McapReader&) = delete;
  ~McapReader();

  const std::filesystem::path& path() const;
  const std::string& profile() const;
  const std::string& library() const;
  const McapReadStatus& status() const;

  // Ids to records. Complete after Open, including the records a summary lacks (see the file
  // comment and status().warnings). Only a channel that a partial summary leaves out and that
  // neither the chunk indexes nor the statistics mention is unknown to Open; if a chunk defines it,
  // it is added while reading.
  const std::map<uint16_t, McapSchema>& schemas() const;
  const std::map<uint16_t, McapChannel>& channels() const;
  // From the summary's Statistics record; reconstructed when scanning. nullopt for an indexed
  // file whose summary has no Statistics record.
  const std::optional<McapStatistics>& statistics() const;
  const std::vector<McapChunkInfo>& chunks() const;

  // The file's Metadata records, in file order (read on each call). Throws InputError for a
  // damaged one.
  std::vector<McapMetadata> ReadMetadata();

  // Calls `on_message` for each selected message in log-time order (ties in file order); stops
  // early when it returns false. Throws InputError for a damaged chunk unless
  // options.skip_damaged_chunks; for bad options.
  McapReadResult ReadMessages(const McapReadOptions& options,
                              const std::function<bool(const McapMessageView&)>& on_message);
  // Convenience: every selected message, copied.
  std::vector<McapMessage> ReadAll(const McapReadOptions& options = {});

 private:
  struct Impl;
  explicit McapReader(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace perennial::io
