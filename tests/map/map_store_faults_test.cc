// Faults of the file under the map store during a commit: a map file this process may not write
// (its permissions, its folder's, a read-only file system) and a full disk. Each gives a clear
// error naming the file and the cause, leaves the previous version with its content exactly as it
// was, and once the cause is gone the same commit succeeds.
//
// Root ignores file permissions, so as root the permission tests drop CAP_DAC_OVERRIDE and
// CAP_DAC_READ_SEARCH from the thread's effective capabilities for their duration (without root
// the permissions apply as they are). The read-only file system and the full disk need mounts: a
// read-only bind mount and a small tmpfs, made in a private mount namespace of the test process
// (invisible outside it, gone with it) and undone in the test's teardown, also on failure. Those
// tests need root (CAP_SYS_ADMIN) and skip without it, saying so (in CI, which runs as root, a
// skip fails the run).
#include <fcntl.h>
#include <gtest/gtest.h>
#include <linux/capability.h>
#include <sched.h>
#include <sys/mount.h>
#include <sys/stat.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "perennial/common/error.h"
#include "perennial/map/commit.h"
#include "perennial/map/map_store.h"
#include "perennial/testing/data.h"

namespace perennial::map {
namespace {

namespace fs = std::filesystem;

// `vertices` vertices 1 m apart along x; landmark j is observed by camera 0 of every vertex as
// keypoint j (vertices * landmarks observations of 24 bytes each in the file).
RichSessionInput Session(const std::string& name, int vertices, int landmarks) {
  RichSessionInput in;
  in.session.name = name;
  in.session.start_ns = 1000;
  in.session.end_ns = 2000;
  in.session.conditions = {{"daylight", "night"}};
  in.session.decision = R"({"rms_m": 0.4})";
  for (int i = 0; i < vertices; ++i) {
    NewVertex v;
    v.stamp_ns = 1000 + i;
    v.map_from_body.translation = Eigen::Vector3d(i, 0.5 * i, 0.0);
    in.vertices.push_back(v);
  }
  for (int j = 0; j < landmarks; ++j) {
    NewLandmark l;
    l.position_in_map = Eigen::Vector3d(0.1 * j, 5.0, 1.0);
    l.descriptor_count = 1;
    for (int b = 0; b < 64; ++b) l.descriptors.push_back(static_cast<uint8_t>(j * 13 + b));
    in.landmarks.push_back(l);
    for (int i = 0; i < vertices; ++i) {
      NewObservation o;
      o.vertex = static_cast<uint32_t>(i);
      o.keypoint = static_cast<uint32_t>(j);
      o.x = 1.5f + static_cast<float>(j);
      o.y = 2.5f + static_cast<float>(i);
      o.landmark = LandmarkRef::New(static_cast<uint32_t>(j));
      in.observations.push_back(o);
    }
  }
  return in;
}

// A map's version, version history (without commit times) and records, read through `store`.
struct Content {
  MapVersion version = 0;
  std::vector<std::string> versions;
  MapData data;
  bool operator==(const Content&) const = default;
};

Content Read(const MapStore& store) {
  Content c;
  c.version = store.version();
  for (const VersionRecord& v : store.Versions()) {
    c.versions.push_back(std::to_string(v.version) + ": " + v.description);
  }
  c.data = store.Load().data();
  return c;
}

Content ReadFile(const fs::path& path) { return Read(MapStore::Open(path, OpenMode::kReadOnly)); }

// Runs `f`, expecting it to throw an exception of type E whose message holds every fragment.
template <typename E, typename F>
void ExpectThrowWith(F&& f, const std::vector<std::string>& fragments) {
  try {
    f();
    ADD_FAILURE() << "no exception; expected one naming: " << ::testing::PrintToString(fragments);
  } catch (const E& e) {
    const std::string what = e.what();
    for (const std::string& fragment : fragments) {
      EXPECT_NE(what.find(fragment), std::string::npos) << "'" << fragment << "' not in: " << what;
    }
  } catch (const std::exception& e) {
    ADD_FAILURE() << "an exception of another type: " << e.what();
  }
}

bool HasEffectiveCapability(int cap) {
  __user_cap_header_struct header{_LINUX_CAPABILITY_VERSION_3, 0};
  __user_cap_data_struct data[2] = {};
  if (syscall(SYS_capget, &header, data) != 0) return false;
  return (data[cap / 32].effective >> (cap % 32)) & 1u;
}

// While alive, file permissions apply to this thread even as root: CAP_DAC_OVERRIDE and
// CAP_DAC_READ_SEARCH are cleared from its effective set (they stay permitted, and are restored).
class PermissionsApply {
 public:
  PermissionsApply() {
    if (syscall(SYS_capget, &header_, saved_) != 0) {
      error_ = std::string("capget: ") + std::strerror(errno);
      return;
    }
    __user_cap_data_struct dropped[2] = {saved_[0], saved_[1]};
    for (const int cap : {CAP_DAC_OVERRIDE, CAP_DAC_READ_SEARCH}) {
      dropped[cap / 32].effective &= ~(1u << (cap % 32));
    }
    if (syscall(SYS_capset, &header_, dropped) != 0) {
      error_ = std::string("capset: ") + std::strerror(errno);
      return;
    }
    dropped_ = true;
  }
  ~PermissionsApply() {
    if (dropped_) syscall(SYS_capset, &header_, saved_);
  }
  PermissionsApply(const PermissionsApply&) = delete;
  PermissionsApply& operator=(const PermissionsApply&) = delete;
  const std::string& error() const { return error_; }

