// A thin RAII layer over the SQLite C API: a connection and its prepared statements, with errors
// as Status values that name the database file. Not thread-safe: a Database is used by one thread
// at a time (the stores above it hold a mutex).
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

#include "engine/status.hpp"

struct sqlite3;
struct sqlite3_stmt;

namespace campos::server {

class Statement;

class Database {
 public:
  struct Options {
    int busy_timeout_ms = 5000;  // how long a write waits for another writer's lock
    bool create = true;          // create the file when it does not exist
  };

  // Opens (or creates) the file and sets WAL journalling, the busy timeout, foreign keys and
  // synchronous=NORMAL (with WAL, durable across a process crash; an OS crash may lose the last
  // transactions but never corrupts the file). ":memory:" opens a private in-memory database.
  static engine::Result<std::unique_ptr<Database>> Open(const std::string& path, Options options);
  static engine::Result<std::unique_ptr<Database>> Open(const std::string& path) {
    return Open(path, Options{});
  }
  ~Database();
  Database(const Database&) = delete;
  Database& operator=(const Database&) = delete;

  // Runs one or more statements that return no rows.
  engine::Status Exec(std::string_view sql);
  engine::Result<Statement> Prepare(std::string_view sql);

  std::int64_t LastInsertRowId() const;
  int Changes() const;
  const std::string& path() const { return path_; }
  sqlite3* handle() { return db_; }

  // A Status for the connection's last error: "the database: WHAT: <sqlite's words>" (without
  // the file's path, since REST clients see it in a problem's detail), with a code
  // that says whether the file is corrupt (kDataLoss), full (kResourceExhausted), read-only or
  // locked (kUnavailable), or a constraint failed (kAlreadyExists for UNIQUE, else
  // kInvalidArgument).
  engine::Status Error(std::string_view what) const;

 private:
  Database(sqlite3* db, std::string path) : db_(db), path_(std::move(path)) {}
  sqlite3* db_;
  std::string path_;
};

// A prepared statement. Bind parameters by 1-based index, Step, read columns by 0-based index.
class Statement {
 public:
  Statement(Statement&& other) noexcept;
  Statement& operator=(Statement&& other) noexcept;
  ~Statement();

  Statement& Bind(int index, std::int64_t value);
  Statement& Bind(int index, std::string_view value);
  Statement& BindNull(int index);
  Statement& BindBlob(int index, std::string_view bytes);

  // True: a row is ready. False: done. A failure is returned as a Status.
  engine::Result<bool> Step();
  // Steps to completion, for statements that return no rows.
  engine::Status Run();

  std::int64_t ColumnInt(int index) const;
  std::string ColumnText(int index) const;
  std::string ColumnBlob(int index) const;
  bool ColumnIsNull(int index) const;

 private:
  friend class Database;
  Statement(Database* db, sqlite3_stmt* stmt) : db_(db), stmt_(stmt) {}
  Database* db_;
  sqlite3_stmt* stmt_;
};

// BEGIN IMMEDIATE on construction; ROLLBACK on destruction unless Commit() succeeded.
class Transaction {
 public:
  explicit Transaction(Database* db);
  ~Transaction();
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;

  const engine::Status& begin_status() const { return begin_; }
  engine::Status Commit();

 private:
  Database* db_;
  engine::Status begin_;
  bool done_ = false;
};

}  // namespace campos::server
