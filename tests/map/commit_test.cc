// Commits: exact round trips of the three kinds of change, the strict decoder, the fuzz property,
// and ApplyCommit on a real store file: applied at the base version; stale rich sessions and
// removals refused; stale observation sessions applied unless a landmark they mark is gone; a
// refused commit leaves the file as it was.
#include "perennial/map/commit.h"

#include <gtest/gtest.h>

#include <fstream>
#include <iterator>
#include <limits>

#include "payload_testing.h"
#include "perennial/common/error.h"
#include "perennial/map/snapshot.h"
#include "perennial/testing/data.h"

namespace perennial::map {
namespace {

namespace fs = std::filesystem;
using payload_test::InputErrorOf;
using payload_test::SyntheticStore;

void ExpectSameSession(const SessionInfo& a, const SessionInfo& b) {
  EXPECT_EQ(a.name, b.name);
  EXPECT_EQ(a.start_ns, b.start_ns);
  EXPECT_EQ(a.end_ns, b.end_ns);
  EXPECT_EQ(a.conditions, b.conditions);
  EXPECT_EQ(a.decision, b.decision);
}

void ExpectSame(const RichSessionInput& a, const RichSessionInput& b) {
  ExpectSameSession(a.session, b.session);
  ASSERT_EQ(a.vertices.size(), b.vertices.size());
  for (size_t i = 0; i < a.vertices.size(); ++i) {
    EXPECT_EQ(a.vertices[i].stamp_ns, b.vertices[i].stamp_ns);
    EXPECT_EQ(a.vertices[i].map_from_body.rotation.coeffs(),
              b.vertices[i].map_from_body.rotation.coeffs());
    EXPECT_EQ(a.vertices[i].map_from_body.translation, b.vertices[i].map_from_body.translation);
  }
  ASSERT_EQ(a.landmarks.size(), b.landmarks.size());
  for (size_t i = 0; i < a.landmarks.size(); ++i) {
    EXPECT_EQ(a.landmarks[i].position_in_map, b.landmarks[i].position_in_map);
    EXPECT_EQ(a.landmarks[i].descriptor_count, b.landmarks[i].descriptor_count);
    EXPECT_EQ(a.landmarks[i].descriptors, b.landmarks[i].descriptors);
  }
  ASSERT_EQ(a.observations.size(), b.observations.size());
  for (size_t i = 0; i < a.observations.size(); ++i) {
    const NewObservation& x = a.observations[i];
    const NewObservation& y = b.observations[i];
    EXPECT_EQ(std::tie(x.vertex, x.camera, x.keypoint, x.x, x.y),
              std::tie(y.vertex, y.camera, y.keypoint, y.x, y.y));
    ASSERT_EQ(x.landmark.is_new(), y.landmark.is_new());
    if (x.landmark.is_new()) {
      EXPECT_EQ(x.landmark.new_index(), y.landmark.new_index());
    } else {
      EXPECT_EQ(x.landmark.existing_id(), y.landmark.existing_id());
    }
  }
}

class CommitTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = perennial::testing::TempDir("commit");
    path_ = dir_ / "map.db";
    SyntheticMapOptions o;
    o.num_rich_sessions = 3;
    o.num_vertices = 90;
    o.num_landmarks = 900;
    store_ = std::make_unique<SyntheticStore>(path_, o);
    store_->AddRich(0);
    store_->AddRich(1);
  }
  void TearDown() override {
    store_.reset();
    if (!HasFailure()) fs::remove_all(dir_);
  }

  MapStore& store() { return store_->store(); }
  MapVersion version() { return store().version(); }
  // Rich session 2 of the generator: new landmarks, and re-observations of sessions 0 and 1.
  Commit Rich(MapVersion base) { return {base, store_->generator().RichSession(2)}; }
  // Marks on the landmarks at positions [first, first + n) of the current map.
  Commit Observation(MapVersion base, size_t first, size_t n) {
    const Map map = store_->Load();
    ObservationSessionInput in;
    in.session = {"localized at dusk", 100, 200, {{"daylight", "dusk"}}, R"({"rms_m": 0.04})"};
    for (size_t i = first; i < first + n; ++i)
      in.marks.push_back({map.landmarks()[i].id, 1 + uint32_t(i % 3)});
    return {base, in};
  }
  Commit Removal(MapVersion base, size_t first, size_t n) {
    const Map map = store_->Load();
    map::Removal r{{}, "summarization test"};
    for (size_t i = first; i < first + n; ++i) r.landmarks.push_back(map.landmarks()[i].id);
    return {base, r};
  }
  // Applies a commit as the map store receives it: through its bytes.
  CommitOutcome Apply(const Commit& c) {
    return ApplyCommit(store(), DecodeCommit(EncodeCommit(c)));
  }

