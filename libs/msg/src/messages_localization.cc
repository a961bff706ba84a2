#include "perennial/msg/messages_localization.h"

#include <array>
#include <cmath>
#include <string>

#include "codec.h"
#include "perennial/msg/packed_ids.h"

namespace perennial::msg {
namespace {

void Put(CdrWriter& w, const LandmarkSet& s) {
  w.Write<std::uint32_t>(s.descriptor_bytes);
  w.WriteSequence(s.ids);
  w.WriteSequence(s.positions);
  w.WriteSequence(s.descriptors);
}
void Get(CdrReader& r, LandmarkSet* s, const std::string& field) {
  s->descriptor_bytes = r.Read<std::uint32_t>(field + ".descriptor_bytes");
  s->ids = r.ReadSequence<std::int64_t>(field + ".ids");
  s->positions = r.ReadSequence<double>(field + ".positions");
  s->descriptors = r.ReadSequence<std::uint8_t>(field + ".descriptors");
}

void Put(CdrWriter& w, const LandmarkRecords& s) {
  w.Write<std::uint32_t>(s.descriptor_bytes);
  w.WriteSequence(s.ids);
  w.WriteSequence(s.positions);
  w.WriteSequence(s.descriptors);
}
void Get(CdrReader& r, LandmarkRecords* s, const std::string& field) {
  s->descriptor_bytes = r.Read<std::uint32_t>(field + ".descriptor_bytes");
  s->ids = r.ReadSequence<std::uint8_t>(field + ".ids");
  s->positions = r.ReadSequence<float>(field + ".positions");
  s->descriptors = r.ReadSequence<std::uint8_t>(field + ".descriptors");
}

void Put(CdrWriter& w, const LocalizationRequest& m) {
  Put(w, m.header);
  w.WriteString(m.vehicle_id);
  w.Write<std::uint64_t>(m.frame_index);
  w.Write<std::uint64_t>(m.request_id);
  PutEnum(w, m.purpose);
  w.Write<bool>(m.has_prior);
  Put(w, m.prior_map_from_body);
  Put(w, m.prior_covariance);
  w.Write<bool>(m.with_reference);
  w.Write<bool>(m.sortie_start);
  w.Write<std::uint64_t>(m.feedback_request_id);
  w.Write<std::uint64_t>(m.feedback_map_version);
  w.WriteSequence(m.observed_landmarks);
  w.Write<std::uint64_t>(m.cache_request_id);
  w.Write<std::uint32_t>(m.downlink_budget);
}
void Get(CdrReader& r, LocalizationRequest* m) {
  Get(r, &m->header);
  m->vehicle_id = r.ReadString("LocalizationRequest.vehicle_id");
  m->frame_index = r.Read<std::uint64_t>("LocalizationRequest.frame_index");
  m->request_id = r.Read<std::uint64_t>("LocalizationRequest.request_id");
  m->purpose = GetEnum<RequestPurpose>(r, "LocalizationRequest.purpose");
  m->has_prior = r.Read<bool>("LocalizationRequest.has_prior");
  Get(r, &m->prior_map_from_body);
  Get(r, &m->prior_covariance, "LocalizationRequest.prior_covariance");
  m->with_reference = r.Read<bool>("LocalizationRequest.with_reference");
  m->sortie_start = r.Read<bool>("LocalizationRequest.sortie_start");
  m->feedback_request_id = r.Read<std::uint64_t>("LocalizationRequest.feedback_request_id");
  m->feedback_map_version = r.Read<std::uint64_t>("LocalizationRequest.feedback_map_version");
  m->observed_landmarks = r.ReadSequence<std::int64_t>("LocalizationRequest.observed_landmarks");
  m->cache_request_id = r.Read<std::uint64_t>("LocalizationRequest.cache_request_id");
  m->downlink_budget = r.Read<std::uint32_t>("LocalizationRequest.downlink_budget");
}

void Put(CdrWriter& w, const LandmarkSelection& m) {
  Put(w, m.header);
  w.WriteString(m.vehicle_id);
  w.Write<std::uint64_t>(m.request_id);
  w.Write<std::uint64_t>(m.map_version);
  PutEnum(w, m.purpose);
  w.Write<std::uint32_t>(m.candidate_count);
  w.Write<std::uint32_t>(m.exploration_count);
  w.Write<std::uint64_t>(m.base_request_id);
  w.Write<std::uint32_t>(m.selected_count);
  w.WriteSequence(m.evicted);
  Put(w, m.records);
  w.WriteSequence(m.removed);
  w.WriteSequence(m.added);
  w.Write<std::uint32_t>(m.deferred_count);
  Put(w, m.reference);
  w.WriteString(m.status);
}
void Get(CdrReader& r, LandmarkSelection* m) {
  Get(r, &m->header);
  m->vehicle_id = r.ReadString("LandmarkSelection.vehicle_id");
  m->request_id = r.Read<std::uint64_t>("LandmarkSelection.request_id");
  m->map_version = r.Read<std::uint64_t>("LandmarkSelection.map_version");
  m->purpose = GetEnum<RequestPurpose>(r, "LandmarkSelection.purpose");
  m->candidate_count = r.Read<std::uint32_t>("LandmarkSelection.candidate_count");
  m->exploration_count = r.Read<std::uint32_t>("LandmarkSelection.exploration_count");
  m->base_request_id = r.Read<std::uint64_t>("LandmarkSelection.base_request_id");
  m->selected_count = r.Read<std::uint32_t>("LandmarkSelection.selected_count");
  m->evicted = r.ReadSequence<std::uint8_t>("LandmarkSelection.evicted");
  Get(r, &m->records, "LandmarkSelection.records");
  m->removed = r.ReadSequence<std::uint8_t>("LandmarkSelection.removed");
  m->added = r.ReadSequence<std::uint8_t>("LandmarkSelection.added");
  m->deferred_count = r.Read<std::uint32_t>("LandmarkSelection.deferred_count");
  Get(r, &m->reference, "LandmarkSelection.reference");
  m->status = r.ReadString("LandmarkSelection.status");
}

void Put(CdrWriter& w, const PoseEstimate& m) {
  Put(w, m.header);
  w.WriteString(m.vehicle_id);
  w.Write<std::uint64_t>(m.frame_index);
  w.Write<std::uint64_t>(m.request_id);
  w.Write<std::uint64_t>(m.map_version);
  w.Write<bool>(m.localized);
  w.Write<bool>(m.relocalization);
  w.Write<bool>(m.verified);
  w.WriteString(m.status);
  Put(w, m.prior_map_from_body);
  Put(w, m.map_from_body);
  Put(w, m.covariance);
  w.Write<std::uint32_t>(m.candidate_count);
  w.Write<std::uint32_t>(m.selected_count);
  w.Write<std::uint32_t>(m.match_count);
  w.Write<std::uint32_t>(m.inlier_count);
  w.Write<bool>(m.has_reference);
  w.Write<std::uint32_t>(m.reference_inlier_count);
  w.WriteSequence(m.observed_landmarks);
  w.Write<double>(m.solve_seconds);
}
void Get(CdrReader& r, PoseEstimate* m) {
  Get(r, &m->header);
  m->vehicle_id = r.ReadString("PoseEstimate.vehicle_id");
  m->frame_index = r.Read<std::uint64_t>("PoseEstimate.frame_index");
  m->request_id = r.Read<std::uint64_t>("PoseEstimate.request_id");
  m->map_version = r.Read<std::uint64_t>("PoseEstimate.map_version");
  m->localized = r.Read<bool>("PoseEstimate.localized");
  m->relocalization = r.Read<bool>("PoseEstimate.relocalization");
  m->verified = r.Read<bool>("PoseEstimate.verified");
  m->status = r.ReadString("PoseEstimate.status");
  Get(r, &m->prior_map_from_body);
  Get(r, &m->map_from_body);
  Get(r, &m->covariance, "PoseEstimate.covariance");
  m->candidate_count = r.Read<std::uint32_t>("PoseEstimate.candidate_count");
  m->selected_count = r.Read<std::uint32_t>("PoseEstimate.selected_count");
  m->match_count = r.Read<std::uint32_t>("PoseEstimate.match_count");
  m->inlier_count = r.Read<std::uint32_t>("PoseEstimate.inlier_count");
  m->has_reference = r.Read<bool>("PoseEstimate.has_reference");
  m->reference_inlier_count = r.Read<std::uint32_t>("PoseEstimate.reference_inlier_count");
  m->observed_landmarks = r.ReadSequence<std::int64_t>("PoseEstimate.observed_landmarks");
  m->solve_seconds = r.Read<double>("PoseEstimate.solve_seconds");
}

std::size_t LandmarkSetBytes(const LandmarkSet& s) {
  return 16 + s.ids.size() * 8 + s.positions.size() * 8 + s.descriptors.size();
}

std::size_t LandmarkRecordsBytes(const LandmarkRecords& s) {
  return 16 + s.ids.size() + s.positions.size() * 4 + s.descriptors.size();
}

std::string Count(std::size_t n) { return std::to_string(n); }

// The first id two ascending id lists share, or -1.
std::int64_t FirstShared(const std::vector<std::int64_t>& a, const std::vector<std::int64_t>& b) {
  auto i = a.begin();
  auto j = b.begin();
  while (i != a.end() && j != b.end()) {
    if (*i < *j) {
      ++i;
    } else if (*j < *i) {
      ++j;
    } else {
      return *i;
    }
  }
  return -1;
}

constexpr std::array<std::string_view, 2> kPurposeNames = {"track", "relocalize"};

}  // namespace

std::string_view RequestPurposeName(RequestPurpose purpose) {
  return EnumName(purpose, kPurposeNames, "RequestPurpose");
}

void LandmarkSet::Add(std::int64_t id, const Eigen::Vector3d& position,
                      std::span<const std::uint8_t> descriptor) {
  if (descriptor.size() != descriptor_bytes) {
    Reject("LandmarkSet", "descriptor of landmark " + std::to_string(id) + " has " +
                              Count(descriptor.size()) + " bytes, descriptor_bytes is " +
                              Count(descriptor_bytes));
  }
  ids.push_back(id);
  positions.insert(positions.end(), {position.x(), position.y(), position.z()});
  descriptors.insert(descriptors.end(), descriptor.begin(), descriptor.end());
}

namespace {

// The column checks of LandmarkSet and LandmarkRecords: n landmarks ("landmarks" or "records"),
// 3 finite positions and descriptor_bytes bytes each; name(i) names landmark i in a message.
template <typename Position, typename Name>
void RequireColumns(std::size_t n, const std::vector<Position>& positions, const std::vector<std::uint8_t>& descriptors,
                    std::uint32_t descriptor_bytes, std::string_view where, std::string_view noun, Name name) {
  if (positions.size() != 3 * n) {
    Reject(where, "positions has " + Count(positions.size()) + " values for " + Count(n) + " " + std::string(noun) +
                      " (3 each)");
  }
  if (descriptors.size() != n * descriptor_bytes) {
    Reject(where, "descriptors has " + Count(descriptors.size()) + " bytes, " + Count(n) + " " + std::string(noun) +
                      " * " + Count(descriptor_bytes) + " descriptor_bytes = " + Count(n * descriptor_bytes));
  }
  if (n > 0 && descriptor_bytes == 0) Reject(where, "descriptor_bytes is 0");
  for (std::size_t i = 0; i < positions.size(); ++i) {
    if (!std::isfinite(positions[i])) Reject(where, "position of " + name(i / 3) + " is not finite");
  }
}

}  // namespace

void Validate(const LandmarkSet& s, std::string_view where) {
  RequireColumns(s.ids.size(), s.positions, s.descriptors, s.descriptor_bytes, where, "landmarks",
                 [&](std::size_t i) { return "landmark " + std::to_string(s.ids[i]); });
  RequireLandmarkIds(s.ids, where, "ids");
}

void Validate(const LandmarkRecords& s, std::string_view where) {
  const std::size_t n = UnpackIds(s.ids, std::string(where) + ".ids").size();
  RequireColumns(n, s.positions, s.descriptors, s.descriptor_bytes, where, "records",
                 [](std::size_t i) { return "record " + Count(i); });
}

void Validate(const LocalizationRequest& m) {
  constexpr std::string_view kWhere = "LocalizationRequest";
  RequireNotEmpty(m.vehicle_id, kWhere, "vehicle_id");
  if (m.request_id == 0) Reject(kWhere, "request_id is 0 (ids start at 1)");
  RequireEnum(m.purpose, kPurposeNames, kWhere, "purpose");
  if (m.purpose == RequestPurpose::kTrack && !m.has_prior) {
    Reject(kWhere, "purpose track needs a prior, has_prior is false");
  }
  Validate(m.prior_map_from_body, "LocalizationRequest.prior_map_from_body");
  RequireCovariance(m.prior_covariance, kWhere, "prior_covariance");
  if (m.feedback_request_id == 0) {
    if (m.feedback_map_version != 0 || !m.observed_landmarks.empty()) {
      Reject(kWhere,
             "feedback_request_id is 0 (no feedback) but feedback_map_version or "
             "observed_landmarks is set");
    }
  } else if (m.feedback_request_id >= m.request_id) {
    Reject(kWhere, "feedback_request_id " + std::to_string(m.feedback_request_id) +
                       " is not before request_id " + std::to_string(m.request_id));
  }
  RequireLandmarkIds(m.observed_landmarks, kWhere, "observed_landmarks");
  if (m.cache_request_id >= m.request_id) {
    Reject(kWhere, "cache_request_id " + std::to_string(m.cache_request_id) +
                       " is not before request_id " + std::to_string(m.request_id));
  }
}

void Validate(const LandmarkSelection& m) {
  constexpr std::string_view kWhere = "LandmarkSelection";
  RequireNotEmpty(m.vehicle_id, kWhere, "vehicle_id");
  if (m.request_id == 0) Reject(kWhere, "request_id is 0 (ids start at 1)");
  RequireEnum(m.purpose, kPurposeNames, kWhere, "purpose");
  if (m.base_request_id >= m.request_id) {
    Reject(kWhere, "base_request_id " + std::to_string(m.base_request_id) +
                       " is not before request_id " + std::to_string(m.request_id));
  }
  const std::vector<std::int64_t> evicted = UnpackIds(m.evicted, "LandmarkSelection.evicted");
  const std::vector<std::int64_t> removed = UnpackIds(m.removed, "LandmarkSelection.removed");
  const std::vector<std::int64_t> added = UnpackIds(m.added, "LandmarkSelection.added");
  Validate(m.records, "LandmarkSelection.records");
  Validate(m.reference, "LandmarkSelection.reference");
  if (const std::int64_t id = FirstShared(added, removed); id >= 0) {
    Reject(kWhere, "landmark " + std::to_string(id) + " is both added and removed");
  }
  if (const std::int64_t id = FirstShared(evicted, added); id >= 0) {
    Reject(kWhere, "landmark " + std::to_string(id) + " is both evicted and added");
  }
  if (m.selected_count > m.candidate_count) {
    Reject(kWhere, "selected_count " + Count(m.selected_count) + " exceeds candidate_count " +
                       Count(m.candidate_count));
  }
  if (added.size() > m.selected_count) {
    Reject(kWhere, "added has " + Count(added.size()) + " landmarks, more than the " +
                       Count(m.selected_count) + " of selected_count");
  }
  if (m.exploration_count > m.selected_count) {
    Reject(kWhere, "exploration_count " + Count(m.exploration_count) + " exceeds selected_count " +
                       Count(m.selected_count));
  }
  if (!m.reference.empty()) {
    if (m.reference.size() != m.candidate_count) {
      Reject(kWhere, "reference has " + Count(m.reference.size()) + " landmarks, candidate_count " +
                         "is " + Count(m.candidate_count));
    }
    if (!m.records.empty() && m.reference.descriptor_bytes != m.records.descriptor_bytes) {
      Reject(kWhere, "reference.descriptor_bytes " + Count(m.reference.descriptor_bytes) +
                         " differs from records.descriptor_bytes " +
                         Count(m.records.descriptor_bytes));
    }
  }
  if (!m.status.empty()) {
    const auto failure = [&](const std::string& what) {
      Reject(kWhere, "status '" + m.status + "' reports a failure but " + what);
    };
    if (m.base_request_id != 0) failure("base_request_id is " + std::to_string(m.base_request_id));
    if (m.selected_count != 0) failure("selected_count is " + Count(m.selected_count));
    if (!evicted.empty()) failure("evicted has " + Count(evicted.size()) + " landmarks");
    if (!m.records.empty()) {
      failure("records has " + Count(PackedIdCount(m.records.ids)) + " records");
    }
    if (!removed.empty()) failure("removed has " + Count(removed.size()) + " landmarks");
    if (!added.empty()) failure("added has " + Count(added.size()) + " landmarks");
  }
}

void Validate(const PoseEstimate& m) {
  constexpr std::string_view kWhere = "PoseEstimate";
  RequireNotEmpty(m.vehicle_id, kWhere, "vehicle_id");
  if (m.request_id == 0) Reject(kWhere, "request_id is 0 (ids start at 1)");
  if (m.localized != m.status.empty()) {
    Reject(kWhere, m.localized ? "localized with status '" + m.status + "'"
                               : std::string("not localized and status is empty"));
  }
  Validate(m.prior_map_from_body, "PoseEstimate.prior_map_from_body");
  Validate(m.map_from_body, "PoseEstimate.map_from_body");
  RequireCovariance(m.covariance, kWhere, "covariance");
  if (m.selected_count > m.candidate_count) {
    Reject(kWhere, "selected_count " + Count(m.selected_count) + " exceeds candidate_count " +
                       Count(m.candidate_count));
  }
  if (m.inlier_count > m.match_count) {
    Reject(kWhere, "inlier_count " + Count(m.inlier_count) + " exceeds match_count " +
                       Count(m.match_count));
  }
  if (!m.has_reference && m.reference_inlier_count != 0) {
    Reject(kWhere,
           "reference_inlier_count is " + Count(m.reference_inlier_count) + " without a reference");
  }
  if (m.observed_landmarks.size() > m.selected_count) {
    Reject(kWhere, "observed_landmarks has " + Count(m.observed_landmarks.size()) +
                       " landmarks, more than the " + Count(m.selected_count) + " selected");
  }
  RequireLandmarkIds(m.observed_landmarks, kWhere, "observed_landmarks");
  if (!std::isfinite(m.solve_seconds) || m.solve_seconds < 0.0) {
    Reject(kWhere, "solve_seconds " + std::to_string(m.solve_seconds) + " is not a duration");
  }
}

PERENNIAL_MSG_DEFINE_CODEC(LocalizationRequest, 464 + 8 * m.observed_landmarks.size())
PERENNIAL_MSG_DEFINE_CODEC(LandmarkSelection,
                           160 + m.evicted.size() + LandmarkRecordsBytes(m.records) +
                               m.removed.size() + m.added.size() + LandmarkSetBytes(m.reference))
PERENNIAL_MSG_DEFINE_CODEC(PoseEstimate, 640 + 8 * m.observed_landmarks.size())

}  // namespace perennial::msg
