// Internal to the track writer and store: a prepared statement that can be reset and re-bound
// (the writer reuses its statements for every point) and that binds and reads REAL columns,
// which server/sqlite.hpp's Statement does not. Not thread-safe, like the Database it uses.
#pragma once

#include <sqlite3.h>

#include <cmath>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include "engine/status.hpp"
#include "server/store/sqlite.hpp"

namespace campos::server::track_sql {

class Stmt {
 public:
  static engine::Result<Stmt> Prepare(Database* db, std::string_view sql) {
    sqlite3_stmt* stmt = nullptr;
    int rc =
        sqlite3_prepare_v2(db->handle(), sql.data(), static_cast<int>(sql.size()), &stmt, nullptr);
    if (rc != SQLITE_OK) return db->Error("prepare");
    return Stmt(db, stmt);
  }
  Stmt(Stmt&& other) noexcept : db_(other.db_), stmt_(other.stmt_) { other.stmt_ = nullptr; }
  Stmt& operator=(Stmt&& other) noexcept {
    if (this != &other) {
      sqlite3_finalize(stmt_);
      db_ = other.db_;
      stmt_ = other.stmt_;
      other.stmt_ = nullptr;
    }
    return *this;
  }
  ~Stmt() { sqlite3_finalize(stmt_); }

  // Ready to bind and step again; bindings are cleared to NULL.
  Stmt& Reset() {
    sqlite3_reset(stmt_);
    sqlite3_clear_bindings(stmt_);
    return *this;
  }
  Stmt& Bind(int index, std::int64_t value) {
    sqlite3_bind_int64(stmt_, index, value);
    return *this;
  }
  Stmt& Bind(int index, double value) {
    sqlite3_bind_double(stmt_, index, value);
    return *this;
  }
  Stmt& Bind(int index, std::string_view value) {
    sqlite3_bind_text(stmt_, index, value.data(), static_cast<int>(value.size()), SQLITE_TRANSIENT);
    return *this;
  }
  // NaN binds NULL (an unknown value).
  Stmt& BindOrNull(int index, double value) {
    if (std::isnan(value)) {
      sqlite3_bind_null(stmt_, index);
    } else {
      sqlite3_bind_double(stmt_, index, value);
    }
    return *this;
  }

  // True: a row is ready; false: done.
  engine::Result<bool> Step() {
    int rc = sqlite3_step(stmt_);
    if (rc == SQLITE_ROW) return true;
    if (rc == SQLITE_DONE) return false;
    return db_->Error("step");
  }
  engine::Status Run() {
    while (true) {
      engine::Result<bool> row = Step();
      if (!row.ok()) return row.status();
      if (!*row) return engine::Status::Ok();
    }
  }

  std::int64_t Int(int index) const { return sqlite3_column_int64(stmt_, index); }
  double Double(int index) const { return sqlite3_column_double(stmt_, index); }
  bool IsNull(int index) const { return sqlite3_column_type(stmt_, index) == SQLITE_NULL; }
  std::string Text(int index) const {
    const unsigned char* text = sqlite3_column_text(stmt_, index);
    int bytes = sqlite3_column_bytes(stmt_, index);
    return text ? std::string(reinterpret_cast<const char*>(text), static_cast<std::size_t>(bytes))
                : std::string();
  }
  std::optional<std::int64_t> OptionalInt(int index) const {
    if (IsNull(index)) return std::nullopt;
    return Int(index);
  }
  std::optional<double> OptionalDouble(int index) const {
    if (IsNull(index)) return std::nullopt;
    return Double(index);
  }

 private:
  Stmt(Database* db, sqlite3_stmt* stmt) : db_(db), stmt_(stmt) {}
  Database* db_;
  sqlite3_stmt* stmt_;
};

}  // namespace campos::server::track_sql