  // What a refused commit must not change.
  struct FileState {
    MapVersion version;
    size_t versions;
    MapData data;
    std::string db;
    std::string wal;
    bool operator==(const FileState&) const = default;
  };
  FileState State() {
    const auto bytes = [](const fs::path& p) {
      std::ifstream in(p, std::ios::binary);
      return std::string(std::istreambuf_iterator<char>(in), {});
    };
    return {version(), store().Versions().size(), store_->Load().data(), bytes(path_),
            bytes(path_.string() + "-wal")};
  }

  fs::path dir_;
  fs::path path_;
  std::unique_ptr<SyntheticStore> store_;
};

TEST_F(CommitTest, RoundTripsAreExact) {
  const Commit rich = Rich(7);
  const Commit back = DecodeCommit(EncodeCommit(rich));
  EXPECT_EQ(back.base_version, 7);
  ASSERT_TRUE(std::holds_alternative<RichSessionInput>(back.change));
  const auto& in = std::get<RichSessionInput>(rich.change);
  const auto& out = std::get<RichSessionInput>(back.change);
  size_t existing = 0;
  for (const NewObservation& o : in.observations) existing += !o.landmark.is_new();
  EXPECT_GT(existing, 0u);  // both kinds of landmark reference are covered
  ExpectSame(in, out);
  EXPECT_EQ(EncodeCommit(back), EncodeCommit(rich));

  const Commit obs = Observation(3, 5, 40);
  const Commit obs_back = DecodeCommit(EncodeCommit(obs));
  EXPECT_EQ(obs_back.base_version, 3);
  const auto& marks_in = std::get<ObservationSessionInput>(obs.change);
  const auto& marks_out = std::get<ObservationSessionInput>(obs_back.change);
  ExpectSameSession(marks_in.session, marks_out.session);
  ASSERT_EQ(marks_in.marks.size(), marks_out.marks.size());
  for (size_t i = 0; i < marks_in.marks.size(); ++i) {
    EXPECT_EQ(marks_in.marks[i].landmark, marks_out.marks[i].landmark);
    EXPECT_EQ(marks_in.marks[i].count, marks_out.marks[i].count);
  }

  const Commit removal = Removal(2, 10, 25);
  const Commit removal_back = DecodeCommit(EncodeCommit(removal));
  EXPECT_EQ(removal_back.base_version, 2);
  EXPECT_EQ(std::get<map::Removal>(removal_back.change).landmarks,
            std::get<map::Removal>(removal.change).landmarks);
  EXPECT_EQ(std::get<map::Removal>(removal_back.change).description, "summarization test");
}

