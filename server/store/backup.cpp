#include "server/store/backup.hpp"

#include <sqlite3.h>

#include <chrono>
#include <memory>
#include <thread>

#include "server/store/sqlite.hpp"

namespace campos::server::store {

using engine::Result;
using engine::Status;

namespace {

// Pages per step: small enough that a step holds the database's read lock only briefly.
constexpr int kPagesPerStep = 1024;
constexpr auto kGiveUpAfter = std::chrono::minutes(10);
constexpr auto kBusyPause = std::chrono::milliseconds(20);

// PRAGMA integrity_check's first row: "ok" when the file is sound, else what is wrong.
Status IntegrityCheck(Database* copy) {
  auto check = copy->Prepare("PRAGMA integrity_check");
  if (!check.ok()) return check.status();
  auto row = check->Step();
  if (!row.ok()) return row.status();
  if (!*row) return engine::DataLoss("the copy fails its integrity check: no answer");
  std::string verdict = check->ColumnIsNull(0) ? "null" : check->ColumnText(0);
  if (verdict != "ok") return engine::DataLoss("the copy fails its integrity check: " + verdict);
  return Status::Ok();
}

// Steps `backup` to its end. The result code of the last step: SQLITE_DONE when it is complete.
int StepToEnd(sqlite3_backup* backup) {
  int rc = SQLITE_OK;
  const auto give_up = std::chrono::steady_clock::now() + kGiveUpAfter;
  while (rc == SQLITE_OK || rc == SQLITE_BUSY || rc == SQLITE_LOCKED) {
    rc = sqlite3_backup_step(backup, kPagesPerStep);
    if (rc == SQLITE_BUSY || rc == SQLITE_LOCKED) {
      if (std::chrono::steady_clock::now() > give_up) break;
      std::this_thread::sleep_for(kBusyPause);
    }
  }
  return rc;
}

}  // namespace

Result<BackupSummary> BackupDatabase(const std::string& db_path, const std::string& copy_path) {
  auto source = Database::Open(db_path, {.create = false, .read_only = true});
  if (!source.ok()) return source.status();
  // The copy's journal mode comes with the pages it receives.
  auto copy = Database::Open(copy_path, {.create = true, .wal = false});
  if (!copy.ok()) return copy.status();

  sqlite3_backup* backup =
      sqlite3_backup_init((*copy)->handle(), "main", (*source)->handle(), "main");
  if (backup == nullptr) return (*copy)->Error("cannot start the backup");
  const int rc = StepToEnd(backup);
  BackupSummary summary{.pages = sqlite3_backup_pagecount(backup)};
  sqlite3_backup_finish(backup);
  if (rc != SQLITE_DONE) {
    return Database::ErrorFor(rc, "the backup failed", sqlite3_errstr(rc));
  }
  if (Status s = IntegrityCheck(copy->get()); !s.ok()) return s;
  if (Status s = (*copy)->Close(); !s.ok()) return s;
  return summary;
}

}  // namespace campos::server::store
