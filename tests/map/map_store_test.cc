// The SQLite map store: round trips, each mutation and its version, Z_l with observation sessions,
// removal, rejected input that writes nothing, foreign / newer / damaged files, and atomicity when
// the writer is killed inside a transaction.
#include "perennial/map/map_store.h"

#include <gtest/gtest.h>
#include <sqlite3.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <set>
#include <tuple>

#include "perennial/common/error.h"
#include "perennial/map/invariants.h"
#include "perennial/map/synthetic.h"
#include "perennial/testing/data.h"

namespace perennial::map {
namespace {

namespace fs = std::filesystem;

std::string ReadBytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

void WriteBytes(const fs::path& p, const std::string& bytes) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out << bytes;
}

// Runs `sql` on `path` through SQLite directly, as another application or a damaging hand would.
void RawSql(const fs::path& path, const std::string& sql) {
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  char* error = nullptr;
  const int rc = sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &error);
  const std::string message = error ? error : "";
  sqlite3_free(error);
  sqlite3_close(db);
  ASSERT_EQ(rc, SQLITE_OK) << message;
}

// `vertices` vertices 1 m apart along x; landmark j at (j, 5, 1) is observed by camera 0 of every
// vertex as keypoint j.
RichSessionInput MakeSession(const std::string& name, int vertices, int landmarks,
                             int64_t start_ns = 0) {
  RichSessionInput in;
  in.session.name = name;
  in.session.start_ns = start_ns;
  in.session.end_ns = start_ns + 1000;
  in.session.conditions = {{"weather", "rain"}, {"daylight", "dusk"}};
  in.session.decision = R"({"rms_m": 0.31, "threshold_m": 0.1})";
  for (int i = 0; i < vertices; ++i) {
    NewVertex v;
    v.stamp_ns = start_ns + i;
    v.map_from_body.rotation =
        Eigen::Quaterniond(Eigen::AngleAxisd(0.1 * i, Eigen::Vector3d::UnitZ()));
    v.map_from_body.translation = Eigen::Vector3d(i, 0.25 * i, 0.0);
    in.vertices.push_back(v);
  }
  for (int j = 0; j < landmarks; ++j) {
    NewLandmark l;
    l.position_in_map = Eigen::Vector3d(j, 5.0, 1.0 + 0.125 * j);
    l.descriptor_count = 2;
    for (int b = 0; b < 64; ++b) l.descriptors.push_back(static_cast<uint8_t>(j * 7 + b));
    in.landmarks.push_back(l);
    for (int i = 0; i < vertices; ++i) {
      NewObservation o;
      o.vertex = static_cast<uint32_t>(i);
      o.camera = CameraIndex(0);
      o.keypoint = static_cast<uint32_t>(j);
      o.x = 10.5f + static_cast<float>(j);
      o.y = 20.25f + static_cast<float>(i);
      o.landmark = LandmarkRef::New(static_cast<uint32_t>(j));
      in.observations.push_back(o);
    }
  }
  return in;
}

std::vector<int64_t> Zl(const Map& m, LandmarkId id) {
  std::vector<int64_t> out;
  const uint32_t i = m.LandmarkIndex(id);
  if (i == Map::kNoIndex) return out;
  for (const SessionId s : m.SessionsObserving(i)) out.push_back(s.value());
  return out;
}

class MapStoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = testing::TempDir("map_store");
    path_ = dir_ / "map.db";
  }
  // Whatever a test did, the stored map must still satisfy every invariant.
  void TearDown() override {
    if (fs::exists(path_) && check_on_teardown_) {
      EXPECT_NO_THROW({
        const MapStore store = MapStore::Open(path_, OpenMode::kReadOnly);
        CheckInvariants(store.Load({.check_invariants = false}));
      });
    }
    if (!HasFailure()) fs::remove_all(dir_);
  }
  MapStore Create() { return MapStore::Open(path_, OpenMode::kCreate); }

  fs::path dir_;
  fs::path path_;
  bool check_on_teardown_ = true;
};

