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
#include "perennial/msg/packed_ids.h"

namespace perennial::msg::testing {
namespace {

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();
using Ids = std::vector<std::int64_t>;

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

// A selection from an empty cache (base 0): S_k is `added`, every record sent.
LandmarkSelection FromAnEmptyCache() {
  LandmarkSelection m = ExampleLandmarkSelection(4, 10);
  m.base_request_id = 0;
  m.evicted.clear();
  m.removed.clear();
  return m;
}

TEST(LocalizationMessages, RoundTrip) {
  ExpectRoundTrip(ExampleLocalizationRequest());
  ExpectRoundTrip(RelocalizeWithoutPrior());
  LocalizationRequest no_cache = ExampleLocalizationRequest();
  no_cache.cache_request_id = 0;
  no_cache.downlink_budget = 0;
  ExpectRoundTrip(no_cache);
  ExpectRoundTrip(ExampleLandmarkSelection(5, 9, /*with_reference=*/true));
  ExpectRoundTrip(ExampleLandmarkSelection(1800, 20'000));
  ExpectRoundTrip(ExampleLandmarkSelection(0, 0));
  ExpectRoundTrip(FailedSelection());
  ExpectRoundTrip(FromAnEmptyCache());
  // Nothing new to send: S_k = S_base - removed, no records, nothing added.
  LandmarkSelection unchanged = ExampleLandmarkSelection(4, 10);
  unchanged.records = LandmarkRecords();
  unchanged.added.clear();
  ExpectRoundTrip(unchanged);
  ExpectRoundTrip(ExamplePoseEstimate());
  ExpectRoundTrip(LostEstimate());
}

TEST(LocalizationMessages, EveryTruncatedPrefixIsRejected) {
  ExpectEveryTruncationRejected(ExampleLocalizationRequest());
  ExpectEveryTruncationRejected(ExampleLandmarkSelection(3, 4, /*with_reference=*/true));
  ExpectEveryTruncationRejected(FailedSelection());
  ExpectEveryTruncationRejected(ExamplePoseEstimate());
}

TEST(LocalizationMessages, TheExampleSelectionIsACacheUpdate) {
  const LandmarkSelection m = ExampleLandmarkSelection(4, 10);
  EXPECT_EQ(m.base_request_id, 5u);
  EXPECT_EQ(m.selected_count, 4u);
  EXPECT_EQ(UnpackIds(m.records.ids, "records"), (Ids{1000, 1003, 1006, 1009}));
  EXPECT_EQ(m.added, m.records.ids);
  EXPECT_EQ(UnpackIds(m.removed, "removed"), (Ids{20, 21, 400}));
  EXPECT_EQ(UnpackIds(m.evicted, "evicted"), (Ids{21, 400, 996}));
  EXPECT_EQ(m.records.positions.size(), 12u);
  EXPECT_EQ(m.records.positions[4], -1.0f);
  EXPECT_EQ(m.records.descriptors, ExampleLandmarkSet(4).descriptors);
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
  // The reference is a LandmarkSet.
  LandmarkSelection m = ExampleLandmarkSelection(4, 10, /*with_reference=*/true);
  m.reference.positions.pop_back();
  ExpectEncodeRejects(m, "LandmarkSelection.reference: positions has 29 values for 10 landmarks");
  m = ExampleLandmarkSelection(4, 10, true);
  m.reference.descriptors.push_back(0);
  ExpectEncodeRejects(m, "LandmarkSelection.reference: descriptors has 641 bytes");
  m = ExampleLandmarkSelection(4, 10, true);
  m.reference.positions[4] = kNan;
  ExpectEncodeRejects(m, "LandmarkSelection.reference: position of landmark 1003 is not finite");
  m = ExampleLandmarkSelection(4, 10, true);
  m.reference.ids[2] = m.reference.ids[0];
  ExpectEncodeRejects(m, "LandmarkSelection.reference: ids holds landmark 1000 twice");
  m = ExampleLandmarkSelection(4, 10, true);
  m.reference.ids[3] = -1;
  ExpectEncodeRejects(m, "ids[3] is -1");
  m = ExampleLandmarkSelection(0, 1, true);
  m.reference.descriptor_bytes = 0;
  m.reference.descriptors.clear();
  ExpectEncodeRejects(m, "LandmarkSelection.reference: descriptor_bytes is 0");
}

TEST(LocalizationMessages, EncodeRefusesRecordsThatDoNotUnpackOrAddUp) {
  LandmarkSelection m = ExampleLandmarkSelection(4, 10);
  m.records.ids.back() |= 0x80;  // the last varint now runs past the end
  ExpectEncodeRejects(m, "LandmarkSelection.records.ids: id 3 (byte 4) is truncated");
  m = ExampleLandmarkSelection(4, 10);
  m.records.ids = std::vector<std::uint8_t>(11, 0x80);
  ExpectEncodeRejects(m, "LandmarkSelection.records.ids: id 0 (byte 0) is a varint longer than");
  m = ExampleLandmarkSelection(4, 10);
  m.records.positions.pop_back();
  ExpectEncodeRejects(m, "LandmarkSelection.records: positions has 11 values for 4 records");
  m = ExampleLandmarkSelection(4, 10);
  m.records.positions.push_back(1.0f);
  ExpectEncodeRejects(m, "LandmarkSelection.records: positions has 13 values for 4 records");
  m = ExampleLandmarkSelection(4, 10);
  m.records.descriptors.push_back(0);
  ExpectEncodeRejects(m, "LandmarkSelection.records: descriptors has 257 bytes, 4 records * 64");
  m = ExampleLandmarkSelection(4, 10);
  m.records.positions[4] = std::numeric_limits<float>::quiet_NaN();
  ExpectEncodeRejects(m, "LandmarkSelection.records: position of record 1 is not finite");
  m = ExampleLandmarkSelection(4, 10);
  m.records.positions[11] = -std::numeric_limits<float>::infinity();
  ExpectEncodeRejects(m, "LandmarkSelection.records: position of record 3 is not finite");
  m = ExampleLandmarkSelection(1, 1);
  m.records.descriptor_bytes = 0;
  m.records.descriptors.clear();
  ExpectEncodeRejects(m, "LandmarkSelection.records: descriptor_bytes is 0");
  // Without a record, any descriptor size.
  m = ExampleLandmarkSelection(4, 10);
  m.records = LandmarkRecords{64, {}, {}, {}};
  m.added.clear();
  EXPECT_NO_THROW(Encode(m));
  // Validate(LandmarkRecords) on its own names its `where`.
  LandmarkRecords r = ExampleLandmarkRecords(2);
  r.descriptors.pop_back();
  try {
    Validate(r);
    ADD_FAILURE() << "records with 127 descriptor bytes validated";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), ::testing::StartsWith("LandmarkRecords: descriptors has 127 bytes"));
  }
  EXPECT_NO_THROW(Validate(ExampleLandmarkRecords(0)));
  EXPECT_NO_THROW(Validate(ExampleLandmarkRecords(300)));
}

TEST(LocalizationMessages, EncodeRefusesPackedIdsThatDoNotUnpack) {
  LandmarkSelection m = ExampleLandmarkSelection(4, 10);
  m.evicted.push_back(0xff);  // evicted 21, 400, 996 take 5 bytes
  ExpectEncodeRejects(m, "LandmarkSelection.evicted: id 3 (byte 5) is truncated");
  m = ExampleLandmarkSelection(4, 10);
  m.removed.push_back(0x80);  // removed 20, 21, 400 take 4 bytes
  ExpectEncodeRejects(m, "LandmarkSelection.removed: id 3 (byte 4) is truncated");
  m = ExampleLandmarkSelection(4, 10);
  m.added.back() = 0x80;
  ExpectEncodeRejects(m, "LandmarkSelection.added: id 3 (byte 4) is truncated");
  m = ExampleLandmarkSelection(4, 10);
  m.added = std::vector<std::uint8_t>(9, 0x80);
  m.added.push_back(0x01);  // 2^63
  ExpectEncodeRejects(m, "LandmarkSelection.added: id 0 (byte 0) 9223372036854775808 is beyond");
  m = ExampleLandmarkSelection(4, 10);
  m.evicted = std::vector<std::uint8_t>(11, 0x80);
  ExpectEncodeRejects(m, "LandmarkSelection.evicted: id 0 (byte 0) is a varint longer than 10");
}

TEST(LocalizationMessages, EncodeRefusesAnInconsistentSelection) {
  ExpectEncodeRejects(ExampleLandmarkSelection(11, 10),
                      "LandmarkSelection: selected_count 11 exceeds candidate_count 10");
  LandmarkSelection m = ExampleLandmarkSelection(20, 30);
  m.exploration_count = 21;
  ExpectEncodeRejects(m, "exploration_count 21 exceeds selected_count 20");
  m = ExampleLandmarkSelection(4, 10);
  m.selected_count = 3;
  ExpectEncodeRejects(
      m, "LandmarkSelection: added has 4 landmarks, more than the 3 of selected_count");
  m = ExampleLandmarkSelection(4, 10, /*with_reference=*/true);
  m.candidate_count = 11;
  ExpectEncodeRejects(m, "reference has 10 landmarks, candidate_count is 11");
  m = ExampleLandmarkSelection(4, 10, true);
  m.records.descriptor_bytes = 32;
  m.records.descriptors.resize(4 * 32);
  ExpectEncodeRejects(m, "reference.descriptor_bytes 64 differs from records.descriptor_bytes 32");
  // Without records the descriptor sizes need not agree.
  m.records = LandmarkRecords{32, {}, {}, {}};
  m.added.clear();
  EXPECT_NO_THROW(Encode(m));
  m = ExampleLandmarkSelection(4, 10);
  m.vehicle_id.clear();
  ExpectEncodeRejects(m, "LandmarkSelection: vehicle_id is empty");
  m = ExampleLandmarkSelection(4, 10);
  m.request_id = 0;
  m.base_request_id = 0;
  ExpectEncodeRejects(m, "LandmarkSelection: request_id is 0");
  m = ExampleLandmarkSelection(4, 10);
  m.purpose = static_cast<RequestPurpose>(2);
  ExpectEncodeRejects(m, "LandmarkSelection: purpose 2 is not one of track, relocalize");
}

TEST(LocalizationMessages, EncodeRefusesAnUpdateOnALaterBase) {
  LandmarkSelection m = ExampleLandmarkSelection(4, 10);
  m.base_request_id = m.request_id;
  ExpectEncodeRejects(m, "LandmarkSelection: base_request_id 7 is not before request_id 7");
  m.base_request_id = m.request_id + 1;
  ExpectEncodeRejects(m, "base_request_id 8 is not before request_id 7");
  m.base_request_id = m.request_id - 1;
  EXPECT_NO_THROW(Encode(m));
}

TEST(LocalizationMessages, EncodeRefusesAnIdBothAddedAndRemoved) {
  LandmarkSelection m = ExampleLandmarkSelection(4, 10);
  m.removed = PackIds(Ids{20, 1006, 2000});
  ExpectEncodeRejects(m, "LandmarkSelection: landmark 1006 is both added and removed");
  m.removed = PackIds(Ids{1009});
  ExpectEncodeRejects(m, "landmark 1009 is both added and removed");
  m.removed = PackIds(Ids{999, 1001, 1010});  // interleaved, none shared
  EXPECT_NO_THROW(Encode(m));
}

TEST(LocalizationMessages, EncodeRefusesAnIdBothEvictedAndAdded) {
  LandmarkSelection m = ExampleLandmarkSelection(4, 10);
  m.evicted = PackIds(Ids{1000});
  ExpectEncodeRejects(m, "LandmarkSelection: landmark 1000 is both evicted and added");
  m.evicted = PackIds(Ids{21, 400, 1003, 5000});
  ExpectEncodeRejects(m, "landmark 1003 is both evicted and added");
  // Evicting the records of removed landmarks is the usual case.
  m.evicted = m.removed;
  EXPECT_NO_THROW(Encode(m));
}

TEST(LocalizationMessages, EncodeRefusesAFailureThatUpdatesTheCache) {
  LandmarkSelection m = ExampleLandmarkSelection(4, 10);
  m.status = "stale map";
  ExpectEncodeRejects(m, "status 'stale map' reports a failure but base_request_id is 5");
  m = FailedSelection();
  m.base_request_id = 3;
  ExpectEncodeRejects(m, "reports a failure but base_request_id is 3");
  m = FailedSelection();
  m.candidate_count = 4;
  m.selected_count = 2;
  ExpectEncodeRejects(m, "reports a failure but selected_count is 2");
  m = FailedSelection();
  m.evicted = PackIds(Ids{4, 9});
  ExpectEncodeRejects(m, "reports a failure but evicted has 2 landmarks");
  m = FailedSelection();
  m.records = ExampleLandmarkRecords(3);
  ExpectEncodeRejects(m, "reports a failure but records has 3 records");
  m = FailedSelection();
  m.removed = PackIds(Ids{4});
  ExpectEncodeRejects(m, "reports a failure but removed has 1 landmarks");
  m = FailedSelection();
  m.candidate_count = 1;
  m.added = PackIds(Ids{4});
  // added <= selected_count comes first: a failure that adds also selects.
  ExpectEncodeRejects(m, "added has 1 landmarks, more than the 0 of selected_count");
  m.selected_count = 1;
  ExpectEncodeRejects(m, "reports a failure but selected_count is 1");
  // A failure may still carry the reference (the candidates exist, nothing was selected).
  m = FailedSelection();
  m.candidate_count = 3;
  m.reference = ExampleLandmarkSet(3);
  EXPECT_NO_THROW(Encode(m));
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
  m = ExampleLocalizationRequest(7);
  m.cache_request_id = 7;
  ExpectEncodeRejects(m, "LocalizationRequest: cache_request_id 7 is not before request_id 7");
  m.cache_request_id = 9;
  ExpectEncodeRejects(m, "cache_request_id 9 is not before request_id 7");
  m.cache_request_id = 6;
  EXPECT_NO_THROW(Encode(m));
  m.cache_request_id = 0;
  m.downlink_budget = std::numeric_limits<std::uint32_t>::max();
  EXPECT_NO_THROW(Encode(m));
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
  request.cache_request_id = request.request_id - 2;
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

  // The cache fields follow observed_landmarks: a cache_request_id that is not before the request.
  bytes = Encode(request);
  Patch<std::uint64_t>(&bytes, request.cache_request_id, request.request_id);
  ExpectDecodeRejects<LocalizationRequest>(bytes, "cache_request_id 72623859790382856 is not");

  LandmarkSelection selection = ExampleLandmarkSelection(3, 3, /*with_reference=*/true);
  bytes = Encode(selection);
  Patch<float>(&bytes, 0.5f, std::numeric_limits<float>::quiet_NaN());  // record 1 at x = 0.5
  ExpectDecodeRejects<LandmarkSelection>(bytes, "records: position of record 1 is not finite");
  bytes = Encode(selection);
  Patch<double>(&bytes, -1.0, kNan);  // reference landmark 1003 is at y = -1
  ExpectDecodeRejects<LandmarkSelection>(bytes, "reference: position of landmark 1003 is not");
  bytes = Encode(selection);
  Patch<std::int64_t>(&bytes, 1006, 1000);
  ExpectDecodeRejects<LandmarkSelection>(bytes, "reference: ids holds landmark 1000 twice");
  {
    // added (1000, 1003, 1006: 0xe8 0x07 0x02 0x02) then deferred_count 2: its last varint cut
    // open. records.ids holds the same bytes, followed by the count of 9 positions instead.
    ASSERT_EQ(selection.added, (Bytes{0xe8, 0x07, 0x02, 0x02}));
    ASSERT_EQ(selection.deferred_count, 2u);
    const Bytes added = {0x04, 0, 0, 0, 0xe8, 0x07, 0x02, 0x02, 0x02, 0, 0, 0};
    bytes = Encode(selection);
    const auto added_at = std::search(bytes.begin(), bytes.end(), added.begin(), added.end());
    ASSERT_NE(added_at, bytes.end());
    *(added_at + 7) = 0x82;
    ExpectDecodeRejects<LandmarkSelection>(bytes,
                                           "LandmarkSelection.added: id 2 (byte 3) is truncated");
  }
  {
    // base_request_id 5 then selected_count 3, after exploration_count 0: a base after the
    // request.
    const Bytes base = {0, 0, 0, 0, 5, 0, 0, 0, 0, 0, 0, 0, 3, 0, 0, 0};
    bytes = Encode(selection);
    const auto base_at = std::search(bytes.begin(), bytes.end(), base.begin(), base.end());
    ASSERT_NE(base_at, bytes.end());
    *(base_at + 4) = 9;
    ExpectDecodeRejects<LandmarkSelection>(bytes, "base_request_id 9 is not before request_id 7");
  }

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
