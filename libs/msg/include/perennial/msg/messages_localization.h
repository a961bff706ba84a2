#pragma once
// Domain mirrors of idl/perennial/msg/localization.idl: a vehicle's request for landmarks, the
// landmark selector's answer and the pose solver's estimate, with the Validate/Encode/Decode
// contract of messages.h. The IDL file documents every field; what is checked is stated here.
#include <Eigen/Core>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "perennial/msg/messages.h"

namespace perennial::msg {

// Values match the IDL enum (they are on the wire).
enum class RequestPurpose : std::uint32_t { kTrack = 0, kRelocalize = 1 };

// "track", "relocalize".
std::string_view RequestPurposeName(RequestPurpose purpose);

// Landmarks column-wise: landmark i is ids[i] (a map::LandmarkId value), at positions[3i..3i+2]
// (map frame, metres), with descriptor bytes [i * descriptor_bytes, (i + 1) * descriptor_bytes).
// Valid when the sizes add up (3 positions and descriptor_bytes bytes per id), every position is
// finite, the ids are >= 0 and unique, and descriptor_bytes > 0 when there is a landmark.
struct LandmarkSet {
  std::uint32_t descriptor_bytes = 0;
  std::vector<std::int64_t> ids;
  std::vector<double> positions;
  std::vector<std::uint8_t> descriptors;

  std::size_t size() const { return ids.size(); }
  bool empty() const { return ids.empty(); }
  // Landmark i of a valid set; i < size().
  Eigen::Vector3d position(std::size_t i) const {
    return {positions[3 * i], positions[3 * i + 1], positions[3 * i + 2]};
  }
  std::span<const std::uint8_t> descriptor(std::size_t i) const {
    return std::span<const std::uint8_t>(descriptors)
        .subspan(i * descriptor_bytes, descriptor_bytes);
  }
  // Appends a landmark; throws InputError when `descriptor` is not descriptor_bytes long.
  void Add(std::int64_t id, const Eigen::Vector3d& position,
           std::span<const std::uint8_t> descriptor);

  friend bool operator==(const LandmarkSet&, const LandmarkSet&) = default;
};

// Vehicle -> landmark selector. Valid when vehicle_id is not empty, request_id > 0, purpose is a
// RequestPurpose, a TRACK request has a prior, prior_map_from_body is a valid Pose and
// prior_covariance a valid PoseCovariance (also without a prior: they are on the wire), and the
// feedback adds up: without it (feedback_request_id 0) feedback_map_version is 0 and
// observed_landmarks empty; with it feedback_request_id < request_id; observed_landmarks are
// valid, unique landmark ids; and cache_request_id < request_id (0 included).
struct LocalizationRequest {
  Header header;
  std::string vehicle_id;
  std::uint64_t frame_index = 0;
  std::uint64_t request_id = 0;
  RequestPurpose purpose = RequestPurpose::kTrack;
  bool has_prior = false;
  Pose prior_map_from_body;
  PoseCovariance prior_covariance = PoseCovariance::Zero();
  bool with_reference = false;
  bool sortie_start = false;
  std::uint64_t feedback_request_id = 0;
  std::uint64_t feedback_map_version = 0;
  std::vector<std::int64_t> observed_landmarks;
  std::uint64_t cache_request_id = 0;
  std::uint32_t downlink_budget = 0;
  friend bool operator==(const LocalizationRequest&, const LocalizationRequest&) = default;
};

// Landmark records packed for the downlink: ids packed (packed_ids.h), float32 positions (3 per
// id), one descriptor of descriptor_bytes per id. Valid when the ids unpack, the sizes add up,
// every position is finite and descriptor_bytes > 0 when there is a record.
struct LandmarkRecords {
  std::uint32_t descriptor_bytes = 0;
  std::vector<std::uint8_t> ids;
  std::vector<float> positions;
  std::vector<std::uint8_t> descriptors;

  bool empty() const { return ids.empty(); }
  friend bool operator==(const LandmarkRecords&, const LandmarkRecords&) = default;
};

// Landmark selector -> vehicle: S_k as an update of the vehicle's landmark cache (the IDL has the
// order in which it applies). Valid when vehicle_id is not empty, request_id > 0, purpose is a
// RequestPurpose, base_request_id < request_id, evicted, removed and added unpack
// (packed_ids.h), records are valid, added and removed share no id, no evicted id is in added,
// selected_count <= candidate_count, added.size() <= selected_count, exploration_count <=
// selected_count, the reference is valid and when not empty holds candidate_count landmarks
// (with records' descriptor size when both have landmarks), and a selection with a status (a
// failure) has base 0 and nothing selected, evicted, recorded, removed or added.
struct LandmarkSelection {
  Header header;
  std::string vehicle_id;
  std::uint64_t request_id = 0;
  std::uint64_t map_version = 0;
  RequestPurpose purpose = RequestPurpose::kTrack;
  std::uint32_t candidate_count = 0;
  std::uint32_t exploration_count = 0;
  std::uint64_t base_request_id = 0;
  std::uint32_t selected_count = 0;
  std::vector<std::uint8_t> evicted;
  LandmarkRecords records;
  std::vector<std::uint8_t> removed;
  std::vector<std::uint8_t> added;
  std::uint32_t deferred_count = 0;
  LandmarkSet reference;
  std::string status;
  friend bool operator==(const LandmarkSelection&, const LandmarkSelection&) = default;
};

// Pose solver -> everyone. Valid when vehicle_id is not empty, request_id > 0, both poses are
// valid Poses and covariance a valid PoseCovariance, status is empty exactly when localized,
// selected_count <= candidate_count, inlier_count <= match_count, reference_inlier_count is 0
// without a reference, observed_landmarks are at most selected_count valid, unique ids, and
// solve_seconds is finite and >= 0.
struct PoseEstimate {
  Header header;
  std::string vehicle_id;
  std::uint64_t frame_index = 0;
  std::uint64_t request_id = 0;
  std::uint64_t map_version = 0;
  bool localized = false;
  bool relocalization = false;
  bool verified = false;
  std::string status;
  Pose prior_map_from_body;
  Pose map_from_body;
  PoseCovariance covariance = PoseCovariance::Zero();
  std::uint32_t candidate_count = 0;
  std::uint32_t selected_count = 0;
  std::uint32_t match_count = 0;
  std::uint32_t inlier_count = 0;
  bool has_reference = false;
  std::uint32_t reference_inlier_count = 0;
  std::vector<std::int64_t> observed_landmarks;
  double solve_seconds = 0.0;
  friend bool operator==(const PoseEstimate&, const PoseEstimate&) = default;
};

PERENNIAL_MSG_MESSAGE(LocalizationRequest, "perennial/msg/localization.idl");
PERENNIAL_MSG_MESSAGE(LandmarkSelection, "perennial/msg/localization.idl");
PERENNIAL_MSG_MESSAGE(PoseEstimate, "perennial/msg/localization.idl");

// Throw InputError("<Type>: <field> ...") when the message breaks its contract above.
void Validate(const LandmarkSet& set, std::string_view where = "LandmarkSet");
void Validate(const LandmarkRecords& records, std::string_view where = "LandmarkRecords");
void Validate(const LocalizationRequest& message);
void Validate(const LandmarkSelection& message);
void Validate(const PoseEstimate& message);

std::vector<std::uint8_t> Encode(const LocalizationRequest& message);
std::vector<std::uint8_t> Encode(const LandmarkSelection& message);
std::vector<std::uint8_t> Encode(const PoseEstimate& message);

}  // namespace perennial::msg
