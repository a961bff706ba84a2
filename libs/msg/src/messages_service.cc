#include "perennial/msg/messages_service.h"

#include <array>
#include <string>

#include "codec.h"

namespace perennial::msg {
namespace {

void Put(CdrWriter& w, const ServiceStatus& m) {
  Put(w, m.header);
  w.WriteString(m.name);
  w.WriteString(m.service);
  w.WriteString(m.host);
  w.Write<std::int32_t>(m.pid);
  PutEnum(w, m.state);
  w.Write<std::uint64_t>(m.samples_in);
  w.Write<std::uint64_t>(m.samples_out);
  w.Write<std::uint64_t>(m.samples_rejected);
  w.Write<std::uint64_t>(m.errors);
  w.WriteString(m.last_error);
  w.WriteString(m.detail_json);
}
void Get(CdrReader& r, ServiceStatus* m) {
  Get(r, &m->header);
  m->name = r.ReadString("ServiceStatus.name");
  m->service = r.ReadString("ServiceStatus.service");
  m->host = r.ReadString("ServiceStatus.host");
  m->pid = r.Read<std::int32_t>("ServiceStatus.pid");
  m->state = GetEnum<LifecycleState>(r, "ServiceStatus.state");
  m->samples_in = r.Read<std::uint64_t>("ServiceStatus.samples_in");
  m->samples_out = r.Read<std::uint64_t>("ServiceStatus.samples_out");
  m->samples_rejected = r.Read<std::uint64_t>("ServiceStatus.samples_rejected");
  m->errors = r.Read<std::uint64_t>("ServiceStatus.errors");
  m->last_error = r.ReadString("ServiceStatus.last_error");
  m->detail_json = r.ReadString("ServiceStatus.detail_json");
}

constexpr std::array<std::string_view, 4> kStateNames = {"unconfigured", "inactive", "active",
                                                         "finalized"};

}  // namespace

std::string_view LifecycleStateName(LifecycleState state) {
  return EnumName(state, kStateNames, "LifecycleState");
}

void Validate(const ServiceStatus& m) {
  constexpr std::string_view kWhere = "ServiceStatus";
  RequireNotEmpty(m.name, kWhere, "name");
  RequireNotEmpty(m.service, kWhere, "service");
  if (m.pid <= 0) Reject(kWhere, "pid " + std::to_string(m.pid) + " is not a process id");
  RequireEnum(m.state, kStateNames, kWhere, "state");
  RequireJsonObject(m.detail_json, kWhere, "detail_json");
}

PERENNIAL_MSG_DEFINE_CODEC(ServiceStatus,
                           160 + m.name.size() + m.last_error.size() + m.detail_json.size())

}  // namespace perennial::msg
