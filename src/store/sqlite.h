// A thin RAII layer over the SQLite C API for the trial store (private to src/store).
// Not thread-safe: the TrialStore serialises access with its own mutex.
#pragma once

#include <sqlite3.h>

#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "forceverify/status.h"

namespace forceverify::store {

// Maps a SQLite result code to an Error: BUSY/LOCKED -> kUnavailable, CORRUPT/NOTADB ->
// kCorruption, IOERR/FULL/CANTOPEN/READONLY/PERM -> kIOError, CONSTRAINT -> kConflict,
// else kInternal. `what` names the operation and file.
Error SqliteError(int rc, sqlite3* db, std::string_view what);

// A prepared statement; Step() returns true while a row is available.
class Statement {
 public:
  Statement() = default;
  Statement(sqlite3* db, sqlite3_stmt* stmt) : db_(db), stmt_(stmt) {}
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;

  // Binds by 1-based position.
  void Bind(int pos, int64_t v) { sqlite3_bind_int64(stmt_, pos, v); }
  void Bind(int pos, int v) { sqlite3_bind_int64(stmt_, pos, v); }
  void Bind(int pos, double v) { sqlite3_bind_double(stmt_, pos, v); }
  void Bind(int pos, std::string_view v) {
    sqlite3_bind_text(stmt_, pos, v.data(), static_cast<int>(v.size()), SQLITE_TRANSIENT);
  }
  void Bind(int pos, const char* v) { Bind(pos, std::string_view(v)); }
  void BindNull(int pos) { sqlite3_bind_null(stmt_, pos); }
  void BindBlob(int pos, std::span<const unsigned char> v) {
    sqlite3_bind_blob64(stmt_, pos, v.data(), v.size(), SQLITE_TRANSIENT);
  }
  template <typename T>
  void Bind(int pos, const std::optional<T>& v) {
    if (v) Bind(pos, *v); else BindNull(pos);
  }

  // True: a row; false: done. Error mapped by SqliteError.
  Result<bool> Step();
  // Steps to completion, ignoring rows.
  Status Run();

  bool IsNull(int col) const { return sqlite3_column_type(stmt_, col) == SQLITE_NULL; }
  int64_t Int(int col) const { return sqlite3_column_int64(stmt_, col); }
  double Real(int col) const { return sqlite3_column_double(stmt_, col); }
  std::string Text(int col) const;
  std::span<const unsigned char> Blob(int col) const;

  void Reset() {
    sqlite3_reset(stmt_);
    sqlite3_clear_bindings(stmt_);
  }
  sqlite3_stmt* get() const { return stmt_; }

 private:
  sqlite3* db_ = nullptr;
  sqlite3_stmt* stmt_ = nullptr;  // owned by the Connection's cache
};

// One connection with a cache of prepared statements.
class Connection {
 public:
  Connection() = default;
  ~Connection();
  Connection(const Connection&) = delete;
  Connection& operator=(const Connection&) = delete;

  // `flags` as sqlite3_open_v2. `label` names the file in errors.
  Status Open(const std::string& path, int flags);
  void Close();

  // Executes one or more statements without results.
  Status Exec(std::string_view sql);
  // A cached prepared statement, reset and unbound; valid until the next Prepare of the
  // same text (do not nest the same statement).
  Result<Statement*> Prepare(const std::string& sql);
  // A single integer from `sql` (e.g. a PRAGMA); kInternal if no row.
  Result<int64_t> QueryInt(const std::string& sql);
  Result<std::string> QueryText(const std::string& sql);

  sqlite3* db() const { return db_; }
  const std::string& path() const { return path_; }
  int64_t LastInsertRowId() const { return sqlite3_last_insert_rowid(db_); }

 private:
  sqlite3* db_ = nullptr;
  std::string path_;
  std::unordered_map<std::string, std::unique_ptr<Statement>> cache_;
};

// A write transaction (BEGIN IMMEDIATE): rolled back unless Commit() succeeded.
class Transaction {
 public:
  explicit Transaction(Connection& c) : c_(c) {}
  ~Transaction();
  Status Begin();
  Status Commit();

 private:
  Connection& c_;
  bool open_ = false;
};

// Little-endian float64 encoding of samples (the on-disk format of channel BLOBs).
std::vector<unsigned char> EncodeF64(std::span<const double> samples);
// kCorruption naming `what` when the size is not a multiple of 8 or != expected_count.
Result<std::vector<double>> DecodeF64(std::span<const unsigned char> blob, int64_t expected_count,
                                      std::string_view what);

}  // namespace forceverify::store
