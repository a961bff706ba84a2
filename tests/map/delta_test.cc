// Map deltas: ApplyDelta(base, Diff(base, next)) == next on synthetic maps from a real store after
// each kind of change (a rich session, an observation session, a removal, re-posing), through the
// encoded bytes; a replica following a chain of versions; the refusals of ApplyDelta; the fuzz
// property; and the size of a delta against a snapshot.
#include "perennial/map/delta.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstdio>

#include "payload_testing.h"
#include "perennial/common/error.h"
#include "perennial/map/snapshot.h"
#include "perennial/testing/data.h"

namespace perennial::map {
namespace {

using payload_test::InputErrorOf;
using payload_test::SyntheticStore;

// Diffs, sends the delta through its bytes and applies it: the result must be next, exactly.
MapDelta ExpectDeltaLeadsTo(const Map& base, const Map& next) {
  const MapDelta delta = Diff(base, next);
  const MapDelta decoded = DecodeDelta(EncodeDelta(delta));
  EXPECT_TRUE(decoded == delta);
  MapVersion version = -1;
  const MapData applied = ApplyDelta(base.data(), base.version(), decoded, &version);
  EXPECT_EQ(version, next.version());
  EXPECT_TRUE(applied == next.data());
  return delta;
}

class DeltaTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = perennial::testing::TempDir("delta");
    SyntheticMapOptions o;
    o.num_rich_sessions = 4;
    o.num_observation_sessions = 2;
    o.num_vertices = 400;
    o.num_landmarks = 4000;
    store_ = std::make_unique<SyntheticStore>(dir_ / "map.db", o);
    for (uint32_t k = 0; k < 3; ++k) store_->AddRich(k);
  }
  void TearDown() override {
    store_.reset();
    if (!HasFailure()) std::filesystem::remove_all(dir_);
  }

  std::filesystem::path dir_;
  std::unique_ptr<SyntheticStore> store_;
};

TEST_F(DeltaTest, AfterARichSession) {
  const Map base = store_->Load();
  store_->AddRich(3);
  const Map next = store_->Load();
  const MapDelta d = ExpectDeltaLeadsTo(base, next);
  EXPECT_EQ(d.base_version, base.version());
  EXPECT_EQ(d.next_version, base.version() + 1);
  EXPECT_EQ(d.added.sessions.size(), 1u);
  EXPECT_EQ(d.added.vertices.size(), next.vertices().size() - base.vertices().size());
  EXPECT_EQ(d.added.landmarks.size(), next.landmarks().size() - base.landmarks().size());
  EXPECT_EQ(d.added.observations.size(), next.observations().size() - base.observations().size());
  // The landmarks the session re-observes gain observations: changed, with their new count.
  EXPECT_FALSE(d.changed.landmarks.empty());
  for (const Landmark& l : d.changed.landmarks) {
    EXPECT_GT(l.observation_count, base.FindLandmark(l.id)->observation_count);
  }
  EXPECT_TRUE(d.changed.sessions.empty() && d.changed.vertices.empty());
  EXPECT_TRUE(d.removed == RemovedRecords{});
}

TEST_F(DeltaTest, AfterAnObservationSession) {
  store_->AddRich(3);
  const Map base = store_->Load();
  store_->AddObservation(0);
  const Map next = store_->Load();
  const MapDelta d = ExpectDeltaLeadsTo(base, next);
  EXPECT_EQ(d.added.sessions.size(), 1u);
  EXPECT_EQ(d.added.marks.size(), next.marks().size());
  EXPECT_TRUE(d.added.vertices.empty() && d.added.landmarks.empty() &&
              d.added.observations.empty());
  EXPECT_TRUE(d.changed == MapData{});
  EXPECT_TRUE(d.removed == RemovedRecords{});
}

TEST_F(DeltaTest, AfterRemovingLandmarks) {
  store_->AddRich(3);
  store_->AddObservation(0);
  const Map base = store_->Load();
  std::set<LandmarkId> removed;
  for (size_t i = 0; i < base.landmarks().size(); i += 5) removed.insert(base.landmarks()[i].id);
  store_->store().RemoveLandmarks(removed, "every fifth");
  const Map next = store_->Load();
  const MapDelta d = ExpectDeltaLeadsTo(base, next);
  EXPECT_EQ(d.removed.landmarks, std::vector<LandmarkId>(removed.begin(), removed.end()));
  EXPECT_EQ(d.removed.observations.size(), base.observations().size() - next.observations().size());
  EXPECT_EQ(d.removed.marks.size(), base.marks().size() - next.marks().size());
  EXPECT_GT(d.removed.marks.size(), 0u);
  EXPECT_TRUE(d.added == MapData{});
  EXPECT_TRUE(d.changed == MapData{});
}

