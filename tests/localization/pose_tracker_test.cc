// The two halves of the localization loop, stepped by hand: the LandmarkSelector (cloud) and the
// PoseTracker (vehicle), on a small synthetic road seen by the simulator's four-fisheye rig.
#include "perennial/localization/pose_tracker.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <memory>
#include <random>
#include <set>

#include "perennial/common/error.h"
#include "perennial/localization/landmark_selector.h"
#include "perennial/sim/simulator.h"

namespace perennial::localization {
namespace {

using geometry::Rigid3d;

constexpr uint32_t kDescriptorBytes = 64;
constexpr int64_t kFrameNs = 80'000'000;  // 12.5 Hz

// Landmarks beside a straight road along x, one rich session whose vertices (every 2 m) observed
// them, and the true poses of a vehicle driving the road at 1 m per frame.
struct World {
  geometry::CameraRig rig = sim::MakeRig(sim::CameraOptions{});
  std::shared_ptr<const map::Map> map;
  std::vector<Eigen::Vector3d> points;
  std::vector<std::vector<uint8_t>> descriptors;
  std::vector<Rigid3d> truth;
};

World MakeWorld(uint64_t seed = 7) {
  World w;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> along(-20.0, 140.0), side(4.0, 20.0), up(0.0, 6.0);
  std::uniform_int_distribution<int> byte(0, 255);
  map::MapData data;
  map::Session session;
  session.id = map::SessionId(1);
  session.name = "day";
  session.start_ns = 0;
  session.end_ns = 1;
  data.sessions.push_back(session);
  for (int i = 0; i <= 60; ++i) {
    map::Vertex v;
    v.id = map::VertexId(i + 1);
    v.session = session.id;
    v.stamp_ns = i;
    v.map_from_body = Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(-10.0 + 2.0 * i, 0.0, 0.0));
    data.vertices.push_back(v);
  }
  std::vector<uint32_t> keypoints_of_vertex(data.vertices.size(), 0);
  for (int i = 0; i < 3000; ++i) {
    const double y = (i % 2 == 0 ? 1.0 : -1.0) * side(rng);
    const Eigen::Vector3d p(along(rng), y, up(rng));
    std::vector<uint8_t> d(kDescriptorBytes);
    for (auto& b : d) b = static_cast<uint8_t>(byte(rng));
    map::Landmark l;
    l.id = map::LandmarkId(i + 1);
    l.position_in_map = p;
    l.descriptor_count = 1;
    l.descriptors = d;
    l.created_by = session.id;
    l.observation_count = 1;
    data.landmarks.push_back(l);
    const auto nearest = static_cast<size_t>(std::clamp(std::lround((p.x() + 10.0) / 2.0), 0L, 60L));
    map::Observation o;
    o.vertex = data.vertices[nearest].id;
    o.landmark = l.id;
    o.camera = map::CameraIndex(0);
    o.keypoint = keypoints_of_vertex[nearest]++;
    data.observations.push_back(o);
    w.points.push_back(p);
    w.descriptors.push_back(std::move(d));
  }
  w.map = std::make_shared<const map::Map>(std::move(data), 3);
  for (int k = 0; k < 40; ++k) {
    const Eigen::Quaterniond yaw(Eigen::AngleAxisd(0.01 * k, Eigen::Vector3d::UnitZ()));
    w.truth.emplace_back(yaw, Eigen::Vector3d(1.0 * k, 0.2 * std::sin(0.1 * k), 0.0));
  }
  return w;
}

// What the rig sees at the true pose of frame k: every landmark within 40 m that projects into an
// image, with 0.3 px of noise and 2 % of its descriptor bits flipped.
msg::FeatureFrame Observe(const World& w, size_t k, bool empty = false) {
  std::mt19937_64 rng(1000 + k);
  std::normal_distribution<double> noise(0.0, 0.3);
  std::bernoulli_distribution flip(0.02);
  msg::FeatureFrame frame;
  frame.header.stamp_ns = static_cast<int64_t>(k) * kFrameNs;
  frame.vehicle_id = "car";
  frame.frame_index = k;
  for (uint32_t c = 0; c < w.rig.size(); ++c) {
    msg::CameraFeatures f;
    f.camera_index = c;
    f.descriptor_bytes = kDescriptorBytes;
    const geometry::RigCamera& camera = w.rig.at(c);
    const Rigid3d camera_from_map = (w.truth[k] * camera.body_from_camera).Inverse();
    for (size_t i = 0; i < w.points.size() && !empty; ++i) {
      const Eigen::Vector3d p = camera_from_map * w.points[i];
      if (p.norm() > 40.0) continue;
      const auto projection = camera.camera.Project(p);
      if (!projection.valid()) continue;
      f.x.push_back(static_cast<float>(projection.pixel.x() + noise(rng)));
      f.y.push_back(static_cast<float>(projection.pixel.y() + noise(rng)));
      for (uint8_t b : w.descriptors[i]) {
        uint8_t mask = 0;
        for (int bit = 0; bit < 8; ++bit) mask |= static_cast<uint8_t>(flip(rng) ? 1 << bit : 0);
        f.descriptors.push_back(static_cast<uint8_t>(b ^ mask));
      }
    }
    frame.cameras.push_back(std::move(f));
  }
  return frame;
}

msg::WheelOdometry Motion(const World& w, size_t k) {
  msg::WheelOdometry m;
  m.start_stamp_ns = static_cast<int64_t>(k - 1) * kFrameNs;
  m.header.stamp_ns = static_cast<int64_t>(k) * kFrameNs;
  const Rigid3d motion = w.truth[k - 1].Inverse() * w.truth[k];
  m.previous_from_current.position = motion.translation;
  m.previous_from_current.orientation = motion.rotation;
  return m;
}

LandmarkSelectorOptions SelectorOptions() {
  LandmarkSelectorOptions o;
  o.ranker.function = RankingFunction::kRank;
  o.ranker.selection.selection_ratio = 0.3;
  return o;
}

class TrackerTest : public ::testing::Test {
 protected:
  World world_ = MakeWorld();
  LandmarkSelector selector_{world_.map, SelectorOptions()};
  Selection Answer(const SelectionRequest& request) { return selector_.Select("car", request); }
  // From the true first pose, frames 0..n-1 without keypoints: each is tracked from the
  // dead-reckoned prior, which follows the (exact) odometry, and lost.
  void LoseFrames(PoseTracker* tracker, size_t n) {
    const World& world = world_;
    tracker->SetInitialPose(world.truth[0]);
    for (size_t k = 0; k < n; ++k) {
      if (k > 0) tracker->AddOdometry(Motion(world, k));
      const SelectionRequest request = tracker->Begin(Observe(world, k, /*empty=*/true));
      EXPECT_EQ(request.purpose, RequestPurpose::kTrack) << k;
      EXPECT_LT((request.prior_map_from_body->translation - world.truth[k].translation).norm(), 1e-9) << k;
      const TrackerStep step = tracker->Continue(Answer(request));
      ASSERT_TRUE(step.result.has_value());
      EXPECT_FALSE(step.result->localized) << k;
    }
    EXPECT_EQ(tracker->lost_in_a_row(), n);
  }
};

// 0.3 px of keypoint noise on hundreds of landmarks 4-40 m away puts the pose within millimetres;
// 2 cm leaves room for the worst frame and still catches a wrong association (metres).
constexpr double kPoseTolerance = 0.02;

TEST_F(TrackerTest, TracksEveryFrameAndFeedsEachSelectionBackWithTheNextRequest) {
  PoseTracker tracker(world_.rig, {});
  tracker.SetInitialPose(world_.truth[0]);
  std::optional<IterationResult> previous;
  for (size_t k = 0; k < 20; ++k) {
    if (k > 0) tracker.AddOdometry(Motion(world_, k));
    const SelectionRequest request = tracker.Begin(Observe(world_, k));
    EXPECT_EQ(request.purpose, RequestPurpose::kTrack);
    ASSERT_TRUE(request.prior_map_from_body.has_value());
    if (previous) {
      EXPECT_EQ(request.feedback_request_id, previous->request_id);
      EXPECT_EQ(request.feedback_map_version, 3);
      EXPECT_EQ(request.observed, previous->observed);
    } else {
      EXPECT_EQ(request.feedback_request_id, 0u);
    }
    const Selection answer = Answer(request);
    const TrackerStep step = tracker.Continue(answer);
    ASSERT_TRUE(step.result.has_value()) << "frame " << k << " asked again";
    const IterationResult& r = *step.result;
    ASSERT_TRUE(r.localized) << "frame " << k << ": " << r.status;
    EXPECT_FALSE(r.relocalization);
    EXPECT_LT((r.map_from_body.translation - world_.truth[k].translation).norm(), kPoseTolerance) << "frame " << k;
    EXPECT_EQ(r.map_version, 3);
    EXPECT_EQ(r.selected, answer.landmarks.size());
    // O_k is a subset of S_k, named by id.
    const std::set<map::LandmarkId> sent(answer.landmarks.ids.begin(), answer.landmarks.ids.end());
    for (const map::LandmarkId id : r.observed) EXPECT_TRUE(sent.count(id)) << id.value();
    EXPECT_GE(r.inliers, 10u);
    previous = r;
  }
  EXPECT_EQ(selector_.Stats("car")->feedback_applied, 19u);
  EXPECT_EQ(selector_.Stats("car")->feedback_dropped, 0u);
}

TEST_F(TrackerTest, AFailedTrackIsRetriedAsARelocalizationAroundThePrior) {
  PoseTracker tracker(world_.rig, {});
  // A fix 4 m and 50 degrees off: every landmark projects far outside the 15 px matching radius
  // (4 m alone is not enough: the distant landmarks ahead and behind still match).
  tracker.SetInitialPose(Rigid3d(world_.truth[0].rotation * Eigen::Quaterniond(Eigen::AngleAxisd(0.87, Eigen::Vector3d::UnitZ())),
                                 world_.truth[0].translation + Eigen::Vector3d(0, 4, 0)));
  const SelectionRequest track = tracker.Begin(Observe(world_, 0));
  ASSERT_EQ(track.purpose, RequestPurpose::kTrack);
  const Selection tracked = Answer(track);
  const TrackerStep first = tracker.Continue(tracked);
  ASSERT_TRUE(first.request.has_value());
  EXPECT_FALSE(first.result.has_value());
  EXPECT_EQ(first.request->purpose, RequestPurpose::kRelocalize);
  EXPECT_EQ(first.request->frame_index, 0u);
  // The failed track's feedback (nothing observed) travels with the retry.
  EXPECT_EQ(first.request->feedback_request_id, track.request_id);
  EXPECT_TRUE(first.request->observed.empty());
  const Selection relocalization = Answer(*first.request);
  // Every landmark within 60 m, not a selection of those within 30 m.
  EXPECT_GT(relocalization.landmarks.size(), tracked.landmarks.size());
  const TrackerStep second = tracker.Continue(relocalization);
  ASSERT_TRUE(second.result.has_value());
  EXPECT_TRUE(second.result->localized) << second.result->status;
  EXPECT_TRUE(second.result->relocalization);
  EXPECT_LT((second.result->map_from_body.translation - world_.truth[0].translation).norm(), kPoseTolerance);
  EXPECT_EQ(tracker.lost_in_a_row(), 0u);
}

TEST_F(TrackerTest, WithoutAFixTheFirstFrameRelocalizesAgainstTheWholeMap) {
  PoseTracker tracker(world_.rig, {});
  const SelectionRequest request = tracker.Begin(Observe(world_, 5));
  EXPECT_EQ(request.purpose, RequestPurpose::kRelocalize);
  EXPECT_FALSE(request.prior_map_from_body.has_value());
  const Selection answer = Answer(request);
  EXPECT_EQ(answer.landmarks.size(), world_.map->landmarks().size());
  const TrackerStep step = tracker.Continue(answer);
  ASSERT_TRUE(step.result.has_value());
  EXPECT_TRUE(step.result->localized) << step.result->status;
  EXPECT_LT((step.result->map_from_body.translation - world_.truth[5].translation).norm(), kPoseTolerance);
}

// A GNSS fix metres off and no pose: the first frame is relocalized around the fix (the landmarks
// within the relocalization radius of it, not the whole map).
TEST_F(TrackerTest, WithAGnssFixTheFirstFrameRelocalizesAroundIt) {
  PoseTracker tracker(world_.rig, {});
  const Eigen::Vector3d fix = world_.truth[5].translation + Eigen::Vector3d(1.5, -1.0, 0.0);
  tracker.AddPositionFix(5 * kFrameNs - 100'000'000, fix);
  const SelectionRequest request = tracker.Begin(Observe(world_, 5));
  EXPECT_EQ(request.purpose, RequestPurpose::kRelocalize);
  ASSERT_TRUE(request.prior_map_from_body.has_value());
  EXPECT_EQ(request.prior_map_from_body->translation, fix);
  const Selection answer = Answer(request);
  EXPECT_LT(answer.landmarks.size(), world_.map->landmarks().size());  // the world spans 160 m
  const TrackerStep step = tracker.Continue(answer);
  ASSERT_TRUE(step.result.has_value());
  EXPECT_TRUE(step.result->localized) << step.result->status;
  EXPECT_LT((step.result->map_from_body.translation - world_.truth[5].translation).norm(), kPoseTolerance);

  // A fix older than gnss_max_age_s (an outage since) centres nothing: the whole map.
  PoseTracker stale(world_.rig, {});
  stale.AddPositionFix(5 * kFrameNs - 2'000'000'000, fix);
  const SelectionRequest whole = stale.Begin(Observe(world_, 5));
  EXPECT_EQ(whole.purpose, RequestPurpose::kRelocalize);
  EXPECT_FALSE(whole.prior_map_from_body.has_value());
  EXPECT_THROW(stale.AddPositionFix(0, Eigen::Vector3d(std::nan(""), 0.0, 0.0)), InputError);
}

// A pose that a fresh fix contradicts by more than the gate (5 sigma of the receiver plus the
// odometry's motion between the stamps) is refused, the tracking solve's and then the
// relocalization's around the same prior, and
// its observations are not fed back; with a fix that agrees the next frame localizes.
TEST_F(TrackerTest, APoseTheGnssFixContradictsIsRefused) {
  PoseTracker tracker(world_.rig, {});
  tracker.SetInitialPose(world_.truth[0]);
  ASSERT_TRUE(tracker.Run(Observe(world_, 0), [&](const SelectionRequest& r) { return Answer(r); }).localized);
  tracker.AddOdometry(Motion(world_, 1));
  // 20 m off: a receiver 1.6 m sigma is not, a pose on a sibling facade a street away may be.
  tracker.AddPositionFix(kFrameNs, world_.truth[1].translation + Eigen::Vector3d(0.0, 20.0, 0.0));
  const IterationResult refused = tracker.Run(Observe(world_, 1), [&](const SelectionRequest& r) { return Answer(r); });
  EXPECT_FALSE(refused.localized);
  EXPECT_EQ(refused.status.rfind("gnss-disagrees", 0), 0u) << refused.status;
  EXPECT_TRUE(refused.observed.empty());
  EXPECT_EQ(tracker.lost_in_a_row(), 1u);

  tracker.AddOdometry(Motion(world_, 2));
  tracker.AddPositionFix(2 * kFrameNs, world_.truth[2].translation + Eigen::Vector3d(2.0, -1.0, 0.0));
  const SelectionRequest request = tracker.Begin(Observe(world_, 2));
  EXPECT_TRUE(request.observed.empty());  // nothing of the refused frame is fed back
  const TrackerStep step = tracker.Continue(Answer(request));
  ASSERT_TRUE(step.result.has_value());
  EXPECT_TRUE(step.result->localized) << step.result->status;
  EXPECT_LT((step.result->map_from_body.translation - world_.truth[2].translation).norm(), kPoseTolerance);
}

TEST_F(TrackerTest, DeadReckonsWhileLostAndRelocalizesAfterThreeLostFrames) {
  PoseTrackerOptions options;
  options.relocalize_on_failure = false;  // count the lost frames one by one
  options.relocalize_after_lost = 3;
  PoseTracker tracker(world_.rig, options);
  LoseFrames(&tracker, 3);
  tracker.AddOdometry(Motion(world_, 3));
  const SelectionRequest request = tracker.Begin(Observe(world_, 3));
  EXPECT_EQ(request.purpose, RequestPurpose::kRelocalize);
  const TrackerStep step = tracker.Continue(Answer(request));
  ASSERT_TRUE(step.result.has_value());
  EXPECT_TRUE(step.result->localized);
  EXPECT_TRUE(step.result->relocalization);
  EXPECT_EQ(tracker.lost_in_a_row(), 0u);
}

// By default the tracker never gives up its dead-reckoned prior: however long it was lost, the
// next frame is tracked from it first (a failure would go on to a relocalization).
TEST_F(TrackerTest, ByDefaultALostTrackerKeepsTrackingFromItsDeadReckonedPrior) {
  PoseTrackerOptions options;
  options.relocalize_on_failure = false;
  ASSERT_EQ(options.relocalize_after_lost, 0u);
  PoseTracker tracker(world_.rig, options);
  LoseFrames(&tracker, 5);
  tracker.AddOdometry(Motion(world_, 5));
  const SelectionRequest request = tracker.Begin(Observe(world_, 5));
  EXPECT_EQ(request.purpose, RequestPurpose::kTrack);
  const TrackerStep step = tracker.Continue(Answer(request));
  ASSERT_TRUE(step.result.has_value());
  EXPECT_TRUE(step.result->localized) << step.result->status;
  EXPECT_FALSE(step.result->relocalization);
  EXPECT_LT((step.result->map_from_body.translation - world_.truth[5].translation).norm(), kPoseTolerance);
  EXPECT_EQ(tracker.lost_in_a_row(), 0u);
}

TEST_F(TrackerTest, AnAbandonedIterationCountsAsLostAndKeepsThePrior) {
  PoseTracker tracker(world_.rig, {});
  tracker.SetInitialPose(world_.truth[0]);
  const SelectionRequest request = tracker.Begin(Observe(world_, 0));
  const IterationResult r = tracker.Abandon("no selection within 200 ms");
  EXPECT_FALSE(r.localized);
  EXPECT_EQ(r.status, "no selection within 200 ms");
  EXPECT_FALSE(tracker.iteration_open());
  EXPECT_EQ(tracker.lost_in_a_row(), 1u);
  ASSERT_TRUE(tracker.last_pose().has_value());
  EXPECT_LT((tracker.last_pose()->translation - request.prior_map_from_body->translation).norm(), 1e-12);
  EXPECT_THROW(tracker.Abandon("again"), InputError);
}

TEST_F(TrackerTest, RejectsAnswersThatDoNotFitAndKeepsTheIterationOpen) {
  PoseTracker tracker(world_.rig, {});
  tracker.SetInitialPose(world_.truth[0]);
  const SelectionRequest request = tracker.Begin(Observe(world_, 0));
  EXPECT_THROW(tracker.Begin(Observe(world_, 1)), InputError);  // one iteration at a time
  Selection answer = Answer(request);
  Selection wrong_request = answer;
  wrong_request.request_id += 7;
  EXPECT_THROW(tracker.Continue(wrong_request), InputError);
  Selection short_positions = answer;
  short_positions.landmarks.positions.pop_back();
  EXPECT_THROW(tracker.Continue(short_positions), InputError);
  Selection nan_position = answer;
  nan_position.landmarks.positions[0].x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(tracker.Continue(nan_position), InputError);
  Selection other_descriptors = answer;
  other_descriptors.landmarks.descriptor_bytes = 32;
  other_descriptors.landmarks.descriptors.resize(answer.landmarks.size() * 32);
  EXPECT_THROW(tracker.Continue(other_descriptors), InputError);
  EXPECT_TRUE(tracker.iteration_open());
  const TrackerStep step = tracker.Continue(answer);
  ASSERT_TRUE(step.result.has_value());
  EXPECT_TRUE(step.result->localized);
}

TEST_F(TrackerTest, RejectsFramesOutsideTheRigOrOutOfOrder) {
  PoseTracker tracker(world_.rig, {});
  tracker.SetInitialPose(world_.truth[0]);
  msg::FeatureFrame frame = Observe(world_, 1);
  frame.cameras[0].camera_index = 9;
  EXPECT_THROW(tracker.Begin(frame), InputError);
  EXPECT_FALSE(tracker.iteration_open());
  tracker.Run(Observe(world_, 1), [&](const SelectionRequest& r) { return Answer(r); });
  EXPECT_THROW(tracker.Begin(Observe(world_, 1)), InputError);  // the same stamp again
  EXPECT_THROW(tracker.SetInitialPose(Rigid3d(Eigen::Quaterniond::Identity(),
                                              Eigen::Vector3d(std::numeric_limits<double>::infinity(), 0, 0))),
               InputError);
}

TEST_F(TrackerTest, TheSameInputsGiveTheSamePosesBitForBit) {
  const auto run = [&] {
    LandmarkSelector selector(world_.map, SelectorOptions());
    PoseTracker tracker(world_.rig, {});
    tracker.SetInitialPose(world_.truth[0]);
    std::vector<Rigid3d> poses;
    for (size_t k = 0; k < 8; ++k) {
      if (k > 0) tracker.AddOdometry(Motion(world_, k));
      poses.push_back(tracker.Run(Observe(world_, k), [&](const SelectionRequest& r) {
        return selector.Select("car", r);
      }).map_from_body);
    }
    return poses;
  };
  const std::vector<Rigid3d> a = run(), b = run();
  for (size_t k = 0; k < a.size(); ++k) {
    EXPECT_EQ(a[k].translation, b[k].translation);
    EXPECT_EQ(a[k].rotation.coeffs(), b[k].rotation.coeffs());
  }
}

// ---- the selector on its own ---------------------------------------------------------------

SelectionRequest Track(uint64_t id, const Rigid3d& prior) {
  SelectionRequest r;
  r.request_id = id;
  r.purpose = RequestPurpose::kTrack;
  r.prior_map_from_body = prior;
  return r;
}

TEST_F(TrackerTest, SelectorNamesLandmarksByIdAndSelectsTheRatioOfTheCandidates) {
  const Selection s = Answer(Track(1, world_.truth[10]));
  ASSERT_TRUE(s.ok()) << s.status;
  EXPECT_EQ(s.map_version, 3);
  EXPECT_EQ(s.landmarks.size(), SelectionSize(s.candidates, SelectorOptions().ranker.selection));
  EXPECT_TRUE(s.reference.empty());
  for (size_t i = 0; i < s.landmarks.size(); ++i) {
    const map::Landmark* l = world_.map->FindLandmark(s.landmarks.ids[i]);
    ASSERT_NE(l, nullptr);
    EXPECT_EQ(s.landmarks.positions[i], l->position_in_map);
    EXPECT_TRUE(std::equal(l->descriptors.begin(), l->descriptors.end(),
                           s.landmarks.descriptors.begin() + static_cast<std::ptrdiff_t>(i * kDescriptorBytes)));
  }
  SelectionRequest with_reference = Track(2, world_.truth[10]);
  with_reference.with_reference = true;
  EXPECT_EQ(Answer(with_reference).reference.size(), s.candidates);
  // Far from the road: no candidate, a status rather than an error.
  const Selection none = Answer(Track(3, Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0, 500, 0))));
  EXPECT_FALSE(none.ok());
  EXPECT_EQ(none.candidates, 0u);
}

