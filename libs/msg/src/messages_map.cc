#include "perennial/msg/messages_map.h"

#include <array>
#include <cmath>
#include <string>

#include "codec.h"

namespace perennial::msg {
namespace {

void Put(CdrWriter& w, const CommitRequest& m) {
  Put(w, m.header);
  w.WriteString(m.commit_id);
  w.WriteString(m.sender);
  w.WriteString(m.map_id);
  w.Write<std::uint64_t>(m.base_version);
  PutEnum(w, m.kind);
  Put(w, m.payload);
}
void Get(CdrReader& r, CommitRequest* m) {
  Get(r, &m->header);
  m->commit_id = r.ReadString("CommitRequest.commit_id");
  m->sender = r.ReadString("CommitRequest.sender");
  m->map_id = r.ReadString("CommitRequest.map_id");
  m->base_version = r.Read<std::uint64_t>("CommitRequest.base_version");
  m->kind = GetEnum<CommitKind>(r, "CommitRequest.kind");
  Get(r, &m->payload, "CommitRequest.payload");
}

void Put(CdrWriter& w, const CommitResult& m) {
  Put(w, m.header);
  w.WriteString(m.commit_id);
  w.Write<bool>(m.accepted);
  w.Write<bool>(m.stale);
  w.Write<std::uint64_t>(m.map_version);
  w.WriteString(m.reason);
}
void Get(CdrReader& r, CommitResult* m) {
  Get(r, &m->header);
  m->commit_id = r.ReadString("CommitResult.commit_id");
  m->accepted = r.Read<bool>("CommitResult.accepted");
  m->stale = r.Read<bool>("CommitResult.stale");
  m->map_version = r.Read<std::uint64_t>("CommitResult.map_version");
  m->reason = r.ReadString("CommitResult.reason");
}

void Put(CdrWriter& w, const MapRequest& m) {
  Put(w, m.header);
  w.WriteString(m.requester);
  w.WriteString(m.map_id);
  w.Write<std::uint64_t>(m.have_version);
}
void Get(CdrReader& r, MapRequest* m) {
  Get(r, &m->header);
  m->requester = r.ReadString("MapRequest.requester");
  m->map_id = r.ReadString("MapRequest.map_id");
  m->have_version = r.Read<std::uint64_t>("MapRequest.have_version");
}

void Put(CdrWriter& w, const MapChunk& m) {
  Put(w, m.header);
  w.WriteString(m.requester);
  w.WriteString(m.map_id);
  w.Write<std::uint64_t>(m.version);
  w.Write<std::uint64_t>(m.base_version);
  w.Write<bool>(m.delta);
  Put(w, m.data);
}
void Get(CdrReader& r, MapChunk* m) {
  Get(r, &m->header);
  m->requester = r.ReadString("MapChunk.requester");
  m->map_id = r.ReadString("MapChunk.map_id");
  m->version = r.Read<std::uint64_t>("MapChunk.version");
  m->base_version = r.Read<std::uint64_t>("MapChunk.base_version");
  m->delta = r.Read<bool>("MapChunk.delta");
  Get(r, &m->data, "MapChunk.data");
}

void Put(CdrWriter& w, const SummarizeRequest& m) {
  Put(w, m.header);
  w.WriteString(m.request_id);
  w.WriteString(m.map_id);
  w.Write<std::uint64_t>(m.map_version);
  w.Write<std::uint64_t>(m.budget);
  PutEnum(w, m.solver);
  w.Write<double>(m.time_limit_s);
}
void Get(CdrReader& r, SummarizeRequest* m) {
  Get(r, &m->header);
  m->request_id = r.ReadString("SummarizeRequest.request_id");
  m->map_id = r.ReadString("SummarizeRequest.map_id");
  m->map_version = r.Read<std::uint64_t>("SummarizeRequest.map_version");
  m->budget = r.Read<std::uint64_t>("SummarizeRequest.budget");
  m->solver = GetEnum<SummarizationSolver>(r, "SummarizeRequest.solver");
  m->time_limit_s = r.Read<double>("SummarizeRequest.time_limit_s");
}

void Put(CdrWriter& w, const SummarizeResult& m) {
  Put(w, m.header);
  w.WriteString(m.request_id);
  w.Write<bool>(m.ok);
  w.Write<std::uint64_t>(m.map_version);
  w.WriteString(m.result_json);
  w.WriteString(m.error);
}
void Get(CdrReader& r, SummarizeResult* m) {
  Get(r, &m->header);
  m->request_id = r.ReadString("SummarizeResult.request_id");
  m->ok = r.Read<bool>("SummarizeResult.ok");
  m->map_version = r.Read<std::uint64_t>("SummarizeResult.map_version");
  m->result_json = r.ReadString("SummarizeResult.result_json");
  m->error = r.ReadString("SummarizeResult.error");
}

std::size_t StringBytes(const std::string& a, const std::string& b) {
  return 128 + a.size() + b.size();
}

constexpr std::array<std::string_view, 3> kCommitKindNames = {"observation-session", "rich-session",
                                                              "removal"};
constexpr std::array<std::string_view, 2> kSolverNames = {"cbc", "ipopt"};

}  // namespace

std::string_view CommitKindName(CommitKind kind) {
  return EnumName(kind, kCommitKindNames, "CommitKind");
}

std::string_view SummarizationSolverName(SummarizationSolver solver) {
  return EnumName(solver, kSolverNames, "SummarizationSolver");
}

SummarizationSolver ParseSummarizationSolver(std::string_view name) {
  return ParseEnum<SummarizationSolver>(name, kSolverNames, "summarization solver");
}

void Validate(const CommitRequest& m) {
  constexpr std::string_view kWhere = "CommitRequest";
  RequireNotEmpty(m.commit_id, kWhere, "commit_id");
  RequireNotEmpty(m.sender, kWhere, "sender");
  RequireNotEmpty(m.map_id, kWhere, "map_id");
  RequireEnum(m.kind, kCommitKindNames, kWhere, "kind");
  Validate(m.payload, "CommitRequest.payload");
}

void Validate(const CommitResult& m) {
  constexpr std::string_view kWhere = "CommitResult";
  RequireNotEmpty(m.commit_id, kWhere, "commit_id");
  if (m.accepted && m.stale) Reject(kWhere, "accepted and stale at once");
  if (m.accepted && !m.reason.empty()) {
    Reject(kWhere, "accepted with a reason ('" + m.reason + "')");
  }
  if (!m.accepted && m.reason.empty()) Reject(kWhere, "refused without a reason");
}

void Validate(const MapRequest& m) {
  RequireNotEmpty(m.requester, "MapRequest", "requester");
  RequireNotEmpty(m.map_id, "MapRequest", "map_id");
}

void Validate(const MapChunk& m) {
  constexpr std::string_view kWhere = "MapChunk";
  RequireNotEmpty(m.requester, kWhere, "requester");
  RequireNotEmpty(m.map_id, kWhere, "map_id");
  if (m.delta && !(m.base_version > 0 && m.base_version < m.version)) {
    Reject(kWhere, "a delta from base_version " + std::to_string(m.base_version) + " to version " +
                       std::to_string(m.version) + " (needs 0 < base_version < version)");
  }
  if (!m.delta && m.base_version != 0) {
    Reject(kWhere, "a snapshot with base_version " + std::to_string(m.base_version) +
                       " (a snapshot has base_version 0)");
  }
  Validate(m.data, "MapChunk.data");
}

void Validate(const SummarizeRequest& m) {
  constexpr std::string_view kWhere = "SummarizeRequest";
  RequireNotEmpty(m.request_id, kWhere, "request_id");
  RequireNotEmpty(m.map_id, kWhere, "map_id");
  if (m.budget == 0) Reject(kWhere, "budget is 0");
  RequireEnum(m.solver, kSolverNames, kWhere, "solver");
  if (!std::isfinite(m.time_limit_s) || m.time_limit_s <= 0.0) {
    Reject(kWhere, "time_limit_s " + std::to_string(m.time_limit_s) + " is not a positive time");
  }
}

void Validate(const SummarizeResult& m) {
  constexpr std::string_view kWhere = "SummarizeResult";
  RequireNotEmpty(m.request_id, kWhere, "request_id");
  if (m.ok != m.error.empty()) {
    Reject(kWhere,
           m.ok ? "ok with an error ('" + m.error + "')" : std::string("failed without an error"));
  }
  RequireJsonObject(m.result_json, kWhere, "result_json");
  if (!m.ok && !m.result_json.empty()) Reject(kWhere, "failed with a result_json");
}

PERENNIAL_MSG_DEFINE_CODEC(CommitRequest, 128 + m.commit_id.size() + m.payload.data.size())
PERENNIAL_MSG_DEFINE_CODEC(CommitResult, StringBytes(m.commit_id, m.reason))
PERENNIAL_MSG_DEFINE_CODEC(MapRequest, StringBytes(m.requester, m.map_id))
PERENNIAL_MSG_DEFINE_CODEC(MapChunk, 128 + m.requester.size() + m.data.data.size())
PERENNIAL_MSG_DEFINE_CODEC(SummarizeRequest, StringBytes(m.request_id, m.map_id))
PERENNIAL_MSG_DEFINE_CODEC(SummarizeResult, StringBytes(m.result_json, m.error))

}  // namespace perennial::msg
