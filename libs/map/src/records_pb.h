#pragma once
// Conversions between the map's records (perennial/map/types.h) and their Protobuf messages
// (proto/perennial/map/pb/map.proto), shared by the snapshot, delta and commit codecs. The
// decoding direction checks what the C++ types cannot hold (unequal columns, unknown session
// kinds, duplicate condition keys) and throws InputError "<context>: ..."; what the records mean
// together is left to CheckInvariants or the store.
#include <cstddef>
#include <initializer_list>
#include <map>
#include <string>
#include <string_view>
#include <utility>

#include "payload.h"
#include "perennial/map/pb/map.pb.h"
#include "perennial/map/types.h"

namespace perennial::map::internal {

void ToPb(const Pose& pose, pb::Pose* out);
Pose FromPb(const pb::Pose& pose);
void ToPb(const Eigen::Vector3d& v, pb::Vector3* out);
Eigen::Vector3d FromPb(const pb::Vector3& v);

void ToPb(const std::map<std::string, std::string>& conditions,
          google::protobuf::RepeatedPtrField<pb::Condition>* out);
std::map<std::string, std::string> FromPb(
    const google::protobuf::RepeatedPtrField<pb::Condition>& conditions, std::string_view context);

// pb::SessionInfo from / to the fields a Session shares with a SessionInfo (name, times,
// conditions, decision).
template <typename SessionLike>
void SessionInfoToPb(const SessionLike& session, pb::SessionInfo* out) {
  out->set_name(session.name);
  out->set_start_ns(session.start_ns);
  out->set_end_ns(session.end_ns);
  ToPb(session.conditions, out->mutable_conditions());
  out->set_decision(session.decision);
}
template <typename SessionLike>
void SessionInfoFromPb(const pb::SessionInfo& info, std::string_view context, SessionLike* out) {
  out->name = info.name();
  out->start_ns = info.start_ns();
  out->end_ns = info.end_ns();
  out->conditions = FromPb(info.conditions(), context);
  out->decision = info.decision();
}

// Throws unless every column of `what` has the same length; returns that length.
size_t RequireEqualColumns(std::string_view context, std::string_view what,
                           std::initializer_list<std::pair<const char*, int>> columns);

void ToPb(const MapData& data, pb::MapRecords* out);
MapData FromPb(const pb::MapRecords& records, std::string_view context);

}  // namespace perennial::map::internal
