#pragma once
// Domain mirrors of idl/perennial/msg/upload.idl: a sortie uploaded in chunks and the ingest's
// status of it, with the Validate/Encode/Decode contract of messages.h. The IDL file documents
// every field; what is checked is stated here.
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "perennial/msg/chunking.h"
#include "perennial/msg/messages.h"

namespace perennial::msg {

// Values match the IDL enum (they are on the wire).
enum class UploadState : std::uint32_t {
  kReceiving = 0,
  kIngesting = 1,
  kCommitted = 2,
  kFailed = 3
};

// "receiving", "ingesting", "committed", "failed".
std::string_view UploadStateName(UploadState state);

// Valid when upload_id, vehicle_id and sortie_name are not empty and chunk is a valid Chunk.
struct SortieChunk {
  Header header;
  std::string upload_id;
  std::string vehicle_id;
  std::string sortie_name;
  Chunk chunk;
  friend bool operator==(const SortieChunk&, const SortieChunk&) = default;
};

// Valid when upload_id and vehicle_id are not empty, state is an UploadState, chunks_received <=
// chunk_count, `missing` lists the first min(kMaxListedMissing, chunk_count - chunks_received)
// missing indices, increasing and < chunk_count, error is set exactly when failed, result_json
// only when committed (and is a JSON object), and an ingesting or committed upload has every
// chunk.
struct UploadStatus {
  static constexpr std::size_t kMaxListedMissing = 256;
  Header header;
  std::string upload_id;
  std::string vehicle_id;
  UploadState state = UploadState::kReceiving;
  std::uint32_t chunk_count = 0;
  std::uint32_t chunks_received = 0;
  std::vector<std::uint32_t> missing;
  std::string error;
  std::string result_json;
  friend bool operator==(const UploadStatus&, const UploadStatus&) = default;
};

PERENNIAL_MSG_MESSAGE(SortieChunk, "perennial/msg/upload.idl");
PERENNIAL_MSG_MESSAGE(UploadStatus, "perennial/msg/upload.idl");

// Throw InputError("<Type>: <field> ...") when the message breaks its contract above.
void Validate(const SortieChunk& message);
void Validate(const UploadStatus& message);

std::vector<std::uint8_t> Encode(const SortieChunk& message);
std::vector<std::uint8_t> Encode(const UploadStatus& message);

}  // namespace perennial::msg
