// `perennial map info` through the real binary.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <set>

#include "perennial/map/map_store.h"
#include "perennial/map/synthetic.h"
#include "perennial/testing/data.h"

namespace perennial::map {
namespace {

namespace fs = std::filesystem;

struct CliRun {
  int exit_code = -1;
  std::string out;
  std::string err;
};

CliRun Perennial(const std::string& args, const fs::path& dir) {
  const fs::path out = dir / "stdout.txt";
  const fs::path err = dir / "stderr.txt";
  const std::string cmd = "'" + testing::PerennialBin().string() + "' " + args + " > '" + out.string() +
                          "' 2> '" + err.string() + "'";
  const int status = std::system(cmd.c_str());
  CliRun r;
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  std::ifstream o(out), e(err);
  r.out.assign(std::istreambuf_iterator<char>(o), {});
  r.err.assign(std::istreambuf_iterator<char>(e), {});
  return r;
}

TEST(MapCliTest, InfoReportsVersionCountsAndSessions) {
  const fs::path dir = testing::TempDir("map_cli");
  const fs::path path = dir / "map.db";
  SyntheticMapOptions o;
  o.num_vertices = 300;
  o.num_landmarks = 3000;
  {
    MapStore store = MapStore::Open(path, OpenMode::kCreate);
    WriteSyntheticMap(o, &store);
  }
  const Map m = MapStore::Open(path, OpenMode::kReadOnly).Load();
  const CliRun r = Perennial("map info '" + path.string() + "'", dir);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json doc = nlohmann::json::parse(r.out);
  EXPECT_EQ(doc.at("version").get<int64_t>(), 5);  // 3 rich + 2 observation sessions
  EXPECT_EQ(doc.at("landmarks").get<size_t>(), 3000u);
  EXPECT_EQ(doc.at("vertices").get<size_t>(), 300u);
  EXPECT_EQ(doc.at("observations").get<size_t>(), m.observations().size());
  ASSERT_EQ(doc.at("sessions").size(), 5u);
  size_t observation_sessions = 0, created_total = 0;
  for (const auto& s : doc.at("sessions")) {
    const Session* session = m.FindSession(SessionId(s.at("id").get<int64_t>()));
    ASSERT_NE(session, nullptr);
    EXPECT_EQ(s.at("name").get<std::string>(), session->name);
    EXPECT_EQ(s.at("kind").get<std::string>(), SessionKindName(session->kind));
    // A session's landmarks: those whose Z_l holds it, counted here from the raw records.
    std::set<int64_t> in_zl;
    for (const Observation& ob : m.observations()) {
      if (m.FindVertex(ob.vertex)->session == session->id) in_zl.insert(ob.landmark.value());
    }
    for (const ObservationMark& mk : m.marks()) {
      if (mk.session == session->id) in_zl.insert(mk.landmark.value());
    }
    EXPECT_EQ(s.at("landmarks").get<size_t>(), in_zl.size()) << session->name;
    EXPECT_GT(in_zl.size(), 0u);
    // Its `created`: the landmarks it triangulated; none for an observation session.
    size_t created = 0;
    for (const Landmark& l : m.landmarks()) created += l.created_by == session->id;
    EXPECT_EQ(s.at("created").get<size_t>(), created) << session->name;
    if (session->kind == SessionKind::kObservation) {
      EXPECT_EQ(created, 0u);
    }
    created_total += created;
    observation_sessions += session->kind == SessionKind::kObservation;
  }
  EXPECT_EQ(observation_sessions, 2u);
  EXPECT_EQ(created_total, 3000u);  // every landmark has its rich session
  fs::remove_all(dir);
}

TEST(MapCliTest, MissingOrForeignFileIsAClearError) {
  const fs::path dir = testing::TempDir("map_cli");
  CliRun r = Perennial("map info '" + (dir / "absent.db").string() + "'", dir);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("perennial: error:"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("absent.db does not exist"), std::string::npos) << r.err;
  EXPECT_TRUE(r.out.empty());

  std::ofstream(dir / "notes.txt") << "not a map\n";
  r = Perennial("map info '" + (dir / "notes.txt").string() + "'", dir);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("notes.txt"), std::string::npos) << r.err;
  fs::remove_all(dir);
}

}  // namespace
}  // namespace perennial::map
