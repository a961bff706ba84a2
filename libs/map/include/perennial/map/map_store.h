#pragma once
// The map store: one SQLite file in write-ahead-log mode holding the multi-session map and its
// version history. Each mutation is one transaction that produces a new map version, so a session
// or a summarization is committed whole or not at all, also when the process dies midway.
//
// File layout (schema version 1): `meta` (magic, schema_version, map_version, next ids), `versions`
// (one row per committed version: description, time), `sessions`, `session_conditions`,
// `vertices`, `landmarks`, `observations` (one packed block of records per vertex, see
// map_store.cc) and `marks` (keyed by landmark, session). PRAGMA application_id is set to
// kApplicationId.
//
// A MapStore is the single writer of its file (several readers may open it concurrently). It is
// not thread-safe; use one object per thread.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "perennial/common/error.h"
#include "perennial/map/map.h"
#include "perennial/map/types.h"

namespace perennial::map {

// 'PRNL', stored in the SQLite header (PRAGMA application_id) and checked on open.
inline constexpr int32_t kApplicationId = 0x50524E4C;
inline constexpr int64_t kSchemaVersion = 1;

enum class OpenMode {
  kCreate,        // create a new map; the file must not exist
  kOpenExisting,  // open an existing map for reading and writing
  kReadOnly,      // open an existing map for reading only
};

// What a session is, without its id (assigned by the store).
struct SessionInfo {
  std::string name;
  int64_t start_ns = 0;
  int64_t end_ns = 0;
  std::map<std::string, std::string> conditions;
  std::string decision;
};

// A landmark referenced by an observation of a new rich session: either one that the session
// creates (an index into RichSessionInput::landmarks) or one already in the map (its id), which
// the session re-observes.
class LandmarkRef {
 public:
  static LandmarkRef New(uint32_t index) { return LandmarkRef(true, index); }
  static LandmarkRef Existing(LandmarkId id) { return LandmarkRef(false, id.value()); }
  bool is_new() const { return is_new_; }
  uint32_t new_index() const { return static_cast<uint32_t>(value_); }
  LandmarkId existing_id() const { return LandmarkId(value_); }

 private:
  LandmarkRef(bool is_new, int64_t value) : is_new_(is_new), value_(value) {}
  bool is_new_;
  int64_t value_;
};

struct NewVertex {
  int64_t stamp_ns = 0;
  Pose map_from_body;  // the rotation is normalized when stored
};

struct NewLandmark {
  Eigen::Vector3d position_in_map = Eigen::Vector3d::Zero();
  uint32_t descriptor_count = 1;
  std::vector<uint8_t> descriptors;  // descriptor_count descriptors of equal size, packed
};

struct NewObservation {
  uint32_t vertex = 0;  // index into RichSessionInput::vertices
  CameraIndex camera{0};
  uint32_t keypoint = 0;
  float x = 0.0f;
  float y = 0.0f;
  LandmarkRef landmark = LandmarkRef::New(0);
};

// A rich session: its vertices, the landmarks it triangulated, and the keypoint observations of
// both its new landmarks and existing ones. Every new landmark must be observed at least once.
struct RichSessionInput {
  SessionInfo session;
  std::vector<NewVertex> vertices;
  std::vector<NewLandmark> landmarks;
  std::vector<NewObservation> observations;
};

struct RichSessionIds {
  SessionId session;
  MapVersion version = 0;
  std::vector<VertexId> vertices;     // parallel to RichSessionInput::vertices
  std::vector<LandmarkId> landmarks;  // parallel to RichSessionInput::landmarks
};

struct Mark {
  LandmarkId landmark;
  uint32_t count = 1;  // >= 1: how often the landmark was matched during the session
};

// An observation session: the landmarks seen while localizing against the map, nothing else.
struct ObservationSessionInput {
  SessionInfo session;
  std::vector<Mark> marks;  // at most one per landmark
};

struct ObservationSessionIds {
  SessionId session;
  MapVersion version = 0;
};

// Progress of a mutation, reported from inside its transaction.
struct WriteProgress {
  const char* phase;  // "vertices", "landmarks", "observations", "marks", "remove"
  uint64_t done;
  uint64_t total;
};

struct WriteOptions {
  // Called from inside the transaction every `progress_every` rows and once per phase start.
  // The crash-safety test uses it to learn that a transaction is in flight.
  std::function<void(const WriteProgress&)> progress;
  uint64_t progress_every = 10000;
  // When set, the mutation writes only if the stored version is this one, checked inside its
  // transaction (so no other commit can come between), and otherwise throws StaleVersionError
  // without writing: a change computed on an older version is not applied blindly.
  std::optional<MapVersion> expected_version;
  // When not empty, the id of the commit this mutation applies (map/commit.h): recorded in the
  // file in the mutation's transaction, and checked before expected_version: a mutation whose id
  // is recorded already writes nothing and throws CommitAlreadyAppliedError (commit.h) naming
  // the version it made, so a commit sent again is not applied twice.
  std::string commit_id;
};

// A mutation with WriteOptions::expected_version found the map at another version.
class StaleVersionError : public Error {
 public:
  StaleVersionError(MapVersion expected, MapVersion actual);
  MapVersion expected() const { return expected_; }
  MapVersion actual() const { return actual_; }

