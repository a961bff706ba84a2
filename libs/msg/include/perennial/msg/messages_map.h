#pragma once
// Domain mirrors of the mesh traffic of idl/perennial/msg/map.idl: commits to the map store, map
// snapshots and deltas for replicas, and summarization requests, with the Validate/Encode/Decode
// contract of messages.h. (MapVersion, the latched state, is in messages.h with the recorded
// types.) The IDL file documents every field; what is checked is stated here.
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "perennial/msg/chunking.h"
#include "perennial/msg/messages.h"

namespace perennial::msg {

// Values match the IDL enums (they are on the wire).
enum class CommitKind : std::uint32_t { kObservationSession = 0, kRichSession = 1, kRemoval = 2 };
enum class SummarizationSolver : std::uint32_t { kCbc = 0, kIpopt = 1 };

// "observation-session", "rich-session", "removal".
std::string_view CommitKindName(CommitKind kind);
// "cbc", "ipopt" (the names of `perennial summarize --solver`), and back; the parser throws
// InputError naming the accepted names.
std::string_view SummarizationSolverName(SummarizationSolver solver);
SummarizationSolver ParseSummarizationSolver(std::string_view name);

// Valid when commit_id, sender and map_id are not empty, kind is a CommitKind and payload a
// valid Chunk.
struct CommitRequest {
  Header header;
  std::string commit_id;
  std::string sender;
  std::string map_id;
  std::uint64_t base_version = 0;
  CommitKind kind = CommitKind::kObservationSession;
  Chunk payload;
  friend bool operator==(const CommitRequest&, const CommitRequest&) = default;
};

// Valid when commit_id is not empty, an accepted commit is neither stale nor has a reason, and
// a refused one has a reason.
struct CommitResult {
  Header header;
  std::string commit_id;
  bool accepted = false;
  bool stale = false;
  std::uint64_t map_version = 0;
  std::string reason;
  friend bool operator==(const CommitResult&, const CommitResult&) = default;
};

// Valid when requester and map_id are not empty.
struct MapRequest {
  Header header;
  std::string requester;
  std::string map_id;
  std::uint64_t have_version = 0;
  friend bool operator==(const MapRequest&, const MapRequest&) = default;
};

// Valid when requester and map_id are not empty, a snapshot has base_version 0 and a delta
// 0 < base_version < version, and data is a valid Chunk.
struct MapChunk {
  Header header;
  std::string requester;
  std::string map_id;
  std::uint64_t version = 0;
  std::uint64_t base_version = 0;
  bool delta = false;
  Chunk data;
  friend bool operator==(const MapChunk&, const MapChunk&) = default;
};

// Valid when request_id and map_id are not empty, budget > 0, solver is a SummarizationSolver
// and time_limit_s is finite and > 0.
struct SummarizeRequest {
  Header header;
  std::string request_id;
  std::string map_id;
  std::uint64_t map_version = 0;
  std::uint64_t budget = 0;
  SummarizationSolver solver = SummarizationSolver::kCbc;
  double time_limit_s = 0.0;
  friend bool operator==(const SummarizeRequest&, const SummarizeRequest&) = default;
};

// Valid when request_id is not empty, error is empty exactly when ok, result_json is empty or a
// JSON object, and only an ok result has one.
struct SummarizeResult {
  Header header;
  std::string request_id;
  bool ok = false;
  std::uint64_t map_version = 0;
  std::string result_json;
  std::string error;
  friend bool operator==(const SummarizeResult&, const SummarizeResult&) = default;
};

PERENNIAL_MSG_MESSAGE(CommitRequest, "perennial/msg/map.idl");
PERENNIAL_MSG_MESSAGE(CommitResult, "perennial/msg/map.idl");
PERENNIAL_MSG_MESSAGE(MapRequest, "perennial/msg/map.idl");
PERENNIAL_MSG_MESSAGE(MapChunk, "perennial/msg/map.idl");
PERENNIAL_MSG_MESSAGE(SummarizeRequest, "perennial/msg/map.idl");
PERENNIAL_MSG_MESSAGE(SummarizeResult, "perennial/msg/map.idl");

// Throw InputError("<Type>: <field> ...") when the message breaks its contract above.
void Validate(const CommitRequest& message);
void Validate(const CommitResult& message);
void Validate(const MapRequest& message);
void Validate(const MapChunk& message);
void Validate(const SummarizeRequest& message);
void Validate(const SummarizeResult& message);

std::vector<std::uint8_t> Encode(const CommitRequest& message);
std::vector<std::uint8_t> Encode(const CommitResult& message);
std::vector<std::uint8_t> Encode(const MapRequest& message);
std::vector<std::uint8_t> Encode(const MapChunk& message);
std::vector<std::uint8_t> Encode(const SummarizeRequest& message);
std::vector<std::uint8_t> Encode(const SummarizeResult& message);

}  // namespace perennial::msg
