#include "perennial/map/map_store.h"

#include <algorithm>
#include <bit>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <numeric>
#include <tuple>
#include <type_traits>

#include "perennial/common/error.h"
#include "applied_commits.h"
#include "perennial/map/invariants.h"
#include "sqlite_db.h"

namespace perennial::map {
namespace {

using internal::Db;
using internal::Statement;
using internal::Transaction;

constexpr const char* kMagic = "perennial-map";

constexpr const char* kSchema = R"sql(
CREATE TABLE meta (key TEXT PRIMARY KEY NOT NULL, value NOT NULL) WITHOUT ROWID;
CREATE TABLE versions (
  version INTEGER PRIMARY KEY, description TEXT NOT NULL, created_ns INTEGER NOT NULL);
CREATE TABLE sessions (
  id INTEGER PRIMARY KEY, name TEXT NOT NULL,
  kind TEXT NOT NULL CHECK (kind IN ('rich', 'observation')),
  start_ns INTEGER NOT NULL, end_ns INTEGER NOT NULL, decision TEXT NOT NULL,
  version INTEGER NOT NULL);
CREATE TABLE session_conditions (
  session INTEGER NOT NULL, key TEXT NOT NULL, value TEXT NOT NULL,
  PRIMARY KEY (session, key)) WITHOUT ROWID;
CREATE TABLE vertices (
  id INTEGER PRIMARY KEY, session INTEGER NOT NULL, stamp_ns INTEGER NOT NULL,
  qw REAL NOT NULL, qx REAL NOT NULL, qy REAL NOT NULL, qz REAL NOT NULL,
  tx REAL NOT NULL, ty REAL NOT NULL, tz REAL NOT NULL);
CREATE TABLE landmarks (
  id INTEGER PRIMARY KEY, session INTEGER NOT NULL,
  x REAL NOT NULL, y REAL NOT NULL, z REAL NOT NULL,
  descriptor_count INTEGER NOT NULL, descriptors BLOB NOT NULL,
  observation_count INTEGER NOT NULL);
CREATE TABLE observations (
  vertex INTEGER PRIMARY KEY, count INTEGER NOT NULL, records BLOB NOT NULL);
CREATE TABLE marks (
  landmark INTEGER NOT NULL, session INTEGER NOT NULL, count INTEGER NOT NULL,
  PRIMARY KEY (landmark, session)) WITHOUT ROWID;
)sql";
// Observations are stored as one block per vertex (the keyframe's keypoint observations, in
// (camera, keypoint) order) instead of one row per observation: a 5M-observation map is 10k rows
// instead of 5M, which makes Load several times faster (SQLite's per-row cost dominated it) and
// writes and removals likewise; nothing queries single observations by SQL. A block holds
// `count` records of kObservationRecordBytes, little-endian:
//   int64 landmark | uint32 keypoint | int32 camera | float32 x | float32 y
constexpr size_t kObservationRecordBytes = 24;

template <typename T>
void PutLe(uint8_t* out, T v) {
  static_assert(std::is_trivially_copyable_v<T>);
  uint8_t bytes[sizeof(T)];
  std::memcpy(bytes, &v, sizeof(T));
  if constexpr (std::endian::native == std::endian::big) std::reverse(bytes, bytes + sizeof(T));
  std::memcpy(out, bytes, sizeof(T));
}

template <typename T>
T GetLe(const uint8_t* in) {
  uint8_t bytes[sizeof(T)];
  std::memcpy(bytes, in, sizeof(T));
  if constexpr (std::endian::native == std::endian::big) std::reverse(bytes, bytes + sizeof(T));
  T v;
  std::memcpy(&v, bytes, sizeof(T));
  return v;
}

struct ObservationRecord {
  int64_t landmark;
  uint32_t keypoint;
  int32_t camera;
  float x;
  float y;
};

void Encode(const ObservationRecord& r, uint8_t* out) {
  PutLe(out, r.landmark);
  PutLe(out + 8, r.keypoint);
  PutLe(out + 12, r.camera);
  PutLe(out + 16, r.x);
  PutLe(out + 20, r.y);
}

ObservationRecord Decode(const uint8_t* in) {
  return {GetLe<int64_t>(in), GetLe<uint32_t>(in + 8), GetLe<int32_t>(in + 12),
          GetLe<float>(in + 16), GetLe<float>(in + 20)};
}

// Number of records of a block, or throws InputError if its size does not match its count.
size_t BlockRecords(const std::filesystem::path& path, int64_t vertex, int64_t count,
                    size_t bytes) {
  if (count < 0 || bytes != static_cast<size_t>(count) * kObservationRecordBytes) {
    throw InputError("map file " + path.string() + " is damaged: the observation block of vertex " +
                     std::to_string(vertex) + " has " + std::to_string(bytes) + " bytes for " +
                     std::to_string(count) + " observations");
  }
  return static_cast<size_t>(count);
}

int64_t NowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

std::string Hex32(int64_t v) {
  char buf[16];
  std::snprintf(buf, sizeof(buf), "0x%08X", static_cast<unsigned>(static_cast<uint32_t>(v)));
  return buf;
}

class Reporter {
 public:
  explicit Reporter(const WriteOptions& options) : options_(options) {}
  void Phase(const char* phase, uint64_t total) {
    phase_ = phase;
    total_ = total;
    if (options_.progress) options_.progress({phase_, 0, total_});
  }
  void Row(uint64_t done) {
    if (options_.progress && options_.progress_every > 0 && done % options_.progress_every == 0) {
      options_.progress({phase_, done, total_});
    }
  }

