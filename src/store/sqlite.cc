#include "store/sqlite.h"

#include <bit>
#include <cstring>
#include <memory>

#include <fmt/format.h>

namespace forceverify::store {

Error SqliteError(int rc, sqlite3* db, std::string_view what) {
  const int primary = rc & 0xff;
  ErrorCode code = ErrorCode::kInternal;
  switch (primary) {
    case SQLITE_BUSY:
    case SQLITE_LOCKED:
      code = ErrorCode::kUnavailable;
      break;
    case SQLITE_CORRUPT:
    case SQLITE_NOTADB:
      code = ErrorCode::kCorruption;
      break;
    case SQLITE_IOERR:
    case SQLITE_FULL:
    case SQLITE_CANTOPEN:
    case SQLITE_READONLY:
    case SQLITE_PERM:
      code = ErrorCode::kIOError;
      break;
    case SQLITE_CONSTRAINT:
      code = ErrorCode::kConflict;
      break;
    default:
      break;
  }
  const char* msg = db != nullptr ? sqlite3_errmsg(db) : sqlite3_errstr(rc);
  return Error{code, fmt::format("{}: {} (sqlite {})", what, msg, rc)};
}

Result<bool> Statement::Step() {
  const int rc = sqlite3_step(stmt_);
  if (rc == SQLITE_ROW) return true;
  if (rc == SQLITE_DONE) return false;
  const char* sql = sqlite3_sql(stmt_);
  std::string what = fmt::format("{}: {}", sqlite3_db_filename(db_, "main"),
                                 std::string_view(sql ? sql : "").substr(0, 60));
  Error e = SqliteError(rc, db_, what);
  sqlite3_reset(stmt_);
  return std::unexpected(std::move(e));
}

Status Statement::Run() {
  while (true) {
    auto row = Step();
    if (!row) return std::unexpected(row.error());
    if (!*row) return {};
  }
}

std::string Statement::Text(int col) const {
  const auto* p = sqlite3_column_text(stmt_, col);
  const int n = sqlite3_column_bytes(stmt_, col);
  return p ? std::string(reinterpret_cast<const char*>(p), n) : std::string();
}

std::span<const unsigned char> Statement::Blob(int col) const {
  const auto* p = static_cast<const unsigned char*>(sqlite3_column_blob(stmt_, col));
  const int n = sqlite3_column_bytes(stmt_, col);
  return p ? std::span<const unsigned char>(p, n) : std::span<const unsigned char>();
}

Connection::~Connection() { Close(); }

void Connection::Close() {
  for (auto& [sql, st] : cache_) sqlite3_finalize(st->get());
  cache_.clear();
  if (db_ != nullptr) sqlite3_close_v2(db_);
  db_ = nullptr;
}

Status Connection::Open(const std::string& path, int flags) {
  path_ = path;
  const int rc = sqlite3_open_v2(path.c_str(), &db_, flags | SQLITE_OPEN_NOMUTEX, nullptr);
  if (rc != SQLITE_OK) {
    Error e = SqliteError(rc, db_, fmt::format("{}: cannot open", path));
    Close();
    return std::unexpected(std::move(e));
  }
  sqlite3_extended_result_codes(db_, 1);
  return {};
}

Status Connection::Exec(std::string_view sql) {
  char* err = nullptr;
  const std::string text(sql);
  const int rc = sqlite3_exec(db_, text.c_str(), nullptr, nullptr, &err);
  if (rc != SQLITE_OK) {
    Error e = SqliteError(rc, db_, fmt::format("{}: {}", path_, text.substr(0, 60)));
    sqlite3_free(err);
    return std::unexpected(std::move(e));
  }
  return {};
}

Result<Statement*> Connection::Prepare(const std::string& sql) {
  auto it = cache_.find(sql);
  if (it != cache_.end()) {
    it->second->Reset();
    return it->second.get();
  }
  sqlite3_stmt* stmt = nullptr;
  const int rc = sqlite3_prepare_v3(db_, sql.c_str(), static_cast<int>(sql.size()),
                                    SQLITE_PREPARE_PERSISTENT, &stmt, nullptr);
  if (rc != SQLITE_OK) {
    return std::unexpected(SqliteError(rc, db_, fmt::format("{}: prepare {}", path_, sql.substr(0, 60))));
  }
  auto owned = std::make_unique<Statement>(db_, stmt);
  Statement* raw = owned.get();
  cache_.emplace(sql, std::move(owned));
  return raw;
}

Result<int64_t> Connection::QueryInt(const std::string& sql) {
  auto st = Prepare(sql);
  if (!st) return std::unexpected(st.error());
  auto row = (*st)->Step();
  if (!row) return std::unexpected(row.error());
  if (!*row) return Internal(fmt::format("{}: no result from {}", path_, sql));
  const int64_t v = (*st)->Int(0);
  (*st)->Reset();
  return v;
}

Result<std::string> Connection::QueryText(const std::string& sql) {
  auto st = Prepare(sql);
  if (!st) return std::unexpected(st.error());
  std::string out;
  while (true) {
    auto row = (*st)->Step();
    if (!row) return std::unexpected(row.error());
    if (!*row) break;
    if (!out.empty()) out += "\n";
    out += (*st)->Text(0);
  }
  (*st)->Reset();
  return out;
}

Transaction::~Transaction() {
  if (open_) (void)c_.Exec("ROLLBACK");
}

Status Transaction::Begin() {
  auto s = c_.Exec("BEGIN IMMEDIATE");
  if (s) open_ = true;
  return s;
}

Status Transaction::Commit() {
  auto s = c_.Exec("COMMIT");
  if (s) open_ = false;
  return s;
}

std::vector<unsigned char> EncodeF64(std::span<const double> samples) {
  std::vector<unsigned char> out(samples.size() * 8);
  for (size_t i = 0; i < samples.size(); ++i) {
    uint64_t bits = std::bit_cast<uint64_t>(samples[i]);
    if constexpr (std::endian::native == std::endian::big) bits = std::byteswap(bits);
    std::memcpy(out.data() + 8 * i, &bits, 8);
  }
  return out;
}

Result<std::vector<double>> DecodeF64(std::span<const unsigned char> blob, int64_t expected_count,
                                      std::string_view what) {
  if (blob.size() % 8 != 0 || static_cast<int64_t>(blob.size() / 8) != expected_count) {
    return Corruption(fmt::format("{}: samples BLOB holds {} bytes, expected {} float64 values",
                                  what, blob.size(), expected_count));
  }
  std::vector<double> out(blob.size() / 8);
  for (size_t i = 0; i < out.size(); ++i) {
    uint64_t bits;
    std::memcpy(&bits, blob.data() + 8 * i, 8);
    if constexpr (std::endian::native == std::endian::big) bits = std::byteswap(bits);
    out[i] = std::bit_cast<double>(bits);
  }
  return out;
}

}  // namespace forceverify::store
