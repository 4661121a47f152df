#include "server/store/audit_store.hpp"

#include <limits>

namespace campos::server::store {

using engine::Result;
using engine::Status;

SqliteAuditLog::SqliteAuditLog(Database* db, Mutex* db_mutex, std::int64_t max_rows)
    : db_(db), mutex_(db_mutex), max_rows_(max_rows) {}

Status SqliteAuditLog::Append(const api::AuditEntry& e) {
  MutexLock lock(mutex_);
  auto insert = db_->Prepare(
      "INSERT INTO audit (t_ms, role, client, method, target, status, detail, summary)"
      " VALUES (?, ?, ?, ?, ?, ?, ?, ?)");
  if (!insert.ok()) return insert.status();
  insert->BindAll(e.t_ms, std::string_view(e.role), std::string_view(e.client),
                  std::string_view(e.method), std::string_view(e.target),
                  static_cast<std::int64_t>(e.status), std::string_view(e.detail),
                  std::string_view(e.summary));
  if (Status s = insert->Run(); !s.ok()) return s;
  if (++appends_ % 256 == 0) {
    auto prune = db_->Prepare(
        "DELETE FROM audit WHERE id <= (SELECT id FROM audit ORDER BY id DESC LIMIT 1 OFFSET ?)");
    if (!prune.ok()) return prune.status();
    prune->Bind(1, max_rows_);
    if (Status s = prune->Run(); !s.ok()) return s;
  }
  return Status::Ok();
}

Result<std::vector<api::AuditEntry>> SqliteAuditLog::Query(const api::AuditQuery& q) const {
  MutexLock lock(mutex_);
  auto select = db_->Prepare(
      "SELECT id, t_ms, role, client, method, target, status, detail, summary FROM audit"
      " WHERE id > ? AND t_ms >= ? AND t_ms <= ? ORDER BY id LIMIT ?");
  if (!select.ok()) return select.status();
  constexpr std::int64_t kMin = std::numeric_limits<std::int64_t>::min();
  constexpr std::int64_t kMax = std::numeric_limits<std::int64_t>::max();
  select->BindAll(q.after_id, q.from_ms.value_or(kMin), q.to_ms.value_or(kMax),
                  static_cast<std::int64_t>(q.limit) + 1);
  std::vector<api::AuditEntry> entries;
  while (true) {
    Result<bool> row = select->Step();
    if (!row.ok()) return row.status();
    if (!*row) break;
    api::AuditEntry e;
    e.id = select->ColumnInt(0);
    e.t_ms = select->ColumnInt(1);
    e.role = select->ColumnText(2);
    e.client = select->ColumnText(3);
    e.method = select->ColumnText(4);
    e.target = select->ColumnText(5);
    e.status = static_cast<int>(select->ColumnInt(6));
    e.detail = select->ColumnText(7);
    e.summary = select->ColumnText(8);
    entries.push_back(std::move(e));
  }
  return entries;
}

}  // namespace campos::server::store
