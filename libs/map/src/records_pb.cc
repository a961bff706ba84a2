#include "records_pb.h"

namespace perennial::map::internal {

void ToPb(const Pose& pose, pb::Pose* out) {
  out->set_qw(pose.rotation.w());
  out->set_qx(pose.rotation.x());
  out->set_qy(pose.rotation.y());
  out->set_qz(pose.rotation.z());
  out->set_tx(pose.translation.x());
  out->set_ty(pose.translation.y());
  out->set_tz(pose.translation.z());
}

Pose FromPb(const pb::Pose& pose) {
  return Pose(Eigen::Quaterniond(pose.qw(), pose.qx(), pose.qy(), pose.qz()),
              Eigen::Vector3d(pose.tx(), pose.ty(), pose.tz()));
}

void ToPb(const Eigen::Vector3d& v, pb::Vector3* out) {
  out->set_x(v.x());
  out->set_y(v.y());
  out->set_z(v.z());
}

Eigen::Vector3d FromPb(const pb::Vector3& v) { return {v.x(), v.y(), v.z()}; }

void ToPb(const std::map<std::string, std::string>& conditions,
          google::protobuf::RepeatedPtrField<pb::Condition>* out) {
  out->Reserve(static_cast<int>(conditions.size()));
  for (const auto& [key, value] : conditions) {
    pb::Condition* c = out->Add();
    c->set_key(key);
    c->set_value(value);
  }
}

std::map<std::string, std::string> FromPb(
    const google::protobuf::RepeatedPtrField<pb::Condition>& conditions, std::string_view context) {
  std::map<std::string, std::string> out;
  for (const pb::Condition& c : conditions) {
    if (!out.emplace(c.key(), c.value()).second) {
      FailPayload(context, "condition '" + c.key() + "' is given twice");
    }
  }
  return out;
}

size_t RequireEqualColumns(std::string_view context, std::string_view what,
                           std::initializer_list<std::pair<const char*, int>> columns) {
  const int n = columns.begin()->second;
  bool equal = true;
  for (const auto& [name, size] : columns) equal = equal && size == n;
  if (!equal) {
    std::string sizes;
    for (const auto& [name, size] : columns) {
      sizes += (sizes.empty() ? "" : ", ") + std::string(name) + " " + std::to_string(size);
    }
    FailPayload(context, std::string(what) + ": columns of unequal length (" + sizes + ")");
  }
  return static_cast<size_t>(n);
}

void ToPb(const MapData& data, pb::MapRecords* out) {
  out->mutable_sessions()->Reserve(static_cast<int>(data.sessions.size()));
  for (const Session& s : data.sessions) {
    pb::Session* p = out->add_sessions();
    p->set_id(s.id.value());
    p->set_kind(s.kind == SessionKind::kRich ? pb::SESSION_KIND_RICH
                                             : pb::SESSION_KIND_OBSERVATION);
    SessionInfoToPb(s, p->mutable_info());
  }
  out->mutable_vertices()->Reserve(static_cast<int>(data.vertices.size()));
  for (const Vertex& v : data.vertices) {
    pb::Vertex* p = out->add_vertices();
    p->set_id(v.id.value());
    p->set_session(v.session.value());
    p->set_stamp_ns(v.stamp_ns);
    ToPb(v.map_from_body, p->mutable_map_from_body());
  }
  out->mutable_landmarks()->Reserve(static_cast<int>(data.landmarks.size()));
  for (const Landmark& l : data.landmarks) {
    pb::Landmark* p = out->add_landmarks();
    p->set_id(l.id.value());
    ToPb(l.position_in_map, p->mutable_position_in_map());
    p->set_descriptor_count(l.descriptor_count);
    p->set_descriptors(l.descriptors.data(), l.descriptors.size());
    p->set_created_by(l.created_by.value());
    p->set_observation_count(l.observation_count);
  }
  pb::Observations* obs = out->mutable_observations();
  const int n = static_cast<int>(data.observations.size());
  obs->mutable_vertex()->Reserve(n);
  obs->mutable_landmark()->Reserve(n);
  obs->mutable_camera()->Reserve(n);
  obs->mutable_keypoint()->Reserve(n);
  obs->mutable_x()->Reserve(n);
  obs->mutable_y()->Reserve(n);
  for (const Observation& o : data.observations) {
    obs->add_vertex(o.vertex.value());
    obs->add_landmark(o.landmark.value());
    obs->add_camera(o.camera.value());
    obs->add_keypoint(o.keypoint);
    obs->add_x(o.x);
    obs->add_y(o.y);
  }
  pb::Marks* marks = out->mutable_marks();
  for (const ObservationMark& m : data.marks) {
    marks->add_landmark(m.landmark.value());
    marks->add_session(m.session.value());
    marks->add_count(m.count);
  }
}

MapData FromPb(const pb::MapRecords& records, std::string_view context) {
  MapData out;
  out.sessions.reserve(static_cast<size_t>(records.sessions_size()));
  for (const pb::Session& p : records.sessions()) {
    Session s;
    s.id = SessionId(p.id());
    switch (p.kind()) {
      case pb::SESSION_KIND_RICH:
        s.kind = SessionKind::kRich;
        break;
      case pb::SESSION_KIND_OBSERVATION:
        s.kind = SessionKind::kObservation;
        break;
      default:
        FailPayload(context, "session " + std::to_string(p.id()) + " has kind " +
                                 std::to_string(p.kind()) + ", neither rich nor observation");
    }
    SessionInfoFromPb(p.info(), std::string(context) + ": session " + std::to_string(p.id()), &s);
    out.sessions.push_back(std::move(s));
  }
  out.vertices.reserve(static_cast<size_t>(records.vertices_size()));
  for (const pb::Vertex& p : records.vertices()) {
    out.vertices.push_back(
        {VertexId(p.id()), SessionId(p.session()), p.stamp_ns(), FromPb(p.map_from_body())});
  }
  out.landmarks.reserve(static_cast<size_t>(records.landmarks_size()));
  for (const pb::Landmark& p : records.landmarks()) {
    Landmark l;
    l.id = LandmarkId(p.id());
    l.position_in_map = FromPb(p.position_in_map());
    l.descriptor_count = p.descriptor_count();
    l.descriptors.assign(p.descriptors().begin(), p.descriptors().end());
    l.created_by = SessionId(p.created_by());
    l.observation_count = p.observation_count();
    out.landmarks.push_back(std::move(l));
  }
  const pb::Observations& obs = records.observations();
  const size_t n = RequireEqualColumns(context, "observations",
                                       {{"vertex", obs.vertex_size()},
                                        {"landmark", obs.landmark_size()},
                                        {"camera", obs.camera_size()},
                                        {"keypoint", obs.keypoint_size()},
                                        {"x", obs.x_size()},
                                        {"y", obs.y_size()}});
  out.observations.reserve(n);
  for (size_t i = 0; i < n; ++i) {
    const int k = static_cast<int>(i);
    out.observations.push_back({VertexId(obs.vertex(k)), LandmarkId(obs.landmark(k)),
                                CameraIndex(obs.camera(k)), obs.keypoint(k), obs.x(k), obs.y(k)});
  }
  const pb::Marks& marks = records.marks();
  const size_t m = RequireEqualColumns(context, "marks",
                                       {{"landmark", marks.landmark_size()},
                                        {"session", marks.session_size()},
                                        {"count", marks.count_size()}});
  out.marks.reserve(m);
  for (size_t i = 0; i < m; ++i) {
    const int k = static_cast<int>(i);
    out.marks.push_back(
        {LandmarkId(marks.landmark(k)), SessionId(marks.session(k)), marks.count(k)});
  }
  return out;
}

}  // namespace perennial::map::internal
