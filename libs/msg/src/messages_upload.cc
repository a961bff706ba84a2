#include "perennial/msg/messages_upload.h"

#include <algorithm>
#include <array>
#include <string>

#include "codec.h"

namespace perennial::msg {
namespace {

void Put(CdrWriter& w, const SortieChunk& m) {
  Put(w, m.header);
  w.WriteString(m.upload_id);
  w.WriteString(m.vehicle_id);
  w.WriteString(m.sortie_name);
  Put(w, m.chunk);
}
void Get(CdrReader& r, SortieChunk* m) {
  Get(r, &m->header);
  m->upload_id = r.ReadString("SortieChunk.upload_id");
  m->vehicle_id = r.ReadString("SortieChunk.vehicle_id");
  m->sortie_name = r.ReadString("SortieChunk.sortie_name");
  Get(r, &m->chunk, "SortieChunk.chunk");
}

void Put(CdrWriter& w, const UploadStatus& m) {
  Put(w, m.header);
  w.WriteString(m.upload_id);
  w.WriteString(m.vehicle_id);
  PutEnum(w, m.state);
  w.Write<std::uint32_t>(m.chunk_count);
  w.Write<std::uint32_t>(m.chunks_received);
  w.WriteSequence(m.missing);
  w.WriteString(m.error);
  w.WriteString(m.result_json);
}
void Get(CdrReader& r, UploadStatus* m) {
  Get(r, &m->header);
  m->upload_id = r.ReadString("UploadStatus.upload_id");
  m->vehicle_id = r.ReadString("UploadStatus.vehicle_id");
  m->state = GetEnum<UploadState>(r, "UploadStatus.state");
  m->chunk_count = r.Read<std::uint32_t>("UploadStatus.chunk_count");
  m->chunks_received = r.Read<std::uint32_t>("UploadStatus.chunks_received");
  m->missing = r.ReadSequence<std::uint32_t>("UploadStatus.missing");
  m->error = r.ReadString("UploadStatus.error");
  m->result_json = r.ReadString("UploadStatus.result_json");
}

constexpr std::array<std::string_view, 4> kStateNames = {"receiving", "ingesting", "committed",
                                                         "failed"};

}  // namespace

std::string_view UploadStateName(UploadState state) {
  return EnumName(state, kStateNames, "UploadState");
}

void Validate(const SortieChunk& m) {
  constexpr std::string_view kWhere = "SortieChunk";
  RequireNotEmpty(m.upload_id, kWhere, "upload_id");
  RequireNotEmpty(m.vehicle_id, kWhere, "vehicle_id");
  RequireNotEmpty(m.sortie_name, kWhere, "sortie_name");
  Validate(m.chunk, "SortieChunk.chunk");
}

void Validate(const UploadStatus& m) {
  constexpr std::string_view kWhere = "UploadStatus";
  RequireNotEmpty(m.upload_id, kWhere, "upload_id");
  RequireNotEmpty(m.vehicle_id, kWhere, "vehicle_id");
  RequireEnum(m.state, kStateNames, kWhere, "state");
  if (m.chunks_received > m.chunk_count) {
    Reject(kWhere, "chunks_received " + std::to_string(m.chunks_received) +
                       " exceeds chunk_count " + std::to_string(m.chunk_count));
  }
  const std::size_t listed =
      std::min<std::size_t>(UploadStatus::kMaxListedMissing, m.chunk_count - m.chunks_received);
  if (m.missing.size() != listed) {
    Reject(kWhere, "missing lists " + std::to_string(m.missing.size()) + " chunks, " +
                       std::to_string(m.chunk_count - m.chunks_received) +
                       " are missing (the first " + std::to_string(listed) + " are listed)");
  }
  for (std::size_t i = 0; i < m.missing.size(); ++i) {
    if (m.missing[i] >= m.chunk_count || (i > 0 && m.missing[i] <= m.missing[i - 1])) {
      Reject(kWhere, "missing[" + std::to_string(i) + "] = " + std::to_string(m.missing[i]) +
                         " is not an increasing chunk index below " +
                         std::to_string(m.chunk_count));
    }
  }
  const bool failed = m.state == UploadState::kFailed;
  if (failed == m.error.empty()) {
    Reject(kWhere,
           failed ? std::string("failed without an error")
                  : "error '" + m.error + "' in state " + std::string(UploadStateName(m.state)));
  }
  RequireJsonObject(m.result_json, kWhere, "result_json");
  if (m.state != UploadState::kCommitted && !m.result_json.empty()) {
    Reject(kWhere, "result_json in state " + std::string(UploadStateName(m.state)));
  }
  const bool whole = m.chunk_count > 0 && m.chunks_received == m.chunk_count;
  if ((m.state == UploadState::kIngesting || m.state == UploadState::kCommitted) && !whole) {
    Reject(kWhere, "state " + std::string(UploadStateName(m.state)) + " with " +
                       std::to_string(m.chunks_received) + " of " + std::to_string(m.chunk_count) +
                       " chunks");
  }
}

PERENNIAL_MSG_DEFINE_CODEC(SortieChunk, 128 + m.upload_id.size() + m.chunk.data.size())
PERENNIAL_MSG_DEFINE_CODEC(UploadStatus, 128 + 4 * m.missing.size() + m.result_json.size())

}  // namespace perennial::msg
