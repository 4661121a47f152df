// The audit log (api/audit.hpp) on SQLite: the `audit` table (migrations/0007_audit.sql). It keeps
// the newest `max_rows` entries: every 256th append deletes the older ones, so a client that
// floods the API with refused writes (the rate limiter bounds it) cannot fill the disk with them.
// Thread-safe: one connection behind the mutex the other stores of that connection share.
#pragma once

#include <cstdint>

#include "api/audit.hpp"
#include "engine/thread_annotations.hpp"
#include "server/store/sqlite.hpp"

namespace campos::server::store {

inline constexpr std::int64_t kAuditMaxRows = 200000;

class SqliteAuditLog final : public api::AuditLog {
 public:
  SqliteAuditLog(Database* db, Mutex* db_mutex, std::int64_t max_rows = kAuditMaxRows);

  engine::Status Append(const api::AuditEntry& entry) override;
  engine::Result<std::vector<api::AuditEntry>> Query(const api::AuditQuery& query) const override;

 private:
  Database* const db_ PT_GUARDED_BY(mutex_);
  Mutex* const mutex_;
  const std::int64_t max_rows_;
  std::int64_t appends_ GUARDED_BY(mutex_) = 0;
};

}  // namespace campos::server::store