TEST_F(MapStoreTest, NewMapIsEmptyVersionZero) {
  MapStore store = Create();
  EXPECT_EQ(store.version(), 0);
  const Map m = store.Load();
  EXPECT_TRUE(m.sessions().empty());
  EXPECT_TRUE(m.landmarks().empty());
  ASSERT_EQ(store.Versions().size(), 1u);
  EXPECT_EQ(store.Versions()[0].version, 0);
  // The file declares itself and is in write-ahead-log mode.
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open_v2(path_.c_str(), &db, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
  sqlite3_stmt* s = nullptr;
  sqlite3_prepare_v2(db, "PRAGMA application_id", -1, &s, nullptr);
  ASSERT_EQ(sqlite3_step(s), SQLITE_ROW);
  EXPECT_EQ(sqlite3_column_int(s, 0), kApplicationId);
  sqlite3_finalize(s);
  sqlite3_prepare_v2(db, "PRAGMA journal_mode", -1, &s, nullptr);
  ASSERT_EQ(sqlite3_step(s), SQLITE_ROW);
  EXPECT_STREQ(reinterpret_cast<const char*>(sqlite3_column_text(s, 0)), "wal");
  sqlite3_finalize(s);
  sqlite3_close(db);
}

TEST_F(MapStoreTest, RichSessionRoundTrip) {
  RichSessionInput in = MakeSession("first", 3, 4, 5000);
  // A non-unit quaternion is stored normalized.
  in.vertices[1].map_from_body.rotation = Eigen::Quaterniond(2.0, 0.0, 0.0, 0.0);
  RichSessionIds ids;
  {
    MapStore store = Create();
    ids = store.AddRichSession(in);
  }
  EXPECT_EQ(ids.version, 1);
  ASSERT_EQ(ids.vertices.size(), 3u);
  ASSERT_EQ(ids.landmarks.size(), 4u);
  const MapStore store = MapStore::Open(path_, OpenMode::kReadOnly);
  EXPECT_EQ(store.version(), 1);
  const Map m = store.Load();
  EXPECT_EQ(m.version(), 1);
  ASSERT_EQ(m.sessions().size(), 1u);
  const Session& s = m.sessions()[0];
  EXPECT_EQ(s.id, ids.session);
  EXPECT_EQ(s.name, "first");
  EXPECT_EQ(s.kind, SessionKind::kRich);
  EXPECT_EQ(s.start_ns, 5000);
  EXPECT_EQ(s.end_ns, 6000);
  EXPECT_EQ(s.conditions, in.session.conditions);
  EXPECT_EQ(s.decision, in.session.decision);
  for (size_t i = 0; i < 3; ++i) {
    const Vertex* v = m.FindVertex(ids.vertices[i]);
    ASSERT_NE(v, nullptr);
    EXPECT_EQ(v->session, ids.session);
    EXPECT_EQ(v->stamp_ns, in.vertices[i].stamp_ns);
    // Doubles go through SQLite REAL (IEEE double) unchanged.
    EXPECT_EQ(v->map_from_body.translation, in.vertices[i].map_from_body.translation);
    const Eigen::Quaterniond expected = in.vertices[i].map_from_body.rotation.normalized();
    EXPECT_EQ(v->map_from_body.rotation.coeffs(), expected.coeffs());
  }
  for (size_t j = 0; j < 4; ++j) {
    const Landmark* l = m.FindLandmark(ids.landmarks[j]);
    ASSERT_NE(l, nullptr);
    EXPECT_EQ(l->position_in_map, in.landmarks[j].position_in_map);
    EXPECT_EQ(l->descriptor_count, 2u);
    EXPECT_EQ(l->descriptors, in.landmarks[j].descriptors);
    EXPECT_EQ(l->descriptor_bytes(), 32u);
    EXPECT_EQ(l->created_by, ids.session);
    EXPECT_EQ(l->observation_count, 3u);
    EXPECT_EQ(Zl(m, l->id), std::vector<int64_t>{ids.session.value()});
  }
  std::set<std::tuple<int64_t, int32_t, uint32_t, float, float, int64_t>> expected, got;
  for (const NewObservation& o : in.observations) {
    expected.emplace(ids.vertices[o.vertex].value(), o.camera.value(), o.keypoint, o.x, o.y,
                     ids.landmarks[o.landmark.new_index()].value());
  }
  for (const Observation& o : m.observations()) {
    got.emplace(o.vertex.value(), o.camera.value(), o.keypoint, o.x, o.y, o.landmark.value());
  }
  EXPECT_EQ(got, expected);
}

TEST_F(MapStoreTest, SyntheticMapRoundTrip) {
  SyntheticMapOptions o;
  o.num_vertices = 300;
  o.num_landmarks = 3000;
  SyntheticMapGenerator gen(o);
  MapStore store = Create();
  std::set<std::tuple<int64_t, int32_t, uint32_t, int64_t>> expected;
  std::vector<RichSessionIds> all_ids;
  for (uint32_t k = 0; k < o.num_rich_sessions; ++k) {
    const RichSessionInput in = gen.RichSession(k);
    const RichSessionIds ids = store.AddRichSession(in);
    gen.Committed(k, ids);
    for (const NewObservation& ob : in.observations) {
      const int64_t lm = ob.landmark.is_new() ? ids.landmarks[ob.landmark.new_index()].value()
                                              : ob.landmark.existing_id().value();
      expected.emplace(ids.vertices[ob.vertex].value(), ob.camera.value(), ob.keypoint, lm);
    }
    all_ids.push_back(ids);
  }
  size_t marks = 0;
  for (uint32_t k = 0; k < o.num_observation_sessions; ++k) {
    const ObservationSessionInput in = gen.ObservationSession(k);
    store.AddObservationSession(in);
    marks += in.marks.size();
  }
  const Map m = store.Load();
  EXPECT_EQ(m.version(), o.num_rich_sessions + o.num_observation_sessions);
  EXPECT_EQ(m.landmarks().size(), o.num_landmarks);
  EXPECT_EQ(m.vertices().size(), o.num_vertices);
  EXPECT_EQ(m.marks().size(), marks);
  std::set<std::tuple<int64_t, int32_t, uint32_t, int64_t>> got;
  for (const Observation& ob : m.observations()) {
    got.emplace(ob.vertex.value(), ob.camera.value(), ob.keypoint, ob.landmark.value());
  }
  EXPECT_EQ(got, expected);
  // Re-observed landmarks are in the Z_l of both rich sessions.
  size_t in_two = 0;
  for (uint32_t l = 0; l < m.landmarks().size(); ++l) {
    size_t rich = 0;
    for (const SessionId s : m.SessionsObserving(l))
      rich += m.FindSession(s)->kind == SessionKind::kRich;
    in_two += rich >= 2;
  }
  // reobserve_fraction of the landmarks of the first two sessions (2/3 of all): 0.2 * 2000 = 400,
  // binomial sd 18.
  EXPECT_NEAR(static_cast<double>(in_two), 400.0, 80.0);
}

TEST_F(MapStoreTest, MutationsIncrementVersionAndKeepHistory) {
  MapStore store = Create();
  const RichSessionIds r1 = store.AddRichSession(MakeSession("r1", 2, 3));
  EXPECT_EQ(store.version(), 1);
  const ObservationSessionIds o1 =
      store.AddObservationSession({{"o1", 10, 20, {}, "{}"}, {{r1.landmarks[0], 2}}});
  EXPECT_EQ(o1.version, 2);
  EXPECT_EQ(store.version(), 2);
  EXPECT_EQ(store.RemoveLandmarks({r1.landmarks[2]}, "budget"), 3);
  EXPECT_EQ(store.version(), 3);
  // Removing nothing commits nothing.
  EXPECT_EQ(store.RemoveLandmarks({}, "nothing"), 3);
  const auto versions = store.Versions();
  ASSERT_EQ(versions.size(), 4u);
  for (size_t i = 0; i < versions.size(); ++i) {
    EXPECT_EQ(versions[i].version, static_cast<MapVersion>(i));
    EXPECT_GT(versions[i].created_ns, 0);
    if (i > 0) {
      EXPECT_GE(versions[i].created_ns, versions[i - 1].created_ns);
    }
  }
  EXPECT_NE(versions[1].description.find("rich session"), std::string::npos);
  EXPECT_NE(versions[2].description.find("observation session"), std::string::npos);
  EXPECT_NE(versions[3].description.find("remove 1 landmarks: budget"), std::string::npos);
  EXPECT_EQ(store.Load().version(), 3);
}

TEST_F(MapStoreTest, ZlGrowsWithReobservationAndObservationSessions) {
  MapStore store = Create();
  const RichSessionIds r1 = store.AddRichSession(MakeSession("r1", 2, 3));
  // r2 re-observes landmark 0 of r1 and creates one landmark of its own.
  RichSessionInput in2 = MakeSession("r2", 2, 1, 100);
  for (uint32_t v = 0; v < 2; ++v) {
    NewObservation o;
    o.vertex = v;
    o.camera = CameraIndex(1);
    o.keypoint = 0;
    o.landmark = LandmarkRef::Existing(r1.landmarks[0]);
    in2.observations.push_back(o);
  }
  const RichSessionIds r2 = store.AddRichSession(in2);
  Map m = store.Load();
  EXPECT_EQ(Zl(m, r1.landmarks[0]), (std::vector<int64_t>{r1.session.value(), r2.session.value()}));
  EXPECT_EQ(Zl(m, r1.landmarks[1]), std::vector<int64_t>{r1.session.value()});
  EXPECT_EQ(m.FindLandmark(r1.landmarks[0])->observation_count, 4u);  // 2 + 2 re-observations
  EXPECT_EQ(m.FindLandmark(r1.landmarks[0])->created_by, r1.session);

  const size_t vertices = m.vertices().size();
  const size_t observations = m.observations().size();
  const ObservationSessionIds o1 =
      store.AddObservationSession({{"o1", 200, 300, {{"daylight", "night"}}, "{}"},
                                   {{r1.landmarks[0], 3}, {r1.landmarks[1], 1}}});
  m = store.Load();
  // Observation sessions add marks only.
  EXPECT_EQ(m.vertices().size(), vertices);
  EXPECT_EQ(m.observations().size(), observations);
  EXPECT_EQ(m.landmarks().size(), 4u);
  EXPECT_EQ(m.FindSession(o1.session)->kind, SessionKind::kObservation);
  EXPECT_EQ(m.FindSession(o1.session)->conditions.at("daylight"), "night");
  EXPECT_EQ(Zl(m, r1.landmarks[0]),
            (std::vector<int64_t>{r1.session.value(), r2.session.value(), o1.session.value()}));
  EXPECT_EQ(Zl(m, r1.landmarks[1]), (std::vector<int64_t>{r1.session.value(), o1.session.value()}));
  EXPECT_EQ(Zl(m, r1.landmarks[2]), std::vector<int64_t>{r1.session.value()});
  EXPECT_EQ(m.TotalObservationCount(m.LandmarkIndex(r1.landmarks[0])), 4u + 3u);
  EXPECT_EQ(m.LandmarksObservedIn(r1.session), 3u);
  EXPECT_EQ(m.LandmarksObservedIn(r2.session), 2u);
  EXPECT_EQ(m.LandmarksObservedIn(o1.session), 2u);
}

TEST_F(MapStoreTest, RemoveLandmarksDeletesObservationsAndMarks) {
  MapStore store = Create();
  const RichSessionIds r1 = store.AddRichSession(MakeSession("r1", 3, 4));
  const ObservationSessionIds o1 = store.AddObservationSession(
      {{"o1", 10, 20, {}, ""}, {{r1.landmarks[1], 2}, {r1.landmarks[2], 5}}});
  store.RemoveLandmarks({r1.landmarks[1], r1.landmarks[3]}, "summarize");
  const Map m = store.Load();
  EXPECT_EQ(m.landmarks().size(), 2u);
  EXPECT_EQ(m.FindLandmark(r1.landmarks[1]), nullptr);
  EXPECT_EQ(m.FindLandmark(r1.landmarks[3]), nullptr);
  EXPECT_EQ(m.observations().size(), 2u * 3u);
  for (const Observation& o : m.observations()) {
    EXPECT_TRUE(o.landmark == r1.landmarks[0] || o.landmark == r1.landmarks[2]);
  }
  ASSERT_EQ(m.marks().size(), 1u);
  EXPECT_EQ(m.marks()[0].landmark, r1.landmarks[2]);
  EXPECT_EQ(m.vertices().size(), 3u);  // vertices and sessions stay
  EXPECT_EQ(m.sessions().size(), 2u);
  EXPECT_EQ(m.LandmarksObservedIn(o1.session), 1u);
  // Ids are never reused: a later session's landmarks come after every id ever assigned.
  const RichSessionIds r2 = store.AddRichSession(MakeSession("r2", 1, 1));
  EXPECT_GT(r2.landmarks[0], r1.landmarks[3]);
}

TEST_F(MapStoreTest, CandidateQueryOnStoreMatchesMap) {
  MapStore store = Create();
  SyntheticMapOptions o;
  o.num_vertices = 300;
  o.num_landmarks = 3000;
  WriteSyntheticMap(o, &store);
  const Map m = store.Load();
  SyntheticMapGenerator gen(o);
  for (int q = 0; q < 10; ++q) {
    const Eigen::Vector3d c = gen.RoutePoint(q * 10.0);
    const auto from_map = m.CandidateLandmarks(c, 30.0);
    EXPECT_FALSE(from_map.empty());
    EXPECT_EQ(store.CandidateLandmarks(c, 30.0), from_map) << "query " << q;
  }
}

// Each bad input throws InputError naming the problem and leaves the file as it was.
TEST_F(MapStoreTest, BadInputWritesNothing) {
  MapStore store = Create();
  const RichSessionIds r1 = store.AddRichSession(MakeSession("r1", 2, 2));
  const auto expect_rejected = [&](auto&& mutate, const std::string& fragment) {
    try {
      mutate();
      ADD_FAILURE() << "accepted; expected an error containing '" << fragment << "'";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    }
    EXPECT_EQ(store.version(), 1);
  };
  const auto rich = [&](void (*damage)(RichSessionInput*)) {
    return [&store, damage] {
      RichSessionInput in = MakeSession("bad", 2, 2);
      damage(&in);
      store.AddRichSession(in);
    };
  };
  expect_rejected(rich([](RichSessionInput* in) { in->session.name.clear(); }), "name is empty");
  expect_rejected(rich([](RichSessionInput* in) { in->session.end_ns = -1; }), "before start_ns");
  expect_rejected(rich([](RichSessionInput* in) {
                    in->vertices.clear();
                    in->observations.clear();
                    in->landmarks.clear();
                  }),
                  "has no vertices");
  expect_rejected(
      rich([](RichSessionInput* in) { in->landmarks[1].position_in_map.y() = std::nan(""); }),
      "new landmark 1 has a non-finite position");
  expect_rejected(
      rich([](RichSessionInput* in) { in->vertices[0].map_from_body.translation.x() = INFINITY; }),
      "vertex 0 of the rich session has a non-finite pose");
  expect_rejected(
      rich([](RichSessionInput* in) { in->vertices[1].map_from_body.rotation.coeffs().setZero(); }),
      "zero rotation quaternion");
  expect_rejected(rich([](RichSessionInput* in) { in->landmarks[0].descriptors.pop_back(); }),
                  "63 descriptor bytes for 2 descriptors");
  expect_rejected(rich([](RichSessionInput* in) { in->observations[0].vertex = 9; }),
                  "observation 0 references vertex index 9 of 2");
  expect_rejected(
      rich([](RichSessionInput* in) { in->observations[0].landmark = LandmarkRef::New(5); }),
      "references new landmark index 5 of 2");
  expect_rejected(rich([](RichSessionInput* in) { in->observations[1].x = std::nanf(""); }),
                  "non-finite pixel coordinates");
  expect_rejected(rich([](RichSessionInput* in) {
                    in->observations[2].keypoint =
                        in->observations[0].keypoint;  // same vertex 0, camera 0
                  }),
                  "is used by two observations");
  expect_rejected(rich([](RichSessionInput* in) {
                    in->landmarks.push_back(in->landmarks[0]);  // nobody observes index 2
                  }),
                  "new landmark 2 is never observed");
  // An unknown existing landmark is found inside the transaction, which then rolls back.
  expect_rejected(rich([](RichSessionInput* in) {
                    in->observations[0].landmark = LandmarkRef::Existing(LandmarkId(424242));
                  }),
                  "references landmark 424242");
  expect_rejected(
      [&] {
        store.AddObservationSession({{"o", 0, 1, {}, ""}, {{LandmarkId(424242), 1}}});
      },
      "references landmark 424242");
  expect_rejected(
      [&] {
        store.AddObservationSession({{"o", 0, 1, {}, ""}, {{r1.landmarks[0], 0}}});
      },
      "with count 0");
  expect_rejected(
      [&] {
        store.AddObservationSession(
            {{"o", 0, 1, {}, ""}, {{r1.landmarks[0], 1}, {r1.landmarks[0], 2}}});
      },
      "twice");
  expect_rejected(
      [&] {
        store.RemoveLandmarks({r1.landmarks[0], LandmarkId(424242)}, "");
      },
      "references landmark 424242");
  // The file holds the same content: the map's records and version are unchanged, and the ids
  // the store would assign next were not consumed.
  const Map m = store.Load();
  EXPECT_EQ(m.sessions().size(), 1u);
  EXPECT_EQ(m.landmarks().size(), 2u);
  EXPECT_EQ(m.observations().size(), 4u);
  EXPECT_TRUE(m.marks().empty());
  EXPECT_EQ(store.Versions().size(), 2u);
  const RichSessionIds r2 = store.AddRichSession(MakeSession("good", 1, 1));
  EXPECT_EQ(r2.session.value(), r1.session.value() + 1);
  EXPECT_EQ(r2.landmarks[0].value(), r1.landmarks[1].value() + 1);
  EXPECT_EQ(r2.vertices[0].value(), r1.vertices[1].value() + 1);
}

// With WriteOptions::expected_version, every mutation writes only at that version; otherwise it
// throws StaleVersionError and the file stays as it was.
TEST_F(MapStoreTest, ExpectedVersionRefusesStaleWrites) {
  MapStore store = Create();
  const RichSessionIds r1 = store.AddRichSession(MakeSession("r1", 2, 3));
  const std::string before = ReadBytes(path_.string() + "-wal");
  WriteOptions stale;
  stale.expected_version = 0;
  const auto expect_stale = [&](auto&& mutate) {
    try {
      mutate();
      ADD_FAILURE() << "a stale write was accepted";
    } catch (const StaleVersionError& e) {
      EXPECT_EQ(e.expected(), 0);
      EXPECT_EQ(e.actual(), 1);
      EXPECT_STREQ(e.what(), "the map is at version 1, not at the expected version 0");
    }
  };
  expect_stale([&] { store.AddRichSession(MakeSession("r2", 1, 1), stale); });
  expect_stale([&] {
    store.AddObservationSession({{"o", 0, 1, {}, ""}, {{r1.landmarks[0], 1}}}, stale);
  });
  expect_stale([&] { store.RemoveLandmarks({r1.landmarks[0]}, "", stale); });
  expect_stale([&] { store.RemoveLandmarks({}, "", stale); });
  EXPECT_EQ(store.version(), 1);
  EXPECT_EQ(ReadBytes(path_.string() + "-wal"), before);
  WriteOptions current;
  current.expected_version = 1;
  EXPECT_EQ(store.RemoveLandmarks({r1.landmarks[2]}, "", current), 2);
  // A landmark the map lacks is reported with its id.
  try {
    store.AddObservationSession({{"o", 0, 1, {}, ""}, {{r1.landmarks[2], 1}}});
    ADD_FAILURE() << "a mark of a removed landmark was accepted";
  } catch (const MissingLandmarkError& e) {
    EXPECT_EQ(e.landmark(), r1.landmarks[2]);
  }
}

TEST_F(MapStoreTest, ReadOnlyStoreRefusesWrites) {
  { MapStore store = Create(); }
  MapStore store = MapStore::Open(path_, OpenMode::kReadOnly);
  EXPECT_TRUE(store.read_only());
  EXPECT_THROW(store.AddRichSession(MakeSession("r", 1, 1)), InputError);
  EXPECT_EQ(store.version(), 0);
}

class MapFileErrorTest : public MapStoreTest {
 protected:
  // Opening `path_` in every existing-file mode fails with InputError naming the path and
  // `fragment`, and leaves the file's bytes as they were.
  void ExpectRejected(const std::string& fragment) {
    const std::string before = ReadBytes(path_);
    for (const OpenMode mode : {OpenMode::kOpenExisting, OpenMode::kReadOnly}) {
      try {
        const MapStore store = MapStore::Open(path_, mode);
        store.CheckIntegrity();
        store.Load();
        ADD_FAILURE() << "opened " << path_;
      } catch (const InputError& e) {
        const std::string what = e.what();
        EXPECT_NE(what.find(path_.string()), std::string::npos) << what;
        EXPECT_NE(what.find(fragment), std::string::npos) << what;
      }
    }
    EXPECT_EQ(ReadBytes(path_), before);
    check_on_teardown_ = false;
  }
};

TEST_F(MapFileErrorTest, MissingFile) {
  EXPECT_THROW(MapStore::Open(path_, OpenMode::kOpenExisting), NotFoundError);
  EXPECT_THROW(MapStore::Open(path_, OpenMode::kReadOnly), NotFoundError);
  EXPECT_FALSE(fs::exists(path_));
}

TEST_F(MapFileErrorTest, CreateDoesNotOverwrite) {
  WriteBytes(path_, "precious");
  EXPECT_THROW(MapStore::Open(path_, OpenMode::kCreate), InputError);
  EXPECT_EQ(ReadBytes(path_), "precious");
  check_on_teardown_ = false;
}

TEST_F(MapFileErrorTest, TextFile) {
  WriteBytes(path_, std::string("sessions,landmarks\n1,2\n") + std::string(4096, 'x'));
  ExpectRejected("not an SQLite database");
  EXPECT_FALSE(fs::exists(path_.string() + "-wal"));
  EXPECT_FALSE(fs::exists(path_.string() + "-shm"));
}

TEST_F(MapFileErrorTest, EmptyFile) {
  WriteBytes(path_, "");
  ExpectRejected("not a Perennial map");
}

TEST_F(MapFileErrorTest, SqliteFileOfAnotherApplication) {
  RawSql(path_,
         "CREATE TABLE meta (key TEXT, value); INSERT INTO meta VALUES ('magic', 'x');"
         "CREATE TABLE landmarks (id INTEGER)");
  ExpectRejected("not a Perennial map");
  // SQLite never opened it: not even a write-ahead log was created next to it.
  EXPECT_FALSE(fs::exists(path_.string() + "-wal"));
  EXPECT_FALSE(fs::exists(path_.string() + "-shm"));
}

TEST_F(MapFileErrorTest, NewerSchema) {
  { MapStore store = Create(); }
  RawSql(path_, "UPDATE meta SET value = 99 WHERE key = 'schema_version'");
  ExpectRejected("schema version 99, newer");
}

TEST_F(MapFileErrorTest, MissingMagic) {
  { MapStore store = Create(); }
  RawSql(path_, "DELETE FROM meta WHERE key = 'magic'");
  ExpectRejected("magic");
}

TEST_F(MapFileErrorTest, ObservationBlockOfWrongSize) {
  {
    MapStore store = Create();
    store.AddRichSession(MakeSession("r1", 2, 3));
  }
  RawSql(path_,
         "UPDATE observations SET count = count + 1 WHERE vertex = (SELECT min(vertex) FROM "
         "observations)");
  ExpectRejected("observation block of vertex 1 has 72 bytes for 4 observations");
}

// A real map (a synthetic map written by the store) large enough to span many pages.
class DamagedMapTest : public MapFileErrorTest {
 protected:
  void SetUp() override {
    MapFileErrorTest::SetUp();
    MapStore store = Create();
    SyntheticMapOptions o;
    o.num_vertices = 300;
    o.num_landmarks = 6000;
    WriteSyntheticMap(o, &store);
    // Closing the last connection checkpoints the log into the file and removes it.
  }
};

TEST_F(DamagedMapTest, TruncatedCopy) {
  const std::string bytes = ReadBytes(path_);
  ASSERT_GT(bytes.size(), 1u << 20);
  ASSERT_FALSE(fs::exists(path_.string() + "-wal"));
  WriteBytes(path_, bytes.substr(0, bytes.size() / 2));
  ExpectRejected("corrupt");
}

TEST_F(DamagedMapTest, GarbledCopy) {
  std::string bytes = ReadBytes(path_);
  // Overwrite 16 pages in the middle (page headers included) with noise.
  const size_t page = 4096;
  const size_t start = (bytes.size() / 2 / page) * page;
  for (size_t i = start; i < start + 16 * page && i < bytes.size(); ++i) {
    bytes[i] = static_cast<char>((i * 131) & 0xff);
  }
  WriteBytes(path_, bytes);
  ExpectRejected("corrupt");
}

// A writer killed inside its transaction leaves the previous version, intact.
TEST_F(MapStoreTest, KilledWriterLeavesPreviousVersion) {
  SyntheticMapOptions o;
  o.num_rich_sessions = 2;
  o.num_observation_sessions = 0;
  o.num_vertices = 2000;
  o.num_landmarks = 40000;
  SyntheticMapGenerator gen(o);
  size_t observations_before = 0;
  {
    MapStore store = Create();
    const RichSessionInput first = gen.RichSession(0);
    gen.Committed(0, store.AddRichSession(first));
    observations_before = first.observations.size();
  }
  const RichSessionInput second = gen.RichSession(1);
  ASSERT_GT(second.observations.size(), 200000u);

  int ready[2];
  int hold[2];
  ASSERT_EQ(pipe(ready), 0);
  ASSERT_EQ(pipe(hold), 0);
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    close(ready[0]);
    close(hold[1]);
    // A small page cache makes the transaction spill uncommitted pages into the log before it is
    // killed, so recovery has real uncommitted frames to discard.
    MapStore store = MapStore::Open(path_, OpenMode::kOpenExisting, {.cache_bytes = 256 << 10});
    WriteOptions w;
    w.progress_every = 1000;
    w.progress = [&](const WriteProgress& p) {
      if (std::string(p.phase) == "observations" && p.done >= p.total / 2) {
        const char c = 'x';
        if (write(ready[1], &c, 1) != 1) _exit(3);
        char ignored;
        // Wait here to be killed (the parent never writes): the kill lands mid-transaction.
        while (read(hold[0], &ignored, 1) != 0) {
        }
        _exit(4);
      }
    };
    try {
      store.AddRichSession(second, w);
    } catch (...) {
      _exit(5);
    }
    _exit(6);  // the transaction must not complete
  }
  close(ready[1]);
  close(hold[0]);
  char c = 0;
  const ssize_t got = read(ready[0], &c, 1);
  ASSERT_EQ(got, 1) << "the writer died before reaching the middle of its transaction";
  const auto wal_size = fs::file_size(path_.string() + "-wal");
  ASSERT_EQ(kill(child, SIGKILL), 0);
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  EXPECT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL);
  close(ready[0]);
  close(hold[1]);
  EXPECT_GT(wal_size, 256u << 10) << "the killed transaction left no frames in the log";

  {
    const MapStore store = MapStore::Open(path_, OpenMode::kReadOnly);
    EXPECT_EQ(store.version(), 1);
    store.CheckIntegrity();
    const Map m = store.Load();  // checks the invariants
    EXPECT_EQ(m.sessions().size(), 1u);
    EXPECT_EQ(m.observations().size(), observations_before);
  }
  // The store is writable again, and the interrupted session can be committed now.
  MapStore store = MapStore::Open(path_, OpenMode::kOpenExisting);
  const RichSessionIds ids = store.AddRichSession(second);
  EXPECT_EQ(ids.version, 2);
  EXPECT_EQ(store.Load().observations().size(), observations_before + second.observations.size());
}

}  // namespace
}  // namespace perennial::map