// The decoder refuses what the store would refuse without looking at the map.
TEST_F(CommitTest, DecodeIsStrict) {
  const auto error = [](const Commit& c) {
    return InputErrorOf([&] { DecodeCommit(EncodeCommit(c)); });
  };
  const auto rich = [&](void (*damage)(RichSessionInput*)) {
    Commit c = Rich(2);
    damage(&std::get<RichSessionInput>(c.change));
    return error(c);
  };
  const RichSessionInput valid = std::get<RichSessionInput>(Rich(2).change);
  const std::string name = "map commit: rich session '" + valid.session.name + "'";
  EXPECT_EQ(rich([](RichSessionInput* in) {
              in->vertices[4].map_from_body.translation.y() =
                  std::numeric_limits<double>::infinity();
            }),
            "map commit: vertex 4 of the rich session has a non-finite pose or a zero rotation "
            "quaternion");
  EXPECT_EQ(rich([](RichSessionInput* in) { in->landmarks[2].position_in_map.z() = std::nan(""); }),
            name + ": new landmark 2 has a non-finite position");
  EXPECT_EQ(rich([](RichSessionInput* in) { in->landmarks[0].descriptor_count = 3; }),
            name + ": new landmark 0 has 64 descriptor bytes for 3 descriptors");
  EXPECT_EQ(rich([](RichSessionInput* in) { in->observations[1].y = std::nanf(""); }),
            name + ": observation 1 has non-finite pixel coordinates");
  EXPECT_EQ(rich([](RichSessionInput* in) { in->observations[0].vertex = 1000; }),
            name + ": observation 0 references vertex index 1000 of " +
                std::to_string(valid.vertices.size()));
  EXPECT_EQ(rich([](RichSessionInput* in) { in->session.name.clear(); }),
            "map commit: rich session: the session name is empty");

  Commit obs = Observation(2, 0, 3);
  std::get<ObservationSessionInput>(obs.change).marks[1].count = 0;
  EXPECT_NE(error(obs).find("map commit: observation session 'localized at dusk' marks landmark"),
            std::string::npos);
  obs = Observation(2, 0, 3);
  std::get<ObservationSessionInput>(obs.change).marks[2] =
      std::get<ObservationSessionInput>(obs.change).marks[0];
  EXPECT_NE(error(obs).find(" twice"), std::string::npos);

  Commit removal = Removal(2, 0, 3);
  auto& ids = std::get<map::Removal>(removal.change).landmarks;
  ids.push_back(ids[1]);
  EXPECT_EQ(error(removal),
            "map commit: the removal lists landmark " + std::to_string(ids[1].value()) + " twice");
  ids = {LandmarkId(-4)};
  EXPECT_EQ(error(removal), "map commit: the removal lists invalid landmark id -4");
  removal = Removal(-1, 0, 1);
  EXPECT_EQ(error(removal), "map commit: negative base version -1");

  const std::string commit = EncodeCommit(Removal(2, 0, 1));
  // A Commit body holding only its base version: no change.
  EXPECT_EQ(InputErrorOf([&] { DecodeCommit(payload_test::Resealed(commit, "\x08\x02")); }),
            "map commit: no change: neither a rich session, an observation session nor a removal");
  EXPECT_EQ(InputErrorOf([&] { DecodeCommit(EncodeSnapshot(store_->Load())); }),
            "map commit: the payload is a map snapshot, not a map commit");
}

TEST_F(CommitTest, CutOrDamagedBytesAreRefused) {
  const auto decode = [](std::string_view b) { DecodeCommit(b); };
  for (const Commit& c : {Rich(2), Observation(2, 0, 50), Removal(2, 0, 50)}) {
    const auto resealed = payload_test::ExpectCorruptionRejected(EncodeCommit(c), decode, 1024);
    EXPECT_GT(resealed.refused, 0u);
  }
}

TEST_F(CommitTest, AppliedAtTheBaseVersion) {
  const MapVersion v = version();
  const CommitOutcome rich = Apply(Rich(v));
  EXPECT_TRUE(rich.applied);
  EXPECT_FALSE(rich.stale);
  EXPECT_EQ(rich.version, v + 1);
  EXPECT_EQ(rich.reason, "");
  const Map after_rich = store_->Load();
  ASSERT_NE(after_rich.FindSession(rich.session), nullptr);
  EXPECT_EQ(after_rich.FindSession(rich.session)->kind, SessionKind::kRich);

  const CommitOutcome obs = Apply(Observation(v + 1, 0, 20));
  EXPECT_TRUE(obs.applied);
  EXPECT_FALSE(obs.stale);
  EXPECT_EQ(obs.version, v + 2);
  EXPECT_EQ(store_->Load().FindSession(obs.session)->name, "localized at dusk");

  const Commit removal = Removal(v + 2, 100, 30);
  const CommitOutcome removed = Apply(removal);
  EXPECT_TRUE(removed.applied);
  EXPECT_FALSE(removed.stale);
  EXPECT_EQ(removed.version, v + 3);
  const Map after = store_->Load();
  for (const LandmarkId id : std::get<map::Removal>(removal.change).landmarks) {
    EXPECT_EQ(after.FindLandmark(id), nullptr);
  }
  EXPECT_EQ(store().Versions().back().description, "remove 30 landmarks: summarization test");
}