 private:
  const WriteOptions& options_;
  const char* phase_ = "";
  uint64_t total_ = 0;
};

void ValidateSessionInfo(const SessionInfo& s, const char* what) {
  if (s.name.empty()) throw InputError(std::string(what) + ": the session name is empty");
  if (s.start_ns > s.end_ns) {
    throw InputError(std::string(what) + " '" + s.name + "': end_ns " + std::to_string(s.end_ns) +
                     " is before start_ns " + std::to_string(s.start_ns));
  }
  for (const auto& [key, value] : s.conditions) {
    if (key.empty()) throw InputError(std::string(what) + " '" + s.name + "': empty condition key");
  }
}

int64_t ReadMetaInt(Db* db, const char* key) {
  Statement s(db, "SELECT value FROM meta WHERE key = ?");
  s.Bind(1, std::string_view(key));
  if (!s.Step()) {
    throw InputError("map file " + db->path().string() + " is damaged: meta has no '" + key + "'");
  }
  return s.Int(0);
}

void WriteMeta(Db* db, const char* key, int64_t value) {
  Statement s(db, "INSERT OR REPLACE INTO meta (key, value) VALUES (?, ?)");
  s.Bind(1, std::string_view(key));
  s.Bind(2, value);
  s.Run();
}

// Reads the SQLite file header directly, so that files that are not Perennial maps are rejected
// before SQLite touches them (even a read-only SQLite connection to a WAL-mode file creates the
// -wal and -shm files next to it). Only valid while no write-ahead log is pending: a map whose
// creation is still only in the log has the application id there, not yet in the file.
void InspectHeader(const std::filesystem::path& path) {
  std::error_code ec;
  const auto wal_size = std::filesystem::file_size(path.string() + "-wal", ec);
  if (!ec && wal_size > 0) return;
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) throw InputError("cannot read map file " + path.string());
  unsigned char header[100] = {};
  const size_t n = std::fread(header, 1, sizeof(header), f);
  std::fclose(f);
  if (n == 0) throw InputError(path.string() + " is not a Perennial map: the file is empty");
  static constexpr char kSqliteMagic[] = "SQLite format 3";  // 16 bytes with the terminating 0
  if (n < sizeof(header) || std::memcmp(header, kSqliteMagic, sizeof(kSqliteMagic)) != 0) {
    throw InputError(path.string() +
                     " is not a Perennial map: it is not an SQLite database (no SQLite header)");
  }
  // The application id is the big-endian 32-bit integer at offset 68.
  const int64_t app_id =
      static_cast<int32_t>((uint32_t{header[68]} << 24) | (uint32_t{header[69]} << 16) |
                           (uint32_t{header[70]} << 8) | uint32_t{header[71]});
  if (app_id != kApplicationId) {
    throw InputError(path.string() + " is not a Perennial map: its SQLite application_id is " +
                     Hex32(app_id) + ", a Perennial map has " + Hex32(kApplicationId) +
                     (app_id == 0 ? " (an SQLite database of another application?)" : ""));
  }
}

// Inspects an existing file through a read-only connection: nothing is written to it.
void InspectExisting(const std::filesystem::path& path) {
  InspectHeader(path);
  Db db(path, SQLITE_OPEN_READONLY);
  const int64_t app_id = db.QueryInt("PRAGMA application_id");
  if (app_id != kApplicationId) {
    throw InputError(path.string() + " is not a Perennial map: its SQLite application_id is " +
                     Hex32(app_id) + ", a Perennial map has " + Hex32(kApplicationId) +
                     (app_id == 0 ? " (an SQLite database of another application?)" : ""));
  }
  if (!db.TableExists("meta")) {
    throw InputError("map file " + path.string() + " is damaged: it has no meta table");
  }
  Statement magic(&db, "SELECT value FROM meta WHERE key = 'magic'");
  if (!magic.Step() || magic.Text(0) != kMagic) {
    throw InputError("map file " + path.string() + " is damaged: its meta magic is not '" + kMagic +
                     "'");
  }
  const int64_t schema = ReadMetaInt(&db, "schema_version");
  if (schema > kSchemaVersion) {
    throw InputError("map file " + path.string() + " has schema version " + std::to_string(schema) +
                     ", newer than the version " + std::to_string(kSchemaVersion) +
                     " this build reads: use a newer Perennial");
  }
  if (schema < 1) {
    throw InputError("map file " + path.string() + " has invalid schema version " +
                     std::to_string(schema));
  }
}

void ConfigureWriter(Db* db, const StoreOptions& options) {
  // FULL makes a commit durable across power loss too (one fsync of the log per commit, and
  // commits are whole sessions, so rare).
  db->Exec("PRAGMA synchronous = FULL");
  // A negative cache_size is in KiB.
  db->Exec("PRAGMA cache_size = -" +
           std::to_string(std::max<int64_t>(1, options.cache_bytes >> 10)));
}

