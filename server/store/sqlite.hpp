// The one thin RAII layer over the SQLite C API that every repository, the track writer and the
// backup use: a connection (Database) and its prepared statements (Statement), with errors as
// Status values that carry SQLite's own message.
//
// Ownership: a Database owns its sqlite3* and closes it when destroyed; a Statement owns its
// sqlite3_stmt* and finalizes it, and must not outlive the Database that prepared it.
// Threads: neither is thread-safe (the connection is opened SQLITE_OPEN_NOMUTEX). A Database is
// used by one thread at a time: the stores that share one hold a Mutex around every use of it
// (server/serve.cpp gives them the same one); the track writer's connection is its thread's own.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

#include "engine/status.hpp"

struct sqlite3;
struct sqlite3_stmt;

namespace campos::server::store {

class Statement;

class Database {
 public:
  struct Options {
    int busy_timeout_ms = 5000;  // how long a write waits for another writer's lock
    bool create = true;          // create the file when it does not exist
    bool read_only = false;      // SQLITE_OPEN_READONLY; the journal mode is left as it is
    // WAL journalling with synchronous=NORMAL (read_only leaves it alone); off for a backup's
    // copy, whose journal mode comes from the pages it receives.
    bool wal = true;
  };

  // Opens (or creates) the file and sets the busy timeout, foreign keys and (Options::wal) WAL
  // journalling with synchronous=NORMAL (with WAL, durable across a process crash; an OS crash may
  // lose the last transactions but never corrupts the file). ":memory:" opens a private in-memory
  // database. Errors name the file: opening is the operator's business (start-up, the CLI).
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

  // Closes the connection now and says whether SQLite could (every Statement must be gone): a
  // written file is complete only once its connection has closed. Afterwards only the destructor
  // may be called.
  engine::Status Close();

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
  // The same for a result code that the connection does not keep (sqlite3_backup_step's).
  static engine::Status ErrorFor(int rc, std::string_view what, std::string_view words);

 private:
  Database(sqlite3* db, std::string path) : db_(db), path_(std::move(path)) {}
  sqlite3* db_;
  std::string path_;
};

// A prepared statement. Bind parameters by 1-based index, Step, read columns by 0-based index;
// Reset to bind and step it again (the track writer reuses its statements for every point).
class Statement {
 public:
  Statement(Statement&& other) noexcept;
  Statement& operator=(Statement&& other) noexcept;
  ~Statement();

  // Ready to bind and step again; every parameter is NULL again.
  Statement& Reset();

  Statement& Bind(int index, std::int64_t value);
  Statement& Bind(int index, double value);
  Statement& Bind(int index, std::string_view value);  // TEXT
  Statement& BindBlob(int index, std::string_view bytes);
  Statement& BindNull(int index);
  // Binds `values` to ?1, ?2, ... in their order.
  template <class... Values>
  Statement& BindAll(const Values&... values) {
    int index = 0;
    (Bind(++index, values), ...);
    return *this;
  }

  // True: a row is ready. False: done. A failure is returned as a Status.
  engine::Result<bool> Step();
  // Steps to completion, for statements that return no rows.
  engine::Status Run();

  std::int64_t ColumnInt(int index) const;
  double ColumnDouble(int index) const;
  std::string ColumnText(int index) const;  // "" for NULL
  std::string ColumnBlob(int index) const;  // "" for NULL
  bool ColumnIsNull(int index) const;
  std::optional<std::int64_t> ColumnOptionalInt(int index) const;  // nullopt for NULL
  std::optional<double> ColumnOptionalDouble(int index) const;     // nullopt for NULL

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

}  // namespace campos::server::store
