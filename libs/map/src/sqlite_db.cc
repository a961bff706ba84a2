#include "sqlite_db.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>

#include "perennial/common/error.h"

namespace perennial::map::internal {
namespace {

std::string Mode(const std::filesystem::path& p) {
  struct stat st {};
  if (::stat(p.c_str(), &st) != 0) return "?";
  char buf[8];
  std::snprintf(buf, sizeof(buf), "%04o", static_cast<unsigned>(st.st_mode & 07777));
  return buf;
}

// 0 when this process may write `p` (its effective ids and capabilities, as open() would check),
// else the errno: EROFS, EACCES, ENOENT, ... A probe that does not open the file: closing another
// descriptor of the map file would drop SQLite's POSIX locks on it.
int WriteDenied(const std::filesystem::path& p, int mode = W_OK) {
  return ::faccessat(AT_FDCWD, p.c_str(), mode, AT_EACCESS) == 0 ? 0 : errno;
}

bool OnReadOnlyFileSystem(const std::filesystem::path& p) {
  struct statvfs vfs {};
  return ::statvfs(p.c_str(), &vfs) == 0 && (vfs.f_flag & ST_RDONLY) != 0;
}

}  // namespace

std::string WriteProblem(const std::filesystem::path& path) {
  const std::filesystem::path dir = path.has_parent_path() ? path.parent_path() : ".";
  if (OnReadOnlyFileSystem(path) || OnReadOnlyFileSystem(dir)) {
    return "it is on a read-only file system";
  }
  bool missing = false;
  for (const char* suffix : {"-wal", "-shm"}) {
    const std::filesystem::path side(path.string() + suffix);
    const int e = WriteDenied(side);
    if (e == ENOENT) {
      missing = true;
    } else if (e != 0) {
      return "its " + std::string(suffix + 1) + " file " + side.string() +
             " is not writable by this process (mode " + Mode(side) + "): " + std::strerror(e);
    }
  }
  if (missing) {
    if (const int e = WriteDenied(dir, W_OK | X_OK); e != 0) {
      return "its folder " + dir.string() + " is not writable by this process (mode " +
             Mode(dir) + ": " + std::strerror(e) +
             "), so SQLite cannot create the write-ahead log " + path.string() +
             "-wal and its index " + path.string() +
             "-shm next to the file, which even reading a write-ahead-log map needs";
    }
  }
  if (const int e = WriteDenied(path); e != 0 && e != ENOENT) {
    return "the file is not writable by this process (mode " + Mode(path) + "): " +
           std::strerror(e);
  }
  return "";
}

std::string FreeSpace(const std::filesystem::path& path) {
  const std::filesystem::path dir = path.has_parent_path() ? path.parent_path() : ".";
  struct statvfs vfs {};
  if (::statvfs(dir.c_str(), &vfs) != 0) return "";
  const unsigned long long bytes =
      static_cast<unsigned long long>(vfs.f_bavail) * static_cast<unsigned long long>(vfs.f_frsize);
  return std::to_string(bytes) + " bytes free on its file system";
}

Db::Db(const std::filesystem::path& path, int flags) : path_(path) {
  const int rc = sqlite3_open_v2(path.c_str(), &db_, flags, nullptr);
  if (rc != SQLITE_OK) {
    const std::string message = db_ ? sqlite3_errmsg(db_) : sqlite3_errstr(rc);
    sqlite3_close(db_);
    db_ = nullptr;
    const std::string problem = (flags & SQLITE_OPEN_READWRITE) != 0 ? WriteProblem(path) : "";
    throw InputError("cannot open map file " + path.string() + ": " +
                     (problem.empty() ? message : problem + " (" + message + ")"));
  }
  sqlite3_extended_result_codes(db_, 1);
  // Another process (a reader, the previous writer) may hold the lock briefly; wait instead of
  // failing, but never forever.
  sqlite3_busy_timeout(db_, 10000);
}

Db::~Db() { sqlite3_close_v2(db_); }

void Db::Fail(int rc, const std::string& context) const {
  std::string message = sqlite3_errmsg(db_);
  if (message != sqlite3_errstr(rc)) message += std::string(" (") + sqlite3_errstr(rc) + ")";
  // The operating system's error behind an I/O failure, when SQLite kept it.
  const int os_error = sqlite3_system_errno(db_);
  const int primary = rc & 0xff;
  if (primary == SQLITE_CORRUPT || primary == SQLITE_NOTADB) {
    throw InputError("map file " + path_.string() + " is corrupt or not a database (" + context +
                     "): " + message);
  }
  if (primary == SQLITE_READONLY || primary == SQLITE_CANTOPEN) {
    const std::string problem = WriteProblem(path_);
    const std::string detail = " (" + context + "): " + message;
    if (primary == SQLITE_READONLY) {
      throw InputError("map file " + path_.string() +
                       (problem.empty() ? " is read-only" : " cannot be written: " + problem) +
                       detail);
    }
    if (!problem.empty()) {
      throw InputError("cannot open map file " + path_.string() + ": " + problem + detail);
    }
  }
  if (primary == SQLITE_FULL) {
    const std::string free = FreeSpace(path_);
    throw Error("map file " + path_.string() + ": disk full (" + context +
                "): the file system holding the map has no room left" +
                (free.empty() ? "" : " (" + free + ")") +
                "; the transaction is rolled back, the map keeps its previous version: " + message);
  }
  if (os_error != 0 && (primary == SQLITE_IOERR || primary == SQLITE_CANTOPEN)) {
    message += std::string(": ") + std::strerror(os_error);
  }
  throw Error("map file " + path_.string() + ": " + context + ": " + message);
}

void Db::Exec(const std::string& sql) {
  char* error = nullptr;
  const int rc = sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &error);
  sqlite3_free(error);
  if (rc != SQLITE_OK) Fail(rc, sql.substr(0, 60));
}

