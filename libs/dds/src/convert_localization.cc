// IDL C structs <-> domain structs for idl/perennial/msg/localization.idl.
#include "convert.h"

namespace perennial::dds {
namespace {

using convert::Borrow;
using convert::Copy;
using convert::EnumFromC;
using convert::EnumToC;

static_assert(perennial_msg_PURPOSE_TRACK == static_cast<int>(msg::RequestPurpose::kTrack));
static_assert(perennial_msg_PURPOSE_RELOCALIZE ==
              static_cast<int>(msg::RequestPurpose::kRelocalize));

void ToC(const msg::LandmarkSet& in, perennial_msg_LandmarkSet* out) {
  out->descriptor_bytes = in.descriptor_bytes;
  Borrow(in.ids, &out->ids);
  Borrow(in.positions, &out->positions);
  Borrow(in.descriptors, &out->descriptors);
}

msg::LandmarkSet FromC(const perennial_msg_LandmarkSet& in) {
  msg::LandmarkSet out;
  out.descriptor_bytes = in.descriptor_bytes;
  out.ids = Copy<std::int64_t>(in.ids);
  out.positions = Copy<double>(in.positions);
  out.descriptors = Copy<std::uint8_t>(in.descriptors);
  return out;
}

void ToC(const msg::LandmarkRecords& in, perennial_msg_LandmarkRecords* out) {
  out->descriptor_bytes = in.descriptor_bytes;
  Borrow(in.ids, &out->ids);
  Borrow(in.positions, &out->positions);
  Borrow(in.descriptors, &out->descriptors);
}

msg::LandmarkRecords FromC(const perennial_msg_LandmarkRecords& in) {
  msg::LandmarkRecords out;
  out.descriptor_bytes = in.descriptor_bytes;
  out.ids = Copy<std::uint8_t>(in.ids);
  out.positions = Copy<float>(in.positions);
  out.descriptors = Copy<std::uint8_t>(in.descriptors);
  return out;
}

}  // namespace

void TopicTraits<msg::LocalizationRequest>::ToC(const msg::LocalizationRequest& in, CType* out,
                                                BorrowArena*) {
  convert::ToC(in.header, &out->header);
  out->vehicle_id = Borrow(in.vehicle_id);
  out->frame_index = in.frame_index;
  out->request_id = in.request_id;
  out->purpose = EnumToC<perennial_msg_RequestPurpose>(in.purpose);
  out->has_prior = in.has_prior;
  convert::ToC(in.prior_map_from_body, &out->prior_map_from_body);
  convert::ToC(in.prior_covariance, out->prior_covariance);
  out->with_reference = in.with_reference;
  out->sortie_start = in.sortie_start;
  out->feedback_request_id = in.feedback_request_id;
  out->feedback_map_version = in.feedback_map_version;
  Borrow(in.observed_landmarks, &out->observed_landmarks);
  out->cache_request_id = in.cache_request_id;
  out->downlink_budget = in.downlink_budget;
}

msg::LocalizationRequest TopicTraits<msg::LocalizationRequest>::FromC(const CType& in) {
  msg::LocalizationRequest out;
  out.header = convert::FromC(in.header);
  out.vehicle_id = Copy(in.vehicle_id);
  out.frame_index = in.frame_index;
  out.request_id = in.request_id;
  out.purpose = EnumFromC<msg::RequestPurpose>(in.purpose);
  out.has_prior = in.has_prior;
  out.prior_map_from_body = convert::FromC(in.prior_map_from_body);
  out.prior_covariance = convert::FromC(in.prior_covariance);
  out.with_reference = in.with_reference;
  out.sortie_start = in.sortie_start;
  out.feedback_request_id = in.feedback_request_id;
  out.feedback_map_version = in.feedback_map_version;
  out.observed_landmarks = Copy<std::int64_t>(in.observed_landmarks);
  out.cache_request_id = in.cache_request_id;
  out.downlink_budget = in.downlink_budget;
  msg::Validate(out);
  return out;
}

void TopicTraits<msg::LandmarkSelection>::ToC(const msg::LandmarkSelection& in, CType* out,
                                              BorrowArena*) {
  convert::ToC(in.header, &out->header);
  out->vehicle_id = Borrow(in.vehicle_id);
  out->request_id = in.request_id;
  out->map_version = in.map_version;
  out->purpose = EnumToC<perennial_msg_RequestPurpose>(in.purpose);
  out->candidate_count = in.candidate_count;
  out->exploration_count = in.exploration_count;
  out->base_request_id = in.base_request_id;
  out->selected_count = in.selected_count;
  Borrow(in.evicted, &out->evicted);
  dds::ToC(in.records, &out->records);
  Borrow(in.removed, &out->removed);
  Borrow(in.added, &out->added);
  out->deferred_count = in.deferred_count;
  dds::ToC(in.reference, &out->reference);
  out->status = Borrow(in.status);
}

msg::LandmarkSelection TopicTraits<msg::LandmarkSelection>::FromC(const CType& in) {
  msg::LandmarkSelection out;
  out.header = convert::FromC(in.header);
  out.vehicle_id = Copy(in.vehicle_id);
  out.request_id = in.request_id;
  out.map_version = in.map_version;
  out.purpose = EnumFromC<msg::RequestPurpose>(in.purpose);
  out.candidate_count = in.candidate_count;
  out.exploration_count = in.exploration_count;
  out.base_request_id = in.base_request_id;
  out.selected_count = in.selected_count;
  out.evicted = Copy<std::uint8_t>(in.evicted);
  out.records = dds::FromC(in.records);
  out.removed = Copy<std::uint8_t>(in.removed);
  out.added = Copy<std::uint8_t>(in.added);
  out.deferred_count = in.deferred_count;
  out.reference = dds::FromC(in.reference);
  out.status = Copy(in.status);
  msg::Validate(out);
  return out;
}

void TopicTraits<msg::PoseEstimate>::ToC(const msg::PoseEstimate& in, CType* out, BorrowArena*) {
  convert::ToC(in.header, &out->header);
  out->vehicle_id = Borrow(in.vehicle_id);
  out->frame_index = in.frame_index;
  out->request_id = in.request_id;
  out->map_version = in.map_version;
  out->localized = in.localized;
  out->relocalization = in.relocalization;
  out->verified = in.verified;
  out->status = Borrow(in.status);
  convert::ToC(in.prior_map_from_body, &out->prior_map_from_body);
  convert::ToC(in.map_from_body, &out->map_from_body);
  convert::ToC(in.covariance, out->covariance);
  out->candidate_count = in.candidate_count;
  out->selected_count = in.selected_count;
  out->match_count = in.match_count;
  out->inlier_count = in.inlier_count;
  out->has_reference = in.has_reference;
  out->reference_inlier_count = in.reference_inlier_count;
  Borrow(in.observed_landmarks, &out->observed_landmarks);
  out->solve_seconds = in.solve_seconds;
}

msg::PoseEstimate TopicTraits<msg::PoseEstimate>::FromC(const CType& in) {
  msg::PoseEstimate out;
  out.header = convert::FromC(in.header);
  out.vehicle_id = Copy(in.vehicle_id);
  out.frame_index = in.frame_index;
  out.request_id = in.request_id;
  out.map_version = in.map_version;
  out.localized = in.localized;
  out.relocalization = in.relocalization;
  out.verified = in.verified;
  out.status = Copy(in.status);
  out.prior_map_from_body = convert::FromC(in.prior_map_from_body);
  out.map_from_body = convert::FromC(in.map_from_body);
  out.covariance = convert::FromC(in.covariance);
  out.candidate_count = in.candidate_count;
  out.selected_count = in.selected_count;
  out.match_count = in.match_count;
  out.inlier_count = in.inlier_count;
  out.has_reference = in.has_reference;
  out.reference_inlier_count = in.reference_inlier_count;
  out.observed_landmarks = Copy<std::int64_t>(in.observed_landmarks);
  out.solve_seconds = in.solve_seconds;
  msg::Validate(out);
  return out;
}

}  // namespace perennial::dds
