#include "perennial/msg/messages_localization.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <limits>

#include "message_checks.h"
#include "perennial/common/error.h"
#include "perennial/msg/messages_testing.h"

namespace perennial::msg::testing {
namespace {

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();

LocalizationRequest RelocalizeWithoutPrior() {
  LocalizationRequest m = ExampleLocalizationRequest(1);
  m.purpose = RequestPurpose::kRelocalize;
  m.has_prior = false;
  m.prior_map_from_body = Pose();
  m.prior_covariance.setZero();
  m.with_reference = false;
  m.feedback_request_id = 0;
  m.feedback_map_version = 0;
  m.observed_landmarks.clear();
  return m;
}

LandmarkSelection FailedSelection() {
  LandmarkSelection m = ExampleLandmarkSelection(0, 0);
  m.status = "no map version received yet";
  return m;
}

PoseEstimate LostEstimate() {
  PoseEstimate m = ExamplePoseEstimate();
  m.localized = false;
  m.relocalization = true;
  m.status = "12 inliers, fewer than 30";
  m.map_from_body = m.prior_map_from_body;
  m.inlier_count = 12;
  m.has_reference = false;
  m.reference_inlier_count = 0;
  m.observed_landmarks.clear();
  return m;
}

TEST(LocalizationMessages, RoundTrip) {
  ExpectRoundTrip(ExampleLocalizationRequest());
  ExpectRoundTrip(RelocalizeWithoutPrior());
  ExpectRoundTrip(ExampleLandmarkSelection(5, 9, /*with_reference=*/true));
  ExpectRoundTrip(ExampleLandmarkSelection(1800, 20'000));
  ExpectRoundTrip(FailedSelection());
  ExpectRoundTrip(ExamplePoseEstimate());
  ExpectRoundTrip(LostEstimate());
}

TEST(LocalizationMessages, EveryTruncatedPrefixIsRejected) {
  ExpectEveryTruncationRejected(ExampleLocalizationRequest());
  ExpectEveryTruncationRejected(ExampleLandmarkSelection(3, 4, /*with_reference=*/true));
  ExpectEveryTruncationRejected(ExamplePoseEstimate());
}

TEST(LocalizationMessages, LandmarkSetAccessorsAndAdd) {
  const LandmarkSet s = ExampleLandmarkSet(3);
  ASSERT_EQ(s.size(), 3u);
  EXPECT_EQ(s.position(1), Eigen::Vector3d(0.5, -1.0, 1.25));
  EXPECT_EQ(s.descriptor(2).size(), 64u);
  EXPECT_EQ(s.descriptor(2)[0], s.descriptors[128]);
  LandmarkSet t = s;
  const std::uint8_t short_descriptor[3] = {1, 2, 3};
  EXPECT_THROW(t.Add(5, Eigen::Vector3d::Zero(), short_descriptor), InputError);
  EXPECT_TRUE(t == s);
}

TEST(LocalizationMessages, EncodeRefusesALandmarkSetWhoseSizesDoNotAddUp) {
  LandmarkSelection m = ExampleLandmarkSelection(4, 10);
  m.landmarks.positions.pop_back();
  ExpectEncodeRejects(m, "LandmarkSelection.landmarks: positions has 11 values for 4 landmarks");
  m = ExampleLandmarkSelection(4, 10);
  m.landmarks.descriptors.push_back(0);
  ExpectEncodeRejects(m, "LandmarkSelection.landmarks: descriptors has 257 bytes");
  m = ExampleLandmarkSelection(4, 10);
  m.landmarks.positions[4] = kNan;
  ExpectEncodeRejects(m, "position of landmark 1003 is not finite");
  m = ExampleLandmarkSelection(4, 10);
  m.landmarks.ids[2] = m.landmarks.ids[0];
  ExpectEncodeRejects(m, "LandmarkSelection.landmarks: ids holds landmark 1000 twice");
  m = ExampleLandmarkSelection(4, 10);
  m.landmarks.ids[3] = -1;
  ExpectEncodeRejects(m, "ids[3] is -1");
  m = ExampleLandmarkSelection(1, 1);
  m.landmarks.descriptor_bytes = 0;
  m.landmarks.descriptors.clear();
  ExpectEncodeRejects(m, "descriptor_bytes is 0");
}

TEST(LocalizationMessages, EncodeRefusesAnInconsistentSelection) {
  ExpectEncodeRejects(ExampleLandmarkSelection(11, 10),
                      "LandmarkSelection: landmarks has 11 landmarks, more than the 10");
  LandmarkSelection m = ExampleLandmarkSelection(20, 30);
  m.exploration_count = 21;
  ExpectEncodeRejects(m, "exploration_count 21 exceeds the 20 landmarks");
  m = ExampleLandmarkSelection(4, 10, /*with_reference=*/true);
  m.candidate_count = 11;
  ExpectEncodeRejects(m, "reference has 10 landmarks, candidate_count is 11");
  m = ExampleLandmarkSelection(4, 10);
  m.status = "stale map";
  ExpectEncodeRejects(m, "status 'stale map' reports a failure but landmarks has 4");
  m = ExampleLandmarkSelection(4, 10);
  m.vehicle_id.clear();
  ExpectEncodeRejects(m, "LandmarkSelection: vehicle_id is empty");
  m = ExampleLandmarkSelection(4, 10);
  m.purpose = static_cast<RequestPurpose>(2);
  ExpectEncodeRejects(m, "LandmarkSelection: purpose 2 is not one of track, relocalize");
}

TEST(LocalizationMessages, EncodeRefusesAnInconsistentRequest) {
  LocalizationRequest m = ExampleLocalizationRequest();
  m.request_id = 0;
  m.feedback_request_id = 0;
  m.feedback_map_version = 0;
  m.observed_landmarks.clear();
  ExpectEncodeRejects(m, "LocalizationRequest: request_id is 0");
  m = ExampleLocalizationRequest();
  m.has_prior = false;
  ExpectEncodeRejects(m, "LocalizationRequest: purpose track needs a prior");
  m = ExampleLocalizationRequest();
  m.prior_map_from_body.orientation.coeffs() *= 1.01;
  ExpectEncodeRejects(m, "LocalizationRequest.prior_map_from_body: orientation is not a unit");
  m = ExampleLocalizationRequest();
  m.prior_map_from_body.position.z() = std::numeric_limits<double>::infinity();
  ExpectEncodeRejects(m, "LocalizationRequest.prior_map_from_body: position");
  m = ExampleLocalizationRequest();
  m.prior_covariance(1, 4) += 1e-3;
  ExpectEncodeRejects(m, "LocalizationRequest: prior_covariance is not symmetric at (1, 4)");
  m = ExampleLocalizationRequest();
  m.prior_covariance(2, 2) = -1e-3;
  ExpectEncodeRejects(m, "prior_covariance diagonal entry 2 is negative");
  m = ExampleLocalizationRequest();
  m.prior_covariance(0, 0) = kNan;
  ExpectEncodeRejects(m, "prior_covariance has an entry that is not finite");
  m = ExampleLocalizationRequest(7);
  m.feedback_request_id = 7;
  ExpectEncodeRejects(m, "feedback_request_id 7 is not before request_id 7");
  m = ExampleLocalizationRequest();
  m.feedback_request_id = 0;
  ExpectEncodeRejects(m, "feedback_request_id is 0 (no feedback) but");
  m = ExampleLocalizationRequest();
  m.observed_landmarks.push_back(m.observed_landmarks.front());
  ExpectEncodeRejects(m, "observed_landmarks holds landmark 1000 twice");
}

TEST(LocalizationMessages, EncodeRefusesAnInconsistentEstimate) {
  PoseEstimate m = ExamplePoseEstimate();
  m.status = "lost";
  ExpectEncodeRejects(m, "PoseEstimate: localized with status 'lost'");
  m = LostEstimate();
  m.status.clear();
  ExpectEncodeRejects(m, "PoseEstimate: not localized and status is empty");
  m = ExamplePoseEstimate();
  m.inlier_count = m.match_count + 1;
  ExpectEncodeRejects(m, "inlier_count 951 exceeds match_count 950");
  m = ExamplePoseEstimate();
  m.selected_count = m.candidate_count + 1;
  ExpectEncodeRejects(m, "selected_count 20001 exceeds candidate_count 20000");
  m = ExamplePoseEstimate();
  m.has_reference = false;
  ExpectEncodeRejects(m, "reference_inlier_count is 2400 without a reference");
  m = ExamplePoseEstimate();
  m.selected_count = 3;
  ExpectEncodeRejects(m, "observed_landmarks has 4 landmarks, more than the 3 selected");
  m = ExamplePoseEstimate();
  m.solve_seconds = kNan;
  ExpectEncodeRejects(m, "PoseEstimate: solve_seconds");
  m = ExamplePoseEstimate();
  m.map_from_body.orientation.coeffs().setZero();
  ExpectEncodeRejects(m, "PoseEstimate.map_from_body: orientation is not a unit quaternion");
  m = ExamplePoseEstimate();
  m.covariance(5, 0) = 1.0;
  ExpectEncodeRejects(m, "PoseEstimate: covariance is not symmetric at (0, 5)");
}

TEST(LocalizationMessages, DecodeRejectsInvalidValuesOnTheWire) {
  // Encode() refuses these, so the tests patch the bytes of valid messages.
  LocalizationRequest request = ExampleLocalizationRequest();
  request.request_id = 0x0102030405060708;
  request.feedback_request_id = request.request_id - 1;
  Bytes bytes = Encode(request);
  Patch<double>(&bytes, request.prior_map_from_body.orientation.w(), 2.0);
  ExpectDecodeRejects<LocalizationRequest>(bytes, "orientation is not a unit quaternion");

  // The purpose follows the request id: an enum value the IDL does not have.
  bytes = Encode(request);
  std::uint8_t pattern[8];
  std::memcpy(pattern, &request.request_id, 8);
  const auto at = std::search(bytes.begin(), bytes.end(), pattern, pattern + 8);
  ASSERT_NE(at, bytes.end());
  ASSERT_EQ(*(at + 8), 0u);  // kTrack
  *(at + 8) = 7;
  ExpectDecodeRejects<LocalizationRequest>(bytes, "LocalizationRequest: purpose 7");

  LandmarkSelection selection = ExampleLandmarkSelection(3, 3);
  bytes = Encode(selection);
  Patch<double>(&bytes, -2.0, kNan);  // landmark 1000 is at y = -2
  ExpectDecodeRejects<LandmarkSelection>(bytes, "position of landmark 1000 is not finite");
  bytes = Encode(selection);
  Patch<std::int64_t>(&bytes, 1006, 1000);
  ExpectDecodeRejects<LandmarkSelection>(bytes, "ids holds landmark 1000 twice");

  PoseEstimate estimate = ExamplePoseEstimate();
  bytes = Encode(estimate);
  Patch<std::uint32_t>(&bytes, 610, 951);  // inlier_count
  ExpectDecodeRejects<PoseEstimate>(bytes, "inlier_count 951 exceeds match_count 950");
  bytes = Encode(estimate);
  Patch<double>(&bytes, estimate.solve_seconds, -1.0);
  ExpectDecodeRejects<PoseEstimate>(bytes, "solve_seconds");
}

TEST(LocalizationMessages, PurposeNames) {
  EXPECT_EQ(RequestPurposeName(RequestPurpose::kTrack), "track");
  EXPECT_EQ(RequestPurposeName(RequestPurpose::kRelocalize), "relocalize");
  EXPECT_THROW(RequestPurposeName(static_cast<RequestPurpose>(9)), InputError);
}

}  // namespace
}  // namespace perennial::msg::testing