TEST_F(CommitTest, StaleRichSessionIsRefused) {
  const MapVersion v = version();
  const Commit rich = Rich(v);
  ASSERT_TRUE(Apply(Observation(v, 0, 10)).applied);  // another writer came first
  const FileState before = State();
  const CommitOutcome out = Apply(rich);
  EXPECT_FALSE(out.applied);
  EXPECT_TRUE(out.stale);
  EXPECT_EQ(out.version, v + 1);
  EXPECT_NE(out.reason.find("was computed on version " + std::to_string(v) +
                            ", the map is at version " + std::to_string(v + 1)),
            std::string::npos)
      << out.reason;
  EXPECT_TRUE(State() == before);
}

TEST_F(CommitTest, StaleRemovalIsRefused) {
  const MapVersion v = version();
  const Commit removal = Removal(v, 0, 50);
  ASSERT_TRUE(Apply(Rich(v)).applied);
  const FileState before = State();
  const CommitOutcome out = Apply(removal);
  EXPECT_FALSE(out.applied);
  EXPECT_TRUE(out.stale);
  EXPECT_EQ(out.version, v + 1);
  EXPECT_NE(out.reason.find("removal of 50 landmarks was computed on version"), std::string::npos)
      << out.reason;
  EXPECT_TRUE(State() == before);
}

// Marks commute with other changes: a stale observation session is applied...
TEST_F(CommitTest, StaleObservationSessionIsApplied) {
  const MapVersion v = version();
  const Commit obs = Observation(v, 0, 40);
  ASSERT_TRUE(Apply(Removal(v, 100, 10)).applied);
  ASSERT_TRUE(Apply(Rich(v + 1)).applied);
  const CommitOutcome out = Apply(obs);
  EXPECT_TRUE(out.applied);
  EXPECT_TRUE(out.stale);
  EXPECT_EQ(out.version, v + 3);
  const Map map = store_->Load();
  EXPECT_EQ(map.LandmarksObservedIn(out.session), 40u);
}

// ... unless a landmark it marks has been removed since.
TEST_F(CommitTest, StaleObservationSessionOfARemovedLandmarkIsRefused) {
  const MapVersion v = version();
  const Commit obs = Observation(v, 0, 40);
  const LandmarkId gone = std::get<ObservationSessionInput>(obs.change).marks[7].landmark;
  ASSERT_TRUE(Apply({v, map::Removal{{gone}, "one"}}).applied);
  const FileState before = State();
  const CommitOutcome out = Apply(obs);
  EXPECT_FALSE(out.applied);
  EXPECT_TRUE(out.stale);
  EXPECT_EQ(out.version, v + 1);
  EXPECT_NE(out.reason.find("no longer holds landmark " + std::to_string(gone.value())),
            std::string::npos)
      << out.reason;
  EXPECT_TRUE(State() == before);
}

// A commit from a version the store has not reached (the writer read another map), and a commit
// at its own base version that references a landmark the map lacks (a bad writer).
TEST_F(CommitTest, ImpossibleCommits) {
  const MapVersion v = version();
  const FileState before = State();
  for (const Commit& c : {Rich(v + 1), Observation(v + 1, 0, 3), Removal(v + 5, 0, 3)}) {
    const CommitOutcome out = Apply(c);
    EXPECT_FALSE(out.applied);
    EXPECT_FALSE(out.stale);
    EXPECT_EQ(out.version, v);
    EXPECT_NE(out.reason.find("has not reached"), std::string::npos) << out.reason;
  }
  EXPECT_TRUE(State() == before);
  Commit obs = Observation(v, 0, 3);
  std::get<ObservationSessionInput>(obs.change).marks[0].landmark = LandmarkId(123456);
  EXPECT_THROW(Apply(obs), MissingLandmarkError);
  EXPECT_THROW(Apply({v, map::Removal{{LandmarkId(123456)}, ""}}), MissingLandmarkError);
  EXPECT_TRUE(State() == before);
}

}  // namespace
}  // namespace perennial::map
