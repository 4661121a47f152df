#include "server/cli/backup_command.hpp"

#include <sqlite3.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <string>
#include <system_error>
#include <thread>

#include "server/cli/config.hpp"
#include "server/cli/flags.hpp"

namespace campos::server::cli {
namespace {

constexpr char kUsage[] =
    "Usage: campos backup OUT [--db PATH]\n\n"
    "Copies the database to OUT while 'campos serve' may be running and writing (SQLite's online\n"
    "backup: a consistent snapshot), checks the copy with PRAGMA integrity_check, and only then\n"
    "gives it the name OUT. OUT must not exist. To restore, stop campos and put the copy in the\n"
    "database's place (removing the old file's -wal and -shm files).\n\n"
    "Options:\n"
    "  --db PATH   the database (default: as 'campos serve' finds it: CAMPOS_DB or CAMPOS_CONFIG,\n"
    "              else ./campos.db)\n"
    "  -h, --help  show this help\n";

struct Connection {
  sqlite3* db = nullptr;
  ~Connection() { sqlite3_close_v2(db); }
  std::string Error() const { return db ? sqlite3_errmsg(db) : "out of memory"; }
};

// PRAGMA integrity_check's first row: "ok" when the file is sound.
std::string IntegrityCheck(sqlite3* db) {
  sqlite3_stmt* statement = nullptr;
  if (sqlite3_prepare_v2(db, "PRAGMA integrity_check", -1, &statement, nullptr) != SQLITE_OK) {
    return sqlite3_errmsg(db);
  }
  std::string result = "no answer";
  if (sqlite3_step(statement) == SQLITE_ROW) {
    const unsigned char* text = sqlite3_column_text(statement, 0);
    result = text ? reinterpret_cast<const char*>(text) : "null";
  } else {
    result = sqlite3_errmsg(db);
  }
  sqlite3_finalize(statement);
  return result;
}

int Fail(const std::string& message, const std::filesystem::path& partial) {
  std::error_code ignored;
  std::filesystem::remove(partial, ignored);
  std::fprintf(stderr, "campos backup: %s\n", message.c_str());
  return 1;
}

}  // namespace

int RunBackup(const std::vector<std::string>& args) {
  std::vector<std::string> outs;
  std::string db_path;
  Flags flags("backup", kUsage);
  flags.Text("--db", "needs a path", &db_path, /*empty_ok=*/false);
  flags.Positionals("OUT", &outs);
  if (auto exit = flags.ParseOrExit(args)) return *exit;
  if (outs.size() > 1) return flags.UsageError("unexpected argument '" + outs[1] + "'");
  if (outs.empty()) return flags.UsageError("where to? (OUT is required)");
  const std::string& out = outs.front();
  if (db_path.empty()) {
    auto config = ResolveServeConfig(ConfigInputs{{}, ProcessEnvironment(), ReadTextFile});
    if (!config.ok()) {
      std::fprintf(stderr, "campos backup: %s\n", config.status().message().c_str());
      return 2;
    }
    db_path = config->config.db_path;
  }

  namespace fs = std::filesystem;
  const fs::path target(out);
  const fs::path partial = fs::path(out + ".partial");
  std::error_code ec;
  if (fs::exists(target, ec) || fs::exists(partial, ec)) {
    std::fprintf(stderr, "campos backup: '%s' (or its .partial) exists already; not overwriting\n",
                 out.c_str());
    return 1;
  }
  if (!fs::exists(db_path, ec)) {
    std::fprintf(stderr, "campos backup: no database at '%s'\n", db_path.c_str());
    return 1;
  }

  Connection source;
  if (sqlite3_open_v2(db_path.c_str(), &source.db, SQLITE_OPEN_READONLY, nullptr) != SQLITE_OK) {
    return Fail("cannot open '" + db_path + "': " + source.Error(), partial);
  }
  sqlite3_busy_timeout(source.db, 5000);
  {
    Connection copy;
    if (sqlite3_open_v2(partial.c_str(), &copy.db, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE,
                        nullptr) != SQLITE_OK) {
      return Fail("cannot create '" + partial.string() + "': " + copy.Error(), partial);
    }
    sqlite3_backup* backup = sqlite3_backup_init(copy.db, "main", source.db, "main");
    if (backup == nullptr) return Fail("cannot start the backup: " + copy.Error(), partial);
    // A few pages at a time, so that the service's writers are held up only briefly; a write in
    // between makes SQLite start over, which the loop absorbs.
    int rc = SQLITE_OK;
    const auto give_up = std::chrono::steady_clock::now() + std::chrono::minutes(10);
    while (rc == SQLITE_OK || rc == SQLITE_BUSY || rc == SQLITE_LOCKED) {
      rc = sqlite3_backup_step(backup, 1024);
      if (rc == SQLITE_BUSY || rc == SQLITE_LOCKED) {
        if (std::chrono::steady_clock::now() > give_up) break;
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
      }
    }
    const int pages = sqlite3_backup_pagecount(backup);
    sqlite3_backup_finish(backup);
    if (rc != SQLITE_DONE) {
      return Fail(
          "the backup failed: " + std::string(sqlite3_errstr(rc)) + " (" + copy.Error() + ")",
          partial);
    }
    std::string check = IntegrityCheck(copy.db);
    if (check != "ok") return Fail("the copy fails its integrity check: " + check, partial);
    if (sqlite3_close(copy.db) != SQLITE_OK) {
      return Fail("cannot close the copy: " + copy.Error(), partial);
    }
    copy.db = nullptr;
    std::fprintf(stderr, "campos backup: %s: %d pages copied from %s, integrity ok\n", out.c_str(),
                 pages, db_path.c_str());
  }
  // A hard link never replaces a file that appeared meanwhile, as a rename would.
  fs::create_hard_link(partial, target, ec);
  if (ec) return Fail("cannot name the copy '" + out + "': " + ec.message(), partial);
  fs::remove(partial, ec);
  std::printf("%s\n", out.c_str());
  return 0;
}

}  // namespace campos::server::cli