 private:
  __user_cap_header_struct header_{_LINUX_CAPABILITY_VERSION_3, 0};
  __user_cap_data_struct saved_[2] = {};
  bool dropped_ = false;
  std::string error_;
};

// Whether this process may write `p` (effective ids and capabilities).
bool Writable(const fs::path& p) { return faccessat(AT_FDCWD, p.c_str(), W_OK, AT_EACCESS) == 0; }

// A private mount namespace for the test process: mounts made in it are seen by nobody else and
// vanish with it. The destructor unmounts them, returns to the original namespace and working
// directory; a crash ends the namespace with the process.
class PrivateMounts {
 public:
  PrivateMounts() {
    original_ = open("/proc/self/ns/mnt", O_RDONLY | O_CLOEXEC);
    cwd_ = open(".", O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (original_ < 0 || cwd_ < 0) {
      error_ = std::string("cannot open /proc/self/ns/mnt or the working directory: ") +
               std::strerror(errno);
      return;
    }
    if (unshare(CLONE_NEWNS) != 0) {
      error_ = std::string("unshare(CLONE_NEWNS): ") + std::strerror(errno);
      return;
    }
    entered_ = true;
    if (mount("none", "/", nullptr, MS_REC | MS_PRIVATE, nullptr) != 0) {
      error_ = std::string("making / private in the new namespace: ") + std::strerror(errno);
    }
  }
  ~PrivateMounts() {
    for (auto it = mounted_.rbegin(); it != mounted_.rend(); ++it) umount2(it->c_str(), MNT_DETACH);
    if (entered_ && setns(original_, CLONE_NEWNS) != 0) {
      ADD_FAILURE() << "cannot return to the original mount namespace: " << std::strerror(errno);
    }
    if (cwd_ >= 0 && fchdir(cwd_) != 0) ADD_FAILURE() << "cannot return to the working directory";
    if (original_ >= 0) close(original_);
    if (cwd_ >= 0) close(cwd_);
  }
  PrivateMounts(const PrivateMounts&) = delete;
  PrivateMounts& operator=(const PrivateMounts&) = delete;

  const std::string& error() const { return error_; }

  // mount(2) at `target`; the error text on failure, empty on success.
  std::string Mount(const char* source, const fs::path& target, const char* type,
                    unsigned long flags, const char* data = nullptr) {
    if (mount(source, target.c_str(), type, flags, data) != 0) {
      return "mount " + std::string(source) + " on " + target.string() + ": " +
             std::strerror(errno);
    }
    if (mounted_.empty() || mounted_.back() != target) mounted_.push_back(target);
    return "";
  }

 private:
  int original_ = -1;
  int cwd_ = -1;
  bool entered_ = false;
  std::string error_;
  std::vector<fs::path> mounted_;
};

class MapStoreFaultsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = testing::TempDir("map_store_faults");
    path_ = dir_ / "map.db";
  }
  void TearDown() override {
    mounts_.reset();  // before the folders are removed
    std::error_code ec;
    for (const fs::path& p : restore_writable_)
      fs::permissions(p, fs::perms::owner_write, fs::perm_options::add, ec);
    if (!HasFailure()) fs::remove_all(dir_, ec);
  }

  // Skips the test, saying why, unless this process may mount file systems.
  bool CanMount() {
    if (geteuid() != 0 || !HasEffectiveCapability(CAP_SYS_ADMIN)) {
      skip_reason_ =
          "needs root (CAP_SYS_ADMIN) for a private mount namespace and its mounts; "
          "running as uid " +
          std::to_string(geteuid());
      return false;
    }
    mounts_.emplace();
    return true;
  }

  // A map at version 1 (one small rich session) at `path`, closed: no -wal or -shm file is left.
  Content MakeMap(const fs::path& path) {
    MapStore store = MapStore::Open(path, OpenMode::kCreate);
    store.AddRichSession(Session("first", 6, 20));
    return Read(store);
  }

  // Takes the write permission away from `p` until the teardown.
  void WriteProtect(const fs::path& p) {
    fs::permissions(p, fs::perms::owner_write | fs::perms::group_write | fs::perms::others_write,
                    fs::perm_options::remove);
    restore_writable_.push_back(p);
  }