// Re-posing (a map optimization: vertices and landmarks move), a recounted mark, a re-measured
// keypoint and new conditions: records whose ids stay and whose content changes.
TEST_F(DeltaTest, AfterReposing) {
  store_->AddRich(3);
  store_->AddObservation(0);
  const Map base = store_->Load();
  MapData data = base.data();
  const SessionId moved = data.sessions[2].id;
  const Pose correction(Eigen::Quaterniond(Eigen::AngleAxisd(0.002, Eigen::Vector3d::UnitZ())),
                        Eigen::Vector3d(0.05, -0.02, 0.01));
  size_t vertices = 0;
  size_t landmarks = 0;
  for (Vertex& v : data.vertices) {
    if (v.session != moved) continue;
    v.map_from_body = (correction * v.map_from_body).Normalized();
    ++vertices;
  }
  for (Landmark& l : data.landmarks) {
    if (l.created_by != moved) continue;
    l.position_in_map = correction * l.position_in_map;
    ++landmarks;
  }
  data.sessions[0].conditions["weather"] = "snow";
  data.marks[10].count += 2;
  data.observations[20].x += 0.5f;
  const Map next(data, base.version() + 1);
  const MapDelta d = ExpectDeltaLeadsTo(base, next);
  EXPECT_EQ(d.changed.vertices.size(), vertices);
  EXPECT_EQ(d.changed.landmarks.size(), landmarks);
  EXPECT_EQ(d.changed.sessions.size(), 1u);
  EXPECT_EQ(d.changed.marks.size(), 1u);
  EXPECT_EQ(d.changed.observations.size(), 1u);
  EXPECT_TRUE(d.added == MapData{});
  EXPECT_TRUE(d.removed == RemovedRecords{});
}

// A replica follows the store version by version on deltas alone.
TEST_F(DeltaTest, ReplicaFollowsAChainOfVersions) {
  Map previous = store_->Load();
  MapData replica = previous.data();
  MapVersion replica_version = previous.version();
  const auto step = [&] {
    const Map current = store_->Load();
    const std::string bytes = EncodeDelta(Diff(previous, current));
    replica = ApplyDelta(replica, replica_version, DecodeDelta(bytes), &replica_version);
    EXPECT_EQ(replica_version, current.version());
    EXPECT_TRUE(replica == current.data());
    previous = current;
  };
  store_->AddRich(3);
  step();
  store_->AddObservation(0);
  step();
  store_->AddObservation(1);
  step();
  store_->store().RemoveLandmarks({previous.landmarks()[3].id, previous.landmarks()[9].id}, "two");
  step();
}

TEST_F(DeltaTest, RecordOrderDoesNotMatterToDiff) {
  const Map base = store_->Load();
  store_->AddRich(3);
  const Map next = store_->Load();
  const auto reversed = [](const Map& m) {
    MapData d = m.data();
    std::reverse(d.vertices.begin(), d.vertices.end());
    std::reverse(d.landmarks.begin(), d.landmarks.end());
    std::reverse(d.observations.begin(), d.observations.end());
    return Map(std::move(d), m.version());
  };
  EXPECT_TRUE(Diff(reversed(base), reversed(next)) == Diff(base, next));
  EXPECT_TRUE(Diff(next, next).empty());
  EXPECT_FALSE(Diff(base, next).empty());
}