 private:
  MapVersion expected_;
  MapVersion actual_;
};

// An input references a landmark id the stored map does not hold (never did, or it was removed
// since the input was computed). The store throws it before writing anything.
class MissingLandmarkError : public InputError {
 public:
  MissingLandmarkError(const std::string& what, LandmarkId landmark)
      : InputError(what), landmark_(landmark) {}
  LandmarkId landmark() const { return landmark_; }

 private:
  LandmarkId landmark_;
};

struct LoadOptions {
  MapOptions map;
  // Run CheckInvariants on the loaded map (linear in its size; see the store benchmark).
  bool check_invariants = true;
};

struct StoreOptions {
  // SQLite page cache of the connection. Large sessions write faster with a large cache; a
  // transaction that outgrows it spills uncommitted pages into the write-ahead log (still
  // atomic: they count only once the commit record follows).
  int64_t cache_bytes = int64_t{64} << 20;

  bool Check(std::string* why) const;
};

// The checks AddRichSession / AddObservationSession make before they write, on the input alone
// (everything but the existence of referenced landmarks, which needs the stored map): they throw
// the same InputError. For decoders of session payloads, which refuse what the store would.
void CheckRichSessionInput(const RichSessionInput& input);
void CheckObservationSessionInput(const ObservationSessionInput& input);

struct VersionRecord {
  MapVersion version = 0;
  std::string description;
  int64_t created_ns = 0;  // wall-clock time of the commit
};

class MapStore {
 public:
  // Opens or creates the map file at `path`. An existing file is first inspected through a
  // read-only connection, so a file that is not a Perennial map is never modified. Throws
  // NotFoundError when an existing map is asked for and the file does not exist, InputError when
  // the file exists for kCreate, is not an SQLite database, is an SQLite database of another
  // application, holds a newer schema than this build supports, or is corrupt (the message names
  // the path and the problem).
  //
  // kOpenExisting of a file this process may not write (its permissions, a read-only file system)
  // opens it for reading, as SQLite does: it loads, and each mutation throws InputError before
  // writing, naming the file and the cause. A write-ahead-log map cannot be opened at all, in any
  // mode, where SQLite can neither find nor create its -shm file (a read-only folder or file
  // system): InputError naming the folder or the file system. A mutation that finds the disk full
  // throws Error ("disk full", the free space) and leaves the previous version intact; the same
  // store can commit it once there is room.
  static MapStore Open(const std::filesystem::path& path, OpenMode mode,
                       const StoreOptions& options = {});

  MapStore(MapStore&&) noexcept;
  MapStore& operator=(MapStore&&) noexcept;
  ~MapStore();

  const std::filesystem::path& path() const;
  bool read_only() const;
  MapVersion version() const;
  std::vector<VersionRecord> Versions() const;
  // The version that the commit recorded under `commit_id` (WriteOptions::commit_id) made, or
  // nothing when no mutation under that id was committed: how a writer that died learns, on its
  // next run, which of its commits the map holds.
  std::optional<MapVersion> AppliedCommit(const std::string& commit_id) const;

  // Adds a rich session in one transaction; returns the ids the store assigned. Validates the
  // whole input first and throws InputError naming the problem without writing anything: empty
  // name, end before start, non-finite or zero-norm poses or positions, bad descriptors, an
  // observation of an unknown vertex index, new-landmark index or existing landmark id, a keypoint
  // used twice, a new landmark nobody observes (MissingLandmarkError for an existing landmark id
  // the map does not hold).
  RichSessionIds AddRichSession(const RichSessionInput& input, const WriteOptions& options = {});

  // Adds an observation session: its marks add it to the Z_l of the marked landmarks. Throws
  // InputError without writing for unknown landmarks (MissingLandmarkError), duplicate landmarks
  // or zero counts.
  ObservationSessionIds AddObservationSession(const ObservationSessionInput& input,
                                              const WriteOptions& options = {});

  // Deletes the landmarks with their observations and marks (vertices and sessions stay), as one
  // new version described by `description`. Throws InputError (MissingLandmarkError) without
  // writing if an id is unknown. Removing nothing commits nothing and returns the version.
  MapVersion RemoveLandmarks(const std::set<LandmarkId>& landmarks, const std::string& description,
                             const WriteOptions& options = {});

  // The whole map at the current version.
  Map Load(const LoadOptions& options = {}) const;

  // Candidate landmarks straight from the file (no Map): the landmarks observed from vertices
  // within radius_m of the point, sorted by id. For occasional queries; the Map's index is the fast
  // path.
  std::vector<LandmarkId> CandidateLandmarks(const Eigen::Vector3d& position_in_map,
                                             double radius_m) const;

  // Runs SQLite's page-level integrity check and throws InputError naming the first problem.
  // Linear in the file size; Open does not do it.
  void CheckIntegrity() const;

 private:
  struct Impl;
  explicit MapStore(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// What a map file holds, for comparing whole maps (the crash tests, bench/chaos): its version,
// the history of versions ("<version>: <description>"; the commit times differ between runs) and
// every record.
struct StoredContent {
  MapVersion version = 0;
  std::vector<std::string> versions;
  MapData data;
};

// The content of the map at `path`, opened read-only, after SQLite's integrity check and with the
// map's invariants checked (Load): throws what Open, CheckIntegrity and Load throw for a map that
// is not whole.
StoredContent ReadStoredContent(const std::filesystem::path& path);

// Where `got` first differs from `want` (the version, the history, then FirstDifference of the
// records), or empty when they are equal.
std::string FirstDifference(const StoredContent& got, const StoredContent& want);

}  // namespace perennial::map
