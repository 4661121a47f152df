#include "server/store/migrations.hpp"

#include <chrono>

namespace campos::server::store {

using engine::Result;
using engine::Status;

namespace {

constexpr const char* kCreateTable =
    "CREATE TABLE IF NOT EXISTS schema_migrations ("
    " version INTEGER PRIMARY KEY,"
    " name TEXT NOT NULL,"
    " applied_at_ms INTEGER NOT NULL)";

std::int64_t NowMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

Status CheckOrder(const std::vector<Migration>& migrations) {
  int previous = 0;
  for (const Migration& m : migrations) {
    if (m.version <= previous) {
      return engine::Internal("migration " + m.name + " is out of order (version " +
                              std::to_string(m.version) + " after " + std::to_string(previous) +
                              ")");
    }
    previous = m.version;
  }
  return Status::Ok();
}

}  // namespace

Result<int> SchemaVersion(Database* db) {
  auto exists = db->Prepare(
      "SELECT count(*) FROM sqlite_master WHERE type = 'table' AND name = 'schema_migrations'");
  if (!exists.ok()) return exists.status();
  auto row = exists->Step();
  if (!row.ok()) return row.status();
  if (exists->ColumnInt(0) == 0) return 0;
  auto max = db->Prepare("SELECT coalesce(max(version), 0) FROM schema_migrations");
  if (!max.ok()) return max.status();
  row = max->Step();
  if (!row.ok()) return row.status();
  return static_cast<int>(max->ColumnInt(0));
}

Result<MigrationSummary> ApplyMigrations(Database* db, const std::vector<Migration>& migrations) {
  if (Status s = CheckOrder(migrations); !s.ok()) return s;
  if (Status s = db->Exec(kCreateTable); !s.ok()) return s;
  Result<int> found = SchemaVersion(db);
  if (!found.ok()) return found.status();

  MigrationSummary summary;
  summary.from_version = *found;
  summary.to_version = *found;
  int newest = migrations.empty() ? 0 : migrations.back().version;
  if (*found > newest) {
    return engine::FailedPrecondition(
        "database '" + db->path() + "' has schema version " + std::to_string(*found) +
        ", newer than this campos knows (" + std::to_string(newest) +
        "): it was written by a newer campos; run that version, or point --db at another file");
  }

  for (const Migration& m : migrations) {
    auto applied = db->Prepare("SELECT 1 FROM schema_migrations WHERE version = ?");
    if (!applied.ok()) return applied.status();
    applied->Bind(1, static_cast<std::int64_t>(m.version));
    auto row = applied->Step();
    if (!row.ok()) return row.status();
    if (*row) continue;

    Transaction tx(db);
    if (!tx.begin_status().ok()) return tx.begin_status();
    if (Status s = db->Exec(m.sql); !s.ok()) {
      return Status(s.code(), "migration " + m.name + " failed, rolled back (schema stays at " +
                                  std::to_string(summary.to_version) + "): " + s.message());
    }
    auto record = db->Prepare(
        "INSERT INTO schema_migrations (version, name, applied_at_ms) VALUES (?, ?, ?)");
    if (!record.ok()) return record.status();
    record->Bind(1, static_cast<std::int64_t>(m.version)).Bind(2, m.name).Bind(3, NowMs());
    if (Status s = record->Run(); !s.ok()) return s;
    if (Status s = tx.Commit(); !s.ok()) return s;
    summary.applied.push_back(m.name);
    summary.to_version = m.version;
  }
  return summary;
}

}  // namespace campos::server::store
