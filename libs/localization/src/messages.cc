#include "perennial/localization/messages.h"

#include "perennial/common/error.h"
#include "perennial/localization/selection.h"
#include "perennial/msg/packed_ids.h"

namespace perennial::localization {
namespace {

msg::Pose ToPose(const geometry::Rigid3d& pose) {
  msg::Pose p;
  p.position = pose.translation;
  p.orientation = pose.rotation;
  return p;
}

geometry::Rigid3d FromPose(const msg::Pose& pose) { return geometry::Rigid3d(pose.orientation, pose.position); }

msg::RequestPurpose ToPurpose(RequestPurpose purpose) {
  return purpose == RequestPurpose::kTrack ? msg::RequestPurpose::kTrack : msg::RequestPurpose::kRelocalize;
}

RequestPurpose FromPurpose(msg::RequestPurpose purpose) {
  return purpose == msg::RequestPurpose::kTrack ? RequestPurpose::kTrack : RequestPurpose::kRelocalize;
}

std::vector<int64_t> ToIds(const std::vector<map::LandmarkId>& ids) {
  std::vector<int64_t> out;
  out.reserve(ids.size());
  for (const map::LandmarkId id : ids) out.push_back(id.value());
  return out;
}

std::vector<map::LandmarkId> FromIds(const std::vector<int64_t>& ids) {
  std::vector<map::LandmarkId> out;
  out.reserve(ids.size());
  for (const int64_t id : ids) out.emplace_back(id);
  return out;
}

std::vector<uint8_t> Pack(const std::vector<map::LandmarkId>& ids) { return msg::PackIds(ToIds(ids)); }

std::vector<map::LandmarkId> Unpack(const std::vector<uint8_t>& packed, std::string_view where) {
  return FromIds(msg::UnpackIds(packed, where));
}

msg::LandmarkRecords ToRecords(const LandmarkSet& set) {
  msg::LandmarkRecords m;
  m.descriptor_bytes = set.descriptor_bytes;
  m.ids = Pack(set.ids);
  m.positions.reserve(3 * set.size());
  for (const Eigen::Vector3d& p : set.positions) {
    const Eigen::Vector3f f = p.cast<float>();
    if (f.cast<double>() != p) throw InputError("a landmark record's position is not exact in float32");
    m.positions.insert(m.positions.end(), {f.x(), f.y(), f.z()});
  }
  m.descriptors = set.descriptors;
  return m;
}

LandmarkSet FromRecords(const msg::LandmarkRecords& m) {
  LandmarkSet set;
  set.descriptor_bytes = m.descriptor_bytes;
  set.ids = Unpack(m.ids, "LandmarkSelection.records.ids");
  set.positions.reserve(set.ids.size());
  for (size_t i = 0; i < set.ids.size(); ++i) {
    set.positions.emplace_back(m.positions[3 * i], m.positions[3 * i + 1], m.positions[3 * i + 2]);
  }
  set.descriptors = m.descriptors;
  set.Check("landmark records");
  return set;
}

}  // namespace

msg::LandmarkSet ToMessage(const LandmarkSet& set) {
  msg::LandmarkSet m;
  m.descriptor_bytes = set.descriptor_bytes;
  m.ids = ToIds(set.ids);
  m.positions.reserve(3 * set.size());
  for (const Eigen::Vector3d& p : set.positions) m.positions.insert(m.positions.end(), {p.x(), p.y(), p.z()});
  m.descriptors = set.descriptors;
  return m;
}

LandmarkSet FromMessage(const msg::LandmarkSet& m) {
  msg::Validate(m);
  LandmarkSet set;
  set.descriptor_bytes = m.descriptor_bytes;
  set.ids = FromIds(m.ids);
  set.positions.reserve(m.size());
  for (size_t i = 0; i < m.size(); ++i) set.positions.push_back(m.position(i));
  set.descriptors = m.descriptors;
  set.Check("landmark set");
  return set;
}

msg::LocalizationRequest ToMessage(const SelectionRequest& request, const std::string& vehicle_id) {
  msg::LocalizationRequest m;
  m.header.stamp_ns = request.stamp_ns;
  m.header.frame_id = "map";
  m.vehicle_id = vehicle_id;
  m.frame_index = request.frame_index;
  m.request_id = request.request_id;
  m.purpose = ToPurpose(request.purpose);
  m.has_prior = request.prior_map_from_body.has_value();
  if (m.has_prior) m.prior_map_from_body = ToPose(*request.prior_map_from_body);
  m.with_reference = request.with_reference;
  m.sortie_start = request.sortie_start;
  m.feedback_request_id = request.feedback_request_id;
  m.feedback_map_version = static_cast<uint64_t>(request.feedback_map_version);
  m.observed_landmarks = ToIds(request.observed);
  m.cache_request_id = request.cache_request_id;
  m.downlink_budget = request.downlink_budget;
  return m;
}

SelectionRequest FromMessage(const msg::LocalizationRequest& m) {
  msg::Validate(m);
  SelectionRequest request;
  request.stamp_ns = m.header.stamp_ns;
  request.frame_index = m.frame_index;
  request.request_id = m.request_id;
  request.purpose = FromPurpose(m.purpose);
  if (m.has_prior) request.prior_map_from_body = FromPose(m.prior_map_from_body);
  request.with_reference = m.with_reference;
  request.sortie_start = m.sortie_start;
  request.feedback_request_id = m.feedback_request_id;
  request.feedback_map_version = static_cast<map::MapVersion>(m.feedback_map_version);
  request.observed = FromIds(m.observed_landmarks);
  request.cache_request_id = m.cache_request_id;
  request.downlink_budget = m.downlink_budget;
  return request;
}

msg::LandmarkSelection ToMessage(const Selection& selection, const std::string& vehicle_id, int64_t stamp_ns) {
  msg::LandmarkSelection m;
  m.header.stamp_ns = stamp_ns;
  m.header.frame_id = "map";
  m.vehicle_id = vehicle_id;
  m.request_id = selection.request_id;
  m.map_version = static_cast<uint64_t>(selection.map_version);
  m.purpose = ToPurpose(selection.purpose);
  m.candidate_count = static_cast<uint32_t>(selection.candidates);
  m.exploration_count = static_cast<uint32_t>(selection.exploration);
  const CacheUpdate& u = selection.update;
  m.base_request_id = u.base_request_id;
  m.selected_count = static_cast<uint32_t>(u.selected);
  m.evicted = Pack(u.evicted);
  m.records = ToRecords(u.records);
  m.removed = Pack(u.removed);
  m.added = Pack(u.added);
  m.deferred_count = static_cast<uint32_t>(u.deferred);
  m.reference = ToMessage(selection.reference);
  m.status = selection.status;
  return m;
}

Selection FromMessage(const msg::LandmarkSelection& m) {
  msg::Validate(m);
  Selection selection;
  selection.request_id = m.request_id;
  selection.map_version = static_cast<map::MapVersion>(m.map_version);
  selection.purpose = FromPurpose(m.purpose);
  selection.candidates = m.candidate_count;
  selection.exploration = m.exploration_count;
  CacheUpdate& u = selection.update;
  u.base_request_id = m.base_request_id;
  u.selected = m.selected_count;
  u.evicted = Unpack(m.evicted, "LandmarkSelection.evicted");
  u.records = FromRecords(m.records);
  u.removed = Unpack(m.removed, "LandmarkSelection.removed");
  u.added = Unpack(m.added, "LandmarkSelection.added");
  u.deferred = m.deferred_count;
  selection.reference = FromMessage(m.reference);
  selection.status = m.status;
  return selection;
}

msg::PoseEstimate ToMessage(const IterationResult& r, const std::string& vehicle_id) {
  msg::PoseEstimate m;
  m.header.stamp_ns = r.stamp_ns;
  m.header.frame_id = "map";
  m.vehicle_id = vehicle_id;
  m.frame_index = r.frame_index;
  m.request_id = r.request_id;
  m.map_version = static_cast<uint64_t>(r.map_version);
  m.localized = r.localized;
  m.relocalization = r.relocalization;
  m.verified = r.verified;
  m.status = r.localized ? "" : (r.status.empty() ? "not localized" : r.status);
  m.prior_map_from_body = ToPose(r.prior_map_from_body);
  m.map_from_body = ToPose(r.map_from_body);
  m.covariance = r.covariance;
  m.candidate_count = static_cast<uint32_t>(r.candidates);
  m.selected_count = static_cast<uint32_t>(r.selected);
  m.match_count = static_cast<uint32_t>(r.matches);
  m.inlier_count = static_cast<uint32_t>(r.inliers);
  m.has_reference = r.reference_inliers.has_value();
  m.reference_inlier_count = static_cast<uint32_t>(r.reference_inliers.value_or(0));
  m.observed_landmarks = ToIds(r.observed);
  m.solve_seconds = r.seconds;
  return m;
}

IterationResult FromMessage(const msg::PoseEstimate& m) {
  msg::Validate(m);
  IterationResult r;
  r.stamp_ns = m.header.stamp_ns;
  r.frame_index = m.frame_index;
  r.request_id = m.request_id;
  r.map_version = static_cast<map::MapVersion>(m.map_version);
  r.localized = m.localized;
  r.relocalization = m.relocalization;
  r.verified = m.verified;
  r.status = m.localized ? std::string(PoseStatusName(PoseStatus::kSuccess)) : m.status;
  r.prior_map_from_body = FromPose(m.prior_map_from_body);
  r.map_from_body = FromPose(m.map_from_body);
  r.covariance = m.covariance;
  r.candidates = m.candidate_count;
  r.selected = m.selected_count;
  r.matches = m.match_count;
  r.inliers = m.inlier_count;
  r.observed = FromIds(m.observed_landmarks);
  if (m.has_reference) {
    r.reference_inliers = m.reference_inlier_count;
    r.r_obs = ObservationRatio(r.inliers, m.reference_inlier_count);
  }
  if (!m.relocalization) r.r_sel = SelectionRatio(r.selected, r.candidates);
  r.seconds = m.solve_seconds;
  return r;
}

}  // namespace perennial::localization