TEST_F(DeltaTest, ApplyDeltaRefusesWhatDoesNotFit) {
  store_->AddRich(3);
  const Map base = store_->Load();
  store_->AddObservation(0);
  const Map next = store_->Load();
  const MapDelta good = Diff(base, next);
  const auto error = [&](const MapDelta& d, MapVersion at) {
    return InputErrorOf([&] { ApplyDelta(base.data(), at, d, nullptr); });
  };
  EXPECT_EQ(error(good, base.version() - 1), "delta from version 4 applied to version 3");
  const LandmarkId l0 = base.landmarks()[0].id;
  const std::string at = ", which version 4 ";
  MapDelta d = good;
  d.added.landmarks.push_back(base.landmarks()[0]);
  EXPECT_EQ(error(d, 4),
            "map delta: adds landmark " + std::to_string(l0.value()) + at + "already holds");
  d = good;
  d.removed.vertices.push_back(VertexId(999999));
  EXPECT_EQ(error(d, 4), "map delta: removes vertex 999999" + at + "does not hold");
  d = good;
  d.changed.sessions.push_back(next.sessions().back());
  EXPECT_NE(error(d, 4).find("map delta: changes session"), std::string::npos);
  d = good;
  d.removed.landmarks = {l0, l0};
  EXPECT_EQ(error(d, 4), "map delta: removes landmark " + std::to_string(l0.value()) + " twice");
  d = good;
  d.removed.landmarks = {l0};
  d.changed.landmarks = {base.landmarks()[0]};
  EXPECT_EQ(error(d, 4),
            "map delta: both changes and removes landmark " + std::to_string(l0.value()));
  // Consistent per kind, inconsistent as a map: a landmark removed without its observations.
  d = good;
  d.removed.landmarks = {l0};
  const std::string broken = error(d, 4);
  EXPECT_EQ(broken.rfind("map delta from version 4 to 5: map invariant violated: ", 0), 0u)
      << broken;
  EXPECT_NE(broken.find("references missing landmark " + std::to_string(l0.value())),
            std::string::npos)
      << broken;
}

TEST_F(DeltaTest, DecodeRefusesOtherPayloads) {
  const Map base = store_->Load();
  EXPECT_EQ(InputErrorOf([&] { DecodeDelta(EncodeSnapshot(base)); }),
            "map delta: the payload is a map snapshot, not a map delta");
}

TEST_F(DeltaTest, CutOrDamagedBytesAreRefused) {
  const Map base = store_->Load();
  MapData data = base.data();
  data.vertices[3].map_from_body.translation.x() += 1.0;
  data.landmarks.pop_back();
  data.sessions[1].conditions["daylight"] = "dusk";
  const Map next(data, base.version() + 1);
  const MapDelta delta = Diff(base, next);
  const auto resealed = payload_test::ExpectCorruptionRejected(
      EncodeDelta(delta), [](std::string_view b) { DecodeDelta(b); });
  EXPECT_GT(resealed.refused, 0u);
}

// The point of deltas: one observation session on a map of realistic size (a fifth of the
// paper's: 70k landmarks, 1M observations) as a delta against the whole snapshot. Logged, not
// asserted beyond "much smaller".
TEST(DeltaSizeTest, ObservationSessionDeltaAgainstSnapshot) {
  const auto dir = perennial::testing::TempDir("delta_size");
  SyntheticMapOptions o;
  o.num_rich_sessions = 3;
  o.num_observation_sessions = 2;
  o.num_vertices = 2000;
  o.num_landmarks = 70000;
  {
    SyntheticStore s(dir / "map.db", o);
    for (uint32_t k = 0; k < o.num_rich_sessions; ++k) s.AddRich(k);
    s.AddObservation(0);
    const Map base = s.Load();
    s.AddObservation(1);
    const Map next = s.Load();
    using Clock = std::chrono::steady_clock;
    const auto t0 = Clock::now();
    const std::string snapshot = EncodeSnapshot(next);
    const auto t1 = Clock::now();
    const std::string delta = EncodeDelta(Diff(base, next));
    const auto t2 = Clock::now();
    MapVersion v = 0;
    const MapData decoded = DecodeSnapshot(snapshot, &v);
    const auto t3 = Clock::now();
    EXPECT_TRUE(decoded == next.data());
    EXPECT_LT(delta.size() * 20, snapshot.size());
    const auto ms = [](auto d) { return std::chrono::duration<double, std::milli>(d).count(); };
    std::printf(
        "[ sizes ] map: %zu landmarks, %zu vertices, %zu observations, %zu marks; one observation "
        "session of %zu marks\n"
        "[ sizes ] snapshot %zu bytes (%.1f per landmark; encode %.0f ms, decode+check %.0f ms), "
        "delta %zu bytes (diff+encode %.0f ms): %.2f %% of the snapshot\n",
        next.landmarks().size(), next.vertices().size(), next.observations().size(),
        next.marks().size(), next.marks().size() - base.marks().size(), snapshot.size(),
        static_cast<double>(snapshot.size()) / static_cast<double>(next.landmarks().size()),
        ms(t1 - t0), ms(t3 - t2), delta.size(), ms(t2 - t1),
        100.0 * static_cast<double>(delta.size()) / static_cast<double>(snapshot.size()));
  }
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace perennial::map