TEST_F(TrackerTest, SelectorRefusesMalformedRequestsAndKeepsItsState) {
  EXPECT_THROW(Answer(Track(0, world_.truth[0])), InputError);
  SelectionRequest no_prior = Track(1, world_.truth[0]);
  no_prior.prior_map_from_body.reset();
  EXPECT_THROW(Answer(no_prior), InputError);
  EXPECT_THROW(Answer(Track(1, Rigid3d(Eigen::Quaterniond::Identity(),
                                       Eigen::Vector3d(std::numeric_limits<double>::quiet_NaN(), 0, 0)))),
               InputError);
  EXPECT_THROW(selector_.Select("", Track(1, world_.truth[0])), InputError);
  const Selection first = Answer(Track(5, world_.truth[0]));
  EXPECT_THROW(Answer(Track(5, world_.truth[0])), InputError);  // ids must increase
  // Feedback naming a landmark the selection did not hold: refused, and the state is unchanged,
  // so the right feedback is still applied afterwards.
  SelectionRequest bad = Track(6, world_.truth[1]);
  bad.feedback_request_id = 5;
  bad.feedback_map_version = 3;
  std::set<map::LandmarkId> sent(first.landmarks.ids.begin(), first.landmarks.ids.end());
  map::LandmarkId outside(1);
  while (sent.count(outside)) outside = map::LandmarkId(outside.value() + 1);
  bad.observed = {outside};
  EXPECT_THROW(Answer(bad), InputError);
  SelectionRequest twice = Track(6, world_.truth[1]);
  twice.feedback_request_id = 5;
  twice.feedback_map_version = 3;
  twice.observed = {first.landmarks.ids[0], first.landmarks.ids[0]};
  EXPECT_THROW(Answer(twice), InputError);
  SelectionRequest good = Track(6, world_.truth[1]);
  good.feedback_request_id = 5;
  good.feedback_map_version = 3;
  good.observed = {first.landmarks.ids[0]};
  EXPECT_NO_THROW(Answer(good));
  EXPECT_EQ(selector_.Stats("car")->feedback_applied, 1u);
  EXPECT_EQ(selector_.Stats("car")->requests, 2u);
}