Statement Db::Prepare(const std::string& sql) { return Statement(this, sql); }

int64_t Db::QueryInt(const std::string& sql, int64_t fallback) {
  Statement s(this, sql);
  return s.Step() ? s.Int(0) : fallback;
}

bool Db::TableExists(const std::string& name) {
  Statement s(this, "SELECT 1 FROM sqlite_master WHERE type = 'table' AND name = ?");
  s.Bind(1, name);
  return s.Step();
}

Statement::Statement(Db* db, const std::string& sql) : db_(db), sql_(sql) {
  const int rc = sqlite3_prepare_v2(db->handle(), sql.c_str(), -1, &stmt_, nullptr);
  if (rc != SQLITE_OK) db->Fail(rc, "preparing " + sql.substr(0, 60));
}

Statement::Statement(Statement&& other) noexcept
    : db_(other.db_), stmt_(other.stmt_), sql_(std::move(other.sql_)) {
  other.stmt_ = nullptr;
}

Statement::~Statement() { sqlite3_finalize(stmt_); }

void Statement::Bind(int i, int64_t v) {
  const int rc = sqlite3_bind_int64(stmt_, i, v);
  if (rc != SQLITE_OK) db_->Fail(rc, "binding " + sql_.substr(0, 60));
}
void Statement::Bind(int i, double v) {
  const int rc = sqlite3_bind_double(stmt_, i, v);
  if (rc != SQLITE_OK) db_->Fail(rc, "binding " + sql_.substr(0, 60));
}
void Statement::Bind(int i, std::string_view text) {
  const int rc =
      sqlite3_bind_text(stmt_, i, text.data(), static_cast<int>(text.size()), SQLITE_TRANSIENT);
  if (rc != SQLITE_OK) db_->Fail(rc, "binding " + sql_.substr(0, 60));
}
void Statement::BindBlob(int i, std::span<const uint8_t> blob) {
  const int rc =
      sqlite3_bind_blob(stmt_, i, blob.data(), static_cast<int>(blob.size()), SQLITE_TRANSIENT);
  if (rc != SQLITE_OK) db_->Fail(rc, "binding " + sql_.substr(0, 60));
}

bool Statement::Step() {
  const int rc = sqlite3_step(stmt_);
  if (rc == SQLITE_ROW) return true;
  if (rc == SQLITE_DONE) return false;
  db_->Fail(rc, sql_.substr(0, 60));
}

void Statement::Run() {
  while (Step()) {
  }
  Reset();
}

void Statement::Reset() {
  sqlite3_reset(stmt_);
  sqlite3_clear_bindings(stmt_);
}

std::string Statement::Text(int col) const {
  const auto* p = sqlite3_column_text(stmt_, col);
  const int n = sqlite3_column_bytes(stmt_, col);
  return p ? std::string(reinterpret_cast<const char*>(p), static_cast<size_t>(n)) : std::string();
}

std::span<const uint8_t> Statement::Blob(int col) const {
  const auto* p = static_cast<const uint8_t*>(sqlite3_column_blob(stmt_, col));
  const int n = sqlite3_column_bytes(stmt_, col);
  return p ? std::span<const uint8_t>(p, static_cast<size_t>(n)) : std::span<const uint8_t>();
}

Transaction::Transaction(Db* db, const char* begin) : db_(db) { db_->Exec(begin); }

Transaction::~Transaction() {
  if (open_) sqlite3_exec(db_->handle(), "ROLLBACK", nullptr, nullptr, nullptr);
}

void Transaction::Commit() {
  db_->Exec("COMMIT");
  open_ = false;
}

}  // namespace perennial::map::internal