  fs::path dir_;
  fs::path path_;
  std::optional<PrivateMounts> mounts_;
  std::vector<fs::path> restore_writable_;
  std::string skip_reason_;
};

// The commit a writer would send: a rich session on version 1.
Commit SecondSession(int vertices = 8, int landmarks = 30) {
  return Commit{1, Session("second", vertices, landmarks)};
}

TEST_F(MapStoreFaultsTest, WriteProtectedFileRefusesEveryMutationNamingTheCause) {
  const Content previous = MakeMap(path_);
  ASSERT_FALSE(fs::exists(path_.string() + "-wal"));
  WriteProtect(path_);  // 0444
  {
    const PermissionsApply permissions;
    ASSERT_EQ(permissions.error(), "");
    ASSERT_FALSE(Writable(path_)) << "the test cannot make " << path_ << " write-protected";
    // SQLite opens a file it may not write for reading only: the map opens and loads...
    MapStore store = MapStore::Open(path_, OpenMode::kOpenExisting);
    EXPECT_EQ(Read(store), previous);
    // ...and every mutation is refused before it writes, naming the file and the cause.
    const std::vector<std::string> cause = {path_.string(), "cannot be written",
                                            "not writable by this process (mode 0444)"};
    ExpectThrowWith<InputError>([&] { ApplyCommit(store, SecondSession()); }, cause);
    ExpectThrowWith<InputError>(
        [&] {
          store.AddObservationSession({{"seen", 0, 1, {}, ""}, {{LandmarkId(1), 2}}});
        },
        cause);
    ExpectThrowWith<InputError>([&] { store.RemoveLandmarks({LandmarkId(1)}, "summary"); }, cause);
    EXPECT_EQ(store.version(), 1);
    EXPECT_EQ(ReadFile(path_), previous);
  }
  // The read-only connection left the -shm file it created, with the map file's mode (SQLite
  // gives them the same): it is made writable too (root would not need it).
  for (const char* file : {"", "-wal", "-shm"}) {
    if (fs::exists(path_.string() + file)) {
      fs::permissions(path_.string() + file, fs::perms::owner_write, fs::perm_options::add);
    }
  }
  EXPECT_EQ(ReadFile(path_), previous);
  // Writable again: the same commit goes through.
  MapStore store = MapStore::Open(path_, OpenMode::kOpenExisting);
  const CommitOutcome outcome = ApplyCommit(store, SecondSession());
  EXPECT_TRUE(outcome.applied) << outcome.reason;
  EXPECT_EQ(outcome.version, 2);
  EXPECT_EQ(store.Load().sessions().size(), 2u);
}

TEST_F(MapStoreFaultsTest, UnwritableFolderIsNamedWhenTheLogCannotBeCreated) {
  const Content previous = MakeMap(path_);
  ASSERT_FALSE(fs::exists(path_.string() + "-wal"));
  ASSERT_FALSE(fs::exists(path_.string() + "-shm"));
  WriteProtect(dir_);  // 0555: the map file stays writable, but its -wal and -shm cannot be made
  {
    const PermissionsApply permissions;
    ASSERT_EQ(permissions.error(), "");
    ASSERT_FALSE(Writable(dir_)) << "the test cannot make " << dir_ << " write-protected";
    ASSERT_TRUE(Writable(path_));
    // A write-ahead-log map cannot be opened without its -shm index (SQLite), for writing nor for
    // reading: the error names the folder and why it matters.
    for (const OpenMode mode : {OpenMode::kOpenExisting, OpenMode::kReadOnly}) {
      ExpectThrowWith<InputError>([&] { MapStore::Open(path_, mode); },
                                  {path_.string(), "its folder " + dir_.string(),
                                   "is not writable by this process", "-shm"});
    }
    EXPECT_FALSE(fs::exists(path_.string() + "-wal"));
  }
  fs::permissions(dir_, fs::perms::owner_write, fs::perm_options::add);
  EXPECT_EQ(ReadFile(path_), previous);
  MapStore store = MapStore::Open(path_, OpenMode::kOpenExisting);
  EXPECT_TRUE(ApplyCommit(store, SecondSession()).applied);
  EXPECT_EQ(store.version(), 2);
}

TEST_F(MapStoreFaultsTest, ReadOnlyFileSystemRefusesTheCommitNamingTheCause) {
  if (!CanMount()) GTEST_SKIP() << skip_reason_;
  ASSERT_EQ(mounts_->error(), "");
  const fs::path rw = dir_ / "rw";
  const fs::path ro = dir_ / "ro";
  fs::create_directories(rw);
  fs::create_directories(ro);
  const Content previous = MakeMap(rw / "map.db");
  // The same folder, seen through a read-only bind mount.
  ASSERT_EQ(mounts_->Mount(rw.c_str(), ro, nullptr, MS_BIND), "");
  ASSERT_EQ(mounts_->Mount("none", ro, nullptr, MS_BIND | MS_REMOUNT | MS_RDONLY), "");
  const fs::path path = ro / "map.db";
  ASSERT_FALSE(Writable(path));
  // Without a -shm index next to it, SQLite cannot open the map on a read-only file system.
  ExpectThrowWith<InputError>([&] { MapStore::Open(path, OpenMode::kOpenExisting); },
                              {path.string(), "read-only file system"});
  {
    // While another connection holds the -wal and -shm files (a reader through the writable
    // path), the map opens through the read-only one, and a commit is refused.
    const MapStore reader = MapStore::Open(rw / "map.db", OpenMode::kReadOnly);
    MapStore store = MapStore::Open(path, OpenMode::kOpenExisting);
    EXPECT_EQ(Read(store), previous);
    ExpectThrowWith<InputError>([&] { ApplyCommit(store, SecondSession()); },
                                {path.string(), "cannot be written", "read-only file system"});
    EXPECT_EQ(Read(store), previous);
    EXPECT_EQ(Read(reader), previous);
  }
  // Through the writable path, the same commit goes through.
  MapStore store = MapStore::Open(rw / "map.db", OpenMode::kOpenExisting);
  EXPECT_TRUE(ApplyCommit(store, SecondSession()).applied);
  EXPECT_EQ(store.version(), 2);
}

// Fills the file system holding `dir` up to the last byte with a file `dir`/filler.
void FillUp(const fs::path& dir) {
  const fs::path filler = dir / "filler";
  const int fd = open(filler.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  ASSERT_GE(fd, 0) << std::strerror(errno);
  const std::vector<char> block(4096, 'f');
  for (size_t chunk = block.size(); chunk > 0;) {
    if (write(fd, block.data(), chunk) < 0) {
      ASSERT_EQ(errno, ENOSPC) << std::strerror(errno);
      chunk /= 2;  // the last partial block
    }
  }
  close(fd);
}

// A map on a 2 MiB tmpfs, filled up; a commit that needs more room than is left fails with
// "disk full" inside the transaction or at its COMMIT (a page cache of `cache_bytes` decides
// which: a small one spills the pages into the log while the rows are inserted), and leaves the
// previous version; once room is freed, the same store commits the same change.
void DiskFullCommit(PrivateMounts& mounts, const fs::path& dir, int64_t cache_bytes) {
  const fs::path fs_dir = dir / "small_fs";
  fs::create_directories(fs_dir);
  ASSERT_EQ(
      mounts.Mount("perennial-test", fs_dir, "tmpfs", MS_NOSUID | MS_NODEV, "size=2m,mode=0755"),
      "");
  const fs::path path = fs_dir / "map.db";
  MapStore store = MapStore::Open(path, OpenMode::kCreate, {.cache_bytes = cache_bytes});
  store.AddRichSession(Session("first", 6, 20));
  const Content previous = Read(store);
  FillUp(fs_dir);
  // 50 vertices x 400 landmarks: 480 KB of observations.
  const Commit commit = SecondSession(50, 400);
  ExpectThrowWith<Error>(
      [&] { ApplyCommit(store, commit); },
      {path.string(), "disk full", "no room left", "the map keeps its previous version"});
  EXPECT_EQ(Read(store), previous);
  EXPECT_EQ(ReadFile(path), previous);
  // Still full: a second try fails the same way and changes nothing.
  EXPECT_THROW(ApplyCommit(store, commit), Error);
  EXPECT_EQ(Read(store), previous);
  fs::remove(fs_dir / "filler");
  const CommitOutcome outcome = ApplyCommit(store, commit);
  EXPECT_TRUE(outcome.applied) << outcome.reason;
  EXPECT_EQ(outcome.version, 2);
  const Content after = ReadFile(path);
  EXPECT_EQ(after.version, 2);
  EXPECT_EQ(after.data.observations.size(),
            previous.data.observations.size() +
                std::get<RichSessionInput>(commit.change).observations.size());
}

TEST_F(MapStoreFaultsTest, DiskFullAtCommitKeepsThePreviousVersion) {
  if (!CanMount()) GTEST_SKIP() << skip_reason_;
  ASSERT_EQ(mounts_->error(), "");
  DiskFullCommit(*mounts_, dir_, StoreOptions{}.cache_bytes);
}

TEST_F(MapStoreFaultsTest, DiskFullInsideTheTransactionKeepsThePreviousVersion) {
  if (!CanMount()) GTEST_SKIP() << skip_reason_;
  ASSERT_EQ(mounts_->error(), "");
  DiskFullCommit(*mounts_, dir_, 32 << 10);
}

}  // namespace
}  // namespace perennial::map