TEST_F(TrackerTest, SelectorDropsFeedbackOfAnotherSelectionOrAnOlderMapVersion) {
  Answer(Track(1, world_.truth[0]));
  SelectionRequest stale = Track(2, world_.truth[1]);
  stale.feedback_request_id = 1;
  stale.observed = {};
  Answer(Track(3, world_.truth[0]));  // selection 1 is no longer the last one
  stale.request_id = 4;
  Answer(stale);
  EXPECT_EQ(selector_.Stats("car")->feedback_dropped, 1u);

  // A new map version: the classes are rebuilt and feedback of the old version's selection dropped.
  map::MapData grown = world_.map->data();
  map::Session dusk = grown.sessions[0];
  dusk.id = map::SessionId(2);
  dusk.name = "dusk";
  dusk.kind = map::SessionKind::kObservation;
  grown.sessions.push_back(dusk);
  grown.marks.push_back({grown.landmarks[0].id, dusk.id, 1});
  const auto next = std::make_shared<const map::Map>(std::move(grown), 4);
  SelectionRequest after = Track(6, world_.truth[0]);
  Answer(Track(5, world_.truth[0]));
  selector_.SetMap(next);
  after.feedback_request_id = 5;
  const Selection s = Answer(after);
  EXPECT_EQ(s.map_version, 4);
  EXPECT_EQ(selector_.Stats("car")->feedback_dropped, 2u);
  EXPECT_EQ(selector_.Vehicles(), std::vector<std::string>{"car"});
  selector_.ForgetVehicle("car");
  EXPECT_EQ(selector_.Stats("car"), nullptr);
}

}  // namespace
}  // namespace perennial::localization