Pose NormalizedPose(const Pose& p, size_t index) {
  const double n = p.rotation.norm();
  if (!p.rotation.coeffs().allFinite() || !p.translation.allFinite() || !(n > 1e-12)) {
    throw InputError("vertex " + std::to_string(index) +
                     " of the rich session has a non-finite pose or a zero rotation quaternion");
  }
  Pose out = p;
  out.rotation.coeffs() /= n;
  return out;
}

}  // namespace

struct MapStore::Impl {
  std::filesystem::path path;
  bool read_only = false;
  std::unique_ptr<Db> db;
};

MapStore::MapStore(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
MapStore::MapStore(MapStore&&) noexcept = default;
MapStore& MapStore::operator=(MapStore&&) noexcept = default;
MapStore::~MapStore() = default;

const std::filesystem::path& MapStore::path() const { return impl_->path; }
bool MapStore::read_only() const { return impl_->read_only; }

StaleVersionError::StaleVersionError(MapVersion expected, MapVersion actual)
    : Error("the map is at version " + std::to_string(actual) + ", not at the expected version " +
            std::to_string(expected)),
      expected_(expected),
      actual_(actual) {}

bool StoreOptions::Check(std::string* why) const {
  if (cache_bytes < 4096) {
    if (why) *why = "cache_bytes must be >= 4096, got " + std::to_string(cache_bytes);
    return false;
  }
  return true;
}

MapStore MapStore::Open(const std::filesystem::path& path, OpenMode mode,
                        const StoreOptions& options) {
  std::string why;
  if (!options.Check(&why)) throw InputError("StoreOptions: " + why);
  auto impl = std::make_unique<Impl>();
  impl->path = path;
  std::error_code ec;
  const bool exists = std::filesystem::exists(path, ec);
  if (mode == OpenMode::kCreate) {
    if (exists) {
      throw InputError("cannot create map " + path.string() + ": the file already exists");
    }
    impl->db = std::make_unique<Db>(path, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE);
    Db* db = impl->db.get();
    {
      Statement wal(db, "PRAGMA journal_mode = WAL");
      if (!wal.Step() || wal.Text(0) != "wal") {
        throw Error("map file " + path.string() + ": cannot switch to write-ahead-log mode");
      }
    }
    ConfigureWriter(db, options);
    Transaction tx(db);
    db->Exec(kSchema);
    db->Exec("PRAGMA application_id = " + std::to_string(kApplicationId));
    {
      Statement s(db, "INSERT INTO meta (key, value) VALUES ('magic', ?)");
      s.Bind(1, std::string_view(kMagic));
      s.Run();
    }
    WriteMeta(db, "schema_version", kSchemaVersion);
    WriteMeta(db, "map_version", 0);
    WriteMeta(db, "next_session_id", 1);
    WriteMeta(db, "next_vertex_id", 1);
    WriteMeta(db, "next_landmark_id", 1);
    Statement v(db, "INSERT INTO versions (version, description, created_ns) VALUES (0, ?, ?)");
    v.Bind(1, std::string_view("create empty map"));
    v.Bind(2, NowNs());
    v.Run();
    tx.Commit();
    return MapStore(std::move(impl));
  }
  if (!exists) throw NotFoundError("map file " + path.string() + " does not exist");
  if (!std::filesystem::is_regular_file(path, ec)) {
    throw InputError("map path " + path.string() + " is not a regular file");
  }
  InspectExisting(path);
  impl->read_only = mode == OpenMode::kReadOnly;
  impl->db =
      std::make_unique<Db>(path, impl->read_only ? SQLITE_OPEN_READONLY : SQLITE_OPEN_READWRITE);
  if (!impl->read_only) ConfigureWriter(impl->db.get(), options);
  return MapStore(std::move(impl));
}

MapVersion MapStore::version() const { return ReadMetaInt(impl_->db.get(), "map_version"); }

std::vector<VersionRecord> MapStore::Versions() const {
  Statement s(impl_->db.get(),
              "SELECT version, description, created_ns FROM versions ORDER BY version");
  std::vector<VersionRecord> out;
  while (s.Step()) out.push_back({s.Int(0), s.Text(1), s.Int(2)});
  return out;
}

std::optional<MapVersion> MapStore::AppliedCommit(const std::string& commit_id) const {
  return internal::FindCommitId(impl_->db.get(), commit_id);
}

namespace {

// Before a mutation computes anything. A map opened for writing can still be read-only: SQLite
// opens a file it may not write (permissions, a read-only file system) for reading only.
void RequireWritable(const MapStore& store, Db* db) {
  if (store.read_only()) {
    throw InputError("map file " + store.path().string() + " was opened read-only");
  }
  if (sqlite3_db_readonly(db->handle(), "main") == 1) {
    const std::string problem = internal::WriteProblem(store.path());
    throw InputError(
        "map file " + store.path().string() + " cannot be written: " +
        (problem.empty() ? std::string("SQLite opened it for reading only") : problem) +
        "; nothing was written, the map stays at its version");
  }
}

SessionId InsertSession(Db* db, const SessionInfo& info, SessionKind kind, MapVersion version) {
  const SessionId id(ReadMetaInt(db, "next_session_id"));
  Statement s(db,
              "INSERT INTO sessions (id, name, kind, start_ns, end_ns, decision, version) "
              "VALUES (?, ?, ?, ?, ?, ?, ?)");
  s.Bind(1, id.value());
  s.Bind(2, std::string_view(info.name));
  s.Bind(3, SessionKindName(kind));
  s.Bind(4, info.start_ns);
  s.Bind(5, info.end_ns);
  s.Bind(6, std::string_view(info.decision));
  s.Bind(7, version);
  s.Run();
  Statement c(db, "INSERT INTO session_conditions (session, key, value) VALUES (?, ?, ?)");
  for (const auto& [key, value] : info.conditions) {
    c.Bind(1, id.value());
    c.Bind(2, std::string_view(key));
    c.Bind(3, std::string_view(value));
    c.Run();
  }
  WriteMeta(db, "next_session_id", id.value() + 1);
  return id;
}

void CommitVersion(Db* db, MapVersion version, const std::string& description) {
  WriteMeta(db, "map_version", version);
  Statement v(db, "INSERT INTO versions (version, description, created_ns) VALUES (?, ?, ?)");
  v.Bind(1, version);
  v.Bind(2, std::string_view(description));
  v.Bind(3, NowNs());
  v.Run();
}

// The stored version, read inside the mutation's transaction; throws StaleVersionError when the
// options expect another one.
MapVersion StoredVersion(Db* db, const WriteOptions& options) {
  const MapVersion version = ReadMetaInt(db, "map_version");
  internal::RecordCommitId(db, options.commit_id, version);  // before staleness: commit.h
  if (options.expected_version && *options.expected_version != version) {
    throw StaleVersionError(*options.expected_version, version);
  }
  return version;
}

// Throws MissingLandmarkError naming the first id of `ids` (sorted, unique) that is not a stored
// landmark.
void RequireLandmarksExist(Db* db, const std::vector<LandmarkId>& ids, const char* what) {
  Statement s(db, "SELECT 1 FROM landmarks WHERE id = ?");
  for (const LandmarkId id : ids) {
    s.Bind(1, id.value());
    const bool found = s.Step();
    s.Reset();
    if (!found) {
      throw MissingLandmarkError(std::string(what) + " references landmark " +
                                     std::to_string(id.value()) + ", which is not in map " +
                                     db->path().string(),
                                 id);
    }
  }
}

// What AddRichSession derives from its input while checking it.
struct CheckedRichSession {
  std::vector<Pose> poses;             // rotations normalized
  std::vector<uint32_t> new_observed;  // observations per new landmark
  std::vector<uint32_t> order;         // observation indices in (vertex, camera, keypoint) order
  std::vector<LandmarkId> existing;    // re-observed landmarks, sorted, unique
  std::vector<std::pair<LandmarkId, uint32_t>> reobserved;  // id, added observations
};

CheckedRichSession CheckRich(const RichSessionInput& input) {
  ValidateSessionInfo(input.session, "rich session");
  const std::string label = "rich session '" + input.session.name + "'";
  if (input.vertices.empty()) throw InputError(label + " has no vertices");
  std::vector<Pose> poses;
  poses.reserve(input.vertices.size());
  for (size_t i = 0; i < input.vertices.size(); ++i) {
    poses.push_back(NormalizedPose(input.vertices[i].map_from_body, i));
  }
  for (size_t i = 0; i < input.landmarks.size(); ++i) {
    const NewLandmark& l = input.landmarks[i];
    if (!l.position_in_map.allFinite()) {
      throw InputError(label + ": new landmark " + std::to_string(i) +
                       " has a non-finite position");
    }
    if (l.descriptor_count == 0 || l.descriptors.empty() ||
        l.descriptors.size() % l.descriptor_count != 0) {
      throw InputError(label + ": new landmark " + std::to_string(i) + " has " +
                       std::to_string(l.descriptors.size()) + " descriptor bytes for " +
                       std::to_string(l.descriptor_count) + " descriptors");
    }
  }
  std::vector<uint32_t> new_observed(input.landmarks.size(), 0);
  std::vector<LandmarkId> existing;
  for (size_t i = 0; i < input.observations.size(); ++i) {
    const NewObservation& o = input.observations[i];
    const std::string which = label + ": observation " + std::to_string(i);
    if (o.vertex >= input.vertices.size()) {
      throw InputError(which + " references vertex index " + std::to_string(o.vertex) + " of " +
                       std::to_string(input.vertices.size()));
    }
    if (o.camera.value() < 0) throw InputError(which + " has a negative camera index");
    if (!std::isfinite(o.x) || !std::isfinite(o.y)) {
      throw InputError(which + " has non-finite pixel coordinates");
    }
    if (o.landmark.is_new()) {
      if (o.landmark.new_index() >= input.landmarks.size()) {
        throw InputError(which + " references new landmark index " +
                         std::to_string(o.landmark.new_index()) + " of " +
                         std::to_string(input.landmarks.size()));
      }
      ++new_observed[o.landmark.new_index()];
    } else {
      if (!o.landmark.existing_id().valid()) {
        throw InputError(which + " references invalid landmark id " +
                         std::to_string(o.landmark.existing_id().value()));
      }
      existing.push_back(o.landmark.existing_id());
    }
  }
  for (size_t i = 0; i < new_observed.size(); ++i) {
    if (new_observed[i] == 0) {
      throw InputError(label + ": new landmark " + std::to_string(i) + " is never observed");
    }
  }
  // Observations are written in key order (appending to the table's B-tree), which also finds
  // keypoints used twice.
  std::vector<uint32_t> order(input.observations.size());
  std::iota(order.begin(), order.end(), 0u);
  const auto key = [&](uint32_t i) {
    const NewObservation& o = input.observations[i];
    return std::make_tuple(o.vertex, o.camera.value(), o.keypoint);
  };
  std::sort(order.begin(), order.end(), [&](uint32_t a, uint32_t b) { return key(a) < key(b); });
  for (size_t k = 1; k < order.size(); ++k) {
    if (key(order[k]) == key(order[k - 1])) {
      const NewObservation& o = input.observations[order[k]];
      throw InputError(label + ": keypoint " + std::to_string(o.keypoint) + " of camera " +
                       std::to_string(o.camera.value()) + " at vertex index " +
                       std::to_string(o.vertex) + " is used by two observations");
    }
  }
  std::sort(existing.begin(), existing.end());
  std::vector<std::pair<LandmarkId, uint32_t>> reobserved;  // id, added observations
  for (const LandmarkId id : existing) {
    if (reobserved.empty() || reobserved.back().first != id) reobserved.emplace_back(id, 0);
    ++reobserved.back().second;
  }
  existing.erase(std::unique(existing.begin(), existing.end()), existing.end());
  return {std::move(poses), std::move(new_observed), std::move(order), std::move(existing),
          std::move(reobserved)};
}

}  // namespace

void CheckRichSessionInput(const RichSessionInput& input) { CheckRich(input); }

RichSessionIds MapStore::AddRichSession(const RichSessionInput& input,
                                        const WriteOptions& options) {
  RequireWritable(*this, impl_->db.get());
  const std::string label = "rich session '" + input.session.name + "'";
  const auto [poses, new_observed, order, existing, reobserved] = CheckRich(input);

  Db* db = impl_->db.get();
  Reporter report(options);
  Transaction tx(db);
  // The version first: a stale input's missing landmarks are a symptom of its staleness.
  const MapVersion version = StoredVersion(db, options) + 1;
  RequireLandmarksExist(db, existing, label.c_str());
  RichSessionIds ids;
  ids.version = version;
  ids.session = InsertSession(db, input.session, SessionKind::kRich, version);

  const int64_t first_vertex = ReadMetaInt(db, "next_vertex_id");
  report.Phase("vertices", input.vertices.size());
  {
    Statement s(db,
                "INSERT INTO vertices (id, session, stamp_ns, qw, qx, qy, qz, tx, ty, tz) "
                "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?)");
    for (size_t i = 0; i < input.vertices.size(); ++i) {
      const VertexId id(first_vertex + static_cast<int64_t>(i));
      const Pose& p = poses[i];
      s.Bind(1, id.value());
      s.Bind(2, ids.session.value());
      s.Bind(3, input.vertices[i].stamp_ns);
      s.Bind(4, p.rotation.w());
      s.Bind(5, p.rotation.x());
      s.Bind(6, p.rotation.y());
      s.Bind(7, p.rotation.z());
      s.Bind(8, p.translation.x());
      s.Bind(9, p.translation.y());
      s.Bind(10, p.translation.z());
      s.Run();
      ids.vertices.push_back(id);
      report.Row(i + 1);
    }
  }
  WriteMeta(db, "next_vertex_id", first_vertex + static_cast<int64_t>(input.vertices.size()));

  const int64_t first_landmark = ReadMetaInt(db, "next_landmark_id");
  report.Phase("landmarks", input.landmarks.size());
  {
    Statement s(db,
                "INSERT INTO landmarks (id, session, x, y, z, descriptor_count, descriptors, "
                "observation_count) VALUES (?, ?, ?, ?, ?, ?, ?, ?)");
    for (size_t i = 0; i < input.landmarks.size(); ++i) {
      const NewLandmark& l = input.landmarks[i];
      const LandmarkId id(first_landmark + static_cast<int64_t>(i));
      s.Bind(1, id.value());
      s.Bind(2, ids.session.value());
      s.Bind(3, l.position_in_map.x());
      s.Bind(4, l.position_in_map.y());
      s.Bind(5, l.position_in_map.z());
      s.Bind(6, static_cast<int64_t>(l.descriptor_count));
      s.BindBlob(7, l.descriptors);
      s.Bind(8, static_cast<int64_t>(new_observed[i]));
      s.Run();
      ids.landmarks.push_back(id);
      report.Row(i + 1);
    }
  }
  WriteMeta(db, "next_landmark_id", first_landmark + static_cast<int64_t>(input.landmarks.size()));

  report.Phase("observations", order.size());
  {
    Statement s(db, "INSERT INTO observations (vertex, count, records) VALUES (?, ?, ?)");
    std::vector<uint8_t> block;
    size_t k = 0;
    while (k < order.size()) {
      const uint32_t vertex = input.observations[order[k]].vertex;
      block.clear();
      for (; k < order.size() && input.observations[order[k]].vertex == vertex; ++k) {
        const NewObservation& o = input.observations[order[k]];
        const ObservationRecord r{o.landmark.is_new()
                                      ? ids.landmarks[o.landmark.new_index()].value()
                                      : o.landmark.existing_id().value(),
                                  o.keypoint, o.camera.value(), o.x, o.y};
        block.resize(block.size() + kObservationRecordBytes);
        Encode(r, block.data() + block.size() - kObservationRecordBytes);
        report.Row(k + 1);
      }
      s.Bind(1, ids.vertices[vertex].value());
      s.Bind(2, static_cast<int64_t>(block.size() / kObservationRecordBytes));
      s.BindBlob(3, block);
      s.Run();
    }
  }
  {
    Statement s(db, "UPDATE landmarks SET observation_count = observation_count + ? WHERE id = ?");
    for (const auto& [id, added] : reobserved) {
      s.Bind(1, static_cast<int64_t>(added));
      s.Bind(2, id.value());
      s.Run();
    }
  }
  CommitVersion(db, version,
                "add rich session " + std::to_string(ids.session.value()) + " '" +
                    input.session.name + "': " + std::to_string(input.vertices.size()) +
                    " vertices, " + std::to_string(input.landmarks.size()) + " new landmarks, " +
                    std::to_string(input.observations.size()) + " observations (" +
                    std::to_string(existing.size()) + " existing landmarks re-observed)");
  tx.Commit();
  return ids;
}

namespace {

// The marked landmarks, sorted.
std::vector<LandmarkId> CheckObservation(const ObservationSessionInput& input) {
  ValidateSessionInfo(input.session, "observation session");
  const std::string label = "observation session '" + input.session.name + "'";
  std::vector<LandmarkId> ids;
  ids.reserve(input.marks.size());
  for (const Mark& m : input.marks) {
    if (!m.landmark.valid()) {
      throw InputError(label + " marks invalid landmark id " + std::to_string(m.landmark.value()));
    }
    if (m.count == 0) {
      throw InputError(label + " marks landmark " + std::to_string(m.landmark.value()) +
                       " with count 0");
    }
    ids.push_back(m.landmark);
  }
  std::sort(ids.begin(), ids.end());
  const auto dup = std::adjacent_find(ids.begin(), ids.end());
  if (dup != ids.end()) {
    throw InputError(label + " marks landmark " + std::to_string(dup->value()) + " twice");
  }
  return ids;
}

}  // namespace

void CheckObservationSessionInput(const ObservationSessionInput& input) { CheckObservation(input); }

ObservationSessionIds MapStore::AddObservationSession(const ObservationSessionInput& input,
                                                      const WriteOptions& options) {
  RequireWritable(*this, impl_->db.get());
  const std::vector<LandmarkId> ids = CheckObservation(input);
  const std::string label = "observation session '" + input.session.name + "'";

  Db* db = impl_->db.get();
  Reporter report(options);
  Transaction tx(db);
  const MapVersion version = StoredVersion(db, options) + 1;
  RequireLandmarksExist(db, ids, label.c_str());
  ObservationSessionIds out;
  out.version = version;
  out.session = InsertSession(db, input.session, SessionKind::kObservation, version);
  report.Phase("marks", input.marks.size());
  {
    Statement s(db, "INSERT INTO marks (landmark, session, count) VALUES (?, ?, ?)");
    for (size_t i = 0; i < input.marks.size(); ++i) {
      s.Bind(1, input.marks[i].landmark.value());
      s.Bind(2, out.session.value());
      s.Bind(3, static_cast<int64_t>(input.marks[i].count));
      s.Run();
      report.Row(i + 1);
    }
  }
  CommitVersion(db, version,
                "add observation session " + std::to_string(out.session.value()) + " '" +
                    input.session.name + "': " + std::to_string(input.marks.size()) + " marks");
  tx.Commit();
  return out;
}

MapVersion MapStore::RemoveLandmarks(const std::set<LandmarkId>& landmarks,
                                     const std::string& description, const WriteOptions& options) {
  RequireWritable(*this, impl_->db.get());
  Db* db = impl_->db.get();
  if (landmarks.empty()) return StoredVersion(db, options);
  for (const LandmarkId id : landmarks) {
    if (!id.valid()) {
      throw InputError("RemoveLandmarks: invalid landmark id " + std::to_string(id.value()));
    }
  }
  Reporter report(options);
  Transaction tx(db);
  const MapVersion version = StoredVersion(db, options) + 1;
  RequireLandmarksExist(db, std::vector<LandmarkId>(landmarks.begin(), landmarks.end()),
                        "RemoveLandmarks");
  db->Exec("CREATE TEMP TABLE IF NOT EXISTS removed_landmarks (id INTEGER PRIMARY KEY)");
  db->Exec("DELETE FROM temp.removed_landmarks");
  report.Phase("remove", landmarks.size());
  {
    Statement s(db, "INSERT INTO temp.removed_landmarks (id) VALUES (?)");
    uint64_t done = 0;
    for (const LandmarkId id : landmarks) {
      s.Bind(1, id.value());
      s.Run();
      report.Row(++done);
    }
  }
  {
    // Rewrite the observation blocks that hold removed landmarks, a batch of vertices at a time
    // (the reading statement is finished before its rows are updated).
    const std::vector<LandmarkId> sorted(landmarks.begin(), landmarks.end());
    const auto removed = [&](int64_t id) {
      return std::binary_search(sorted.begin(), sorted.end(), LandmarkId(id));
    };
    Statement read(db,
                   "SELECT vertex, count, records FROM observations WHERE vertex > ? "
                   "ORDER BY vertex LIMIT 256");
    Statement update(db, "UPDATE observations SET count = ?, records = ? WHERE vertex = ?");
    int64_t after = std::numeric_limits<int64_t>::min();
    std::vector<std::pair<int64_t, std::vector<uint8_t>>> changed;
    for (bool more = true; more;) {
      more = false;
      changed.clear();
      read.Bind(1, after);
      while (read.Step()) {
        more = true;
        after = read.Int(0);
        const auto blob = read.Blob(2);
        const size_t n = BlockRecords(impl_->path, after, read.Int(1), blob.size());
        std::vector<uint8_t> kept;
        for (size_t i = 0; i < n; ++i) {
          const uint8_t* rec = blob.data() + i * kObservationRecordBytes;
          if (!removed(GetLe<int64_t>(rec)))
            kept.insert(kept.end(), rec, rec + kObservationRecordBytes);
        }
        if (kept.size() != blob.size()) changed.emplace_back(after, std::move(kept));
      }
      read.Reset();
      for (const auto& [vertex, kept] : changed) {
        update.Bind(1, static_cast<int64_t>(kept.size() / kObservationRecordBytes));
        update.BindBlob(2, kept);
        update.Bind(3, vertex);
        update.Run();
      }
    }
  }
  db->Exec("DELETE FROM marks WHERE landmark IN (SELECT id FROM temp.removed_landmarks)");
  db->Exec("DELETE FROM landmarks WHERE id IN (SELECT id FROM temp.removed_landmarks)");
  db->Exec("DELETE FROM temp.removed_landmarks");
  CommitVersion(db, version,
                "remove " + std::to_string(landmarks.size()) + " landmarks" +
                    (description.empty() ? std::string() : ": " + description));
  tx.Commit();
  return version;
}

Map MapStore::Load(const LoadOptions& options) const {
  Db* db = impl_->db.get();
  MapData data;
  MapVersion version = 0;
  {
    // One read transaction: every table is read at the same version, even while a writer commits.
    Transaction tx(db, "BEGIN");
    version = ReadMetaInt(db, "map_version");
    {
      Statement s(db,
                  "SELECT id, name, kind, start_ns, end_ns, decision FROM sessions ORDER BY id");
      while (s.Step()) {
        Session session;
        session.id = SessionId(s.Int(0));
        session.name = s.Text(1);
        const std::string kind = s.Text(2);
        if (kind != "rich" && kind != "observation") {
          throw InputError("map file " + impl_->path.string() + " is damaged: session " +
                           std::to_string(session.id.value()) + " has kind '" + kind + "'");
        }
        session.kind = ParseSessionKind(kind);
        session.start_ns = s.Int(3);
        session.end_ns = s.Int(4);
        session.decision = s.Text(5);
        data.sessions.push_back(std::move(session));
      }
    }
    {
      Statement s(db, "SELECT session, key, value FROM session_conditions ORDER BY session");
      size_t cursor = 0;
      while (s.Step()) {
        const SessionId id(s.Int(0));
        while (cursor < data.sessions.size() && data.sessions[cursor].id < id) ++cursor;
        if (cursor == data.sessions.size() || data.sessions[cursor].id != id) {
          throw InputError("map file " + impl_->path.string() +
                           " is damaged: a condition references missing session " +
                           std::to_string(id.value()));
        }
        data.sessions[cursor].conditions[s.Text(1)] = s.Text(2);
      }
    }
    data.vertices.reserve(static_cast<size_t>(db->QueryInt("SELECT count(*) FROM vertices")));
    {
      Statement s(db,
                  "SELECT id, session, stamp_ns, qw, qx, qy, qz, tx, ty, tz FROM vertices "
                  "ORDER BY id");
      while (s.Step()) {
        Vertex v;
        v.id = VertexId(s.Int(0));
        v.session = SessionId(s.Int(1));
        v.stamp_ns = s.Int(2);
        v.map_from_body.rotation = Eigen::Quaterniond(s.Real(3), s.Real(4), s.Real(5), s.Real(6));
        v.map_from_body.translation = Eigen::Vector3d(s.Real(7), s.Real(8), s.Real(9));
        data.vertices.push_back(v);
      }
    }
    data.landmarks.reserve(static_cast<size_t>(db->QueryInt("SELECT count(*) FROM landmarks")));
    {
      Statement s(db,
                  "SELECT id, session, x, y, z, descriptor_count, descriptors, observation_count "
                  "FROM landmarks ORDER BY id");
      while (s.Step()) {
        Landmark l;
        l.id = LandmarkId(s.Int(0));
        l.created_by = SessionId(s.Int(1));
        l.position_in_map = Eigen::Vector3d(s.Real(2), s.Real(3), s.Real(4));
        l.descriptor_count = static_cast<uint32_t>(s.Int(5));
        const auto blob = s.Blob(6);
        l.descriptors.assign(blob.begin(), blob.end());
        l.observation_count = static_cast<uint32_t>(s.Int(7));
        data.landmarks.push_back(std::move(l));
      }
    }
    data.observations.reserve(static_cast<size_t>(
        std::max<int64_t>(0, db->QueryInt("SELECT sum(count) FROM observations"))));
    {
      Statement s(db, "SELECT vertex, count, records FROM observations ORDER BY vertex");
      while (s.Step()) {
        const VertexId vertex(s.Int(0));
        const auto blob = s.Blob(2);
        const size_t n = BlockRecords(impl_->path, vertex.value(), s.Int(1), blob.size());
        for (size_t i = 0; i < n; ++i) {
          const ObservationRecord r = Decode(blob.data() + i * kObservationRecordBytes);
          data.observations.push_back(
              {vertex, LandmarkId(r.landmark), CameraIndex(r.camera), r.keypoint, r.x, r.y});
        }
      }
    }
    {
      // In key order, like every other table (ApplyDelta's result order).
      Statement s(db, "SELECT landmark, session, count FROM marks ORDER BY landmark, session");
      while (s.Step()) {
        data.marks.push_back(
            {LandmarkId(s.Int(0)), SessionId(s.Int(1)), static_cast<uint32_t>(s.Int(2))});
      }
    }
  }
  Map map(std::move(data), version, options.map);
  if (options.check_invariants) CheckInvariants(map);
  return map;
}

std::vector<LandmarkId> MapStore::CandidateLandmarks(const Eigen::Vector3d& position_in_map,
                                                     double radius_m) const {
  Db* db = impl_->db.get();
  std::vector<LandmarkId> out;
  if (!(radius_m >= 0.0) || !position_in_map.allFinite()) return out;
  Transaction tx(db, "BEGIN");
  Statement vertices(db,
                     "SELECT id, tx, ty, tz FROM vertices WHERE tx BETWEEN ? AND ? AND "
                     "ty BETWEEN ? AND ? AND tz BETWEEN ? AND ?");
  for (int axis = 0; axis < 3; ++axis) {
    vertices.Bind(1 + 2 * axis, position_in_map[axis] - radius_m);
    vertices.Bind(2 + 2 * axis, position_in_map[axis] + radius_m);
  }
  Statement seen(db, "SELECT count, records FROM observations WHERE vertex = ?");
  while (vertices.Step()) {
    const Eigen::Vector3d p(vertices.Real(1), vertices.Real(2), vertices.Real(3));
    if ((p - position_in_map).squaredNorm() > radius_m * radius_m) continue;
    seen.Bind(1, vertices.Int(0));
    if (seen.Step()) {
      const auto blob = seen.Blob(1);
      const size_t n = BlockRecords(impl_->path, vertices.Int(0), seen.Int(0), blob.size());
      for (size_t i = 0; i < n; ++i) {
        out.emplace_back(GetLe<int64_t>(blob.data() + i * kObservationRecordBytes));
      }
    }
    seen.Reset();
  }
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

void MapStore::CheckIntegrity() const {
  Statement s(impl_->db.get(), "PRAGMA quick_check");
  if (!s.Step()) return;
  const std::string first = s.Text(0);
  if (first != "ok") {
    throw InputError("map file " + impl_->path.string() + " is corrupt: " + first);
  }
}

StoredContent ReadStoredContent(const std::filesystem::path& path) {
  const MapStore store = MapStore::Open(path, OpenMode::kReadOnly);
  store.CheckIntegrity();
  StoredContent c;
  c.version = store.version();
  for (const VersionRecord& v : store.Versions()) {
    c.versions.push_back(std::to_string(v.version) + ": " + v.description);
  }
  c.data = store.Load().data();  // Load runs CheckInvariants
  return c;
}

std::string FirstDifference(const StoredContent& got, const StoredContent& want) {
  if (got.version != want.version) {
    return "version " + std::to_string(got.version) + ", expected " + std::to_string(want.version);
  }
  if (got.versions != want.versions) {
    for (size_t i = 0; i < std::min(got.versions.size(), want.versions.size()); ++i) {
      if (got.versions[i] != want.versions[i]) {
        return "the version history differs: '" + got.versions[i] + "', expected '" + want.versions[i] + "'";
      }
    }
    return "the version history has " + std::to_string(got.versions.size()) + " versions, expected " +
           std::to_string(want.versions.size());
  }
  return FirstDifference(got.data, want.data);
}

}  // namespace perennial::map
