#pragma once
// A thin RAII layer over the SQLite C API for the map store. Every SQLite error becomes an
// exception in one place (Db::Fail), naming the file: corruption and foreign files become
// InputError, anything else Error.
#include <sqlite3.h>

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <string_view>

namespace perennial::map::internal {

class Statement;

// Why this process cannot write the map file at `path` or create its -wal and -shm files next to
// it (a read-only file system, the file's or its folder's permissions), as far as the file system
// tells; empty when it finds nothing. Does not open the file.
std::string WriteProblem(const std::filesystem::path& path);
// "N bytes free on its file system", or empty when unknown.
std::string FreeSpace(const std::filesystem::path& path);

class Db {
 public:
  // `flags` as for sqlite3_open_v2 (SQLITE_OPEN_READONLY, ...).
  Db(const std::filesystem::path& path, int flags);
  ~Db();
  Db(const Db&) = delete;
  Db& operator=(const Db&) = delete;

  void Exec(const std::string& sql);
  Statement Prepare(const std::string& sql);
  // Single integer result of `sql` (e.g. a PRAGMA), or `fallback` when it returns no row.
  int64_t QueryInt(const std::string& sql, int64_t fallback = 0);
  bool TableExists(const std::string& name);

  sqlite3* handle() const { return db_; }
  const std::filesystem::path& path() const { return path_; }
  [[noreturn]] void Fail(int rc, const std::string& context) const;

 private:
  std::filesystem::path path_;
  sqlite3* db_ = nullptr;
};

class Statement {
 public:
  Statement(Db* db, const std::string& sql);
  ~Statement();
  Statement(Statement&& other) noexcept;
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;
  Statement& operator=(Statement&&) = delete;

  // Parameters are 1-based, as in SQL.
  void Bind(int i, int64_t v);
  void Bind(int i, double v);
  void Bind(int i, std::string_view text);
  void BindBlob(int i, std::span<const uint8_t> blob);
  // True when a row is available, false when done; throws on error.
  bool Step();
  // Runs a statement that returns no rows, then resets it for the next bindings.
  void Run();
  void Reset();

  // Columns are 0-based.
  int64_t Int(int col) const { return sqlite3_column_int64(stmt_, col); }
  double Real(int col) const { return sqlite3_column_double(stmt_, col); }
  std::string Text(int col) const;
  std::span<const uint8_t> Blob(int col) const;
  bool IsNull(int col) const { return sqlite3_column_type(stmt_, col) == SQLITE_NULL; }

 private:
  Db* db_;
  sqlite3_stmt* stmt_ = nullptr;
  std::string sql_;
};

// BEGIN IMMEDIATE on construction; ROLLBACK on destruction unless Commit() ran.
class Transaction {
 public:
  explicit Transaction(Db* db, const char* begin = "BEGIN IMMEDIATE");
  ~Transaction();
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;
  void Commit();

 private:
  Db* db_;
  bool open_ = true;
};

}  // namespace perennial::map::internal
