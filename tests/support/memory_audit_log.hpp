// An in-memory api::AuditLog for unit tests of the API; the SQLite one is server/store's. A test
// can make Append fail, as a full disk would.
#pragma once

#include <mutex>
#include <vector>

#include "api/audit.hpp"

namespace campos::testing {

class MemoryAuditLog final : public api::AuditLog {
 public:
  engine::Status Append(const api::AuditEntry& entry) override {
    std::lock_guard lock(mutex_);
    if (!fail_with_.ok()) return fail_with_;
    entries_.push_back(entry);
    entries_.back().id = static_cast<std::int64_t>(entries_.size());
    return engine::Status::Ok();
  }

  engine::Result<std::vector<api::AuditEntry>> Query(const api::AuditQuery& q) const override {
    std::lock_guard lock(mutex_);
    std::vector<api::AuditEntry> out;
    for (const api::AuditEntry& e : entries_) {
      if (e.id <= q.after_id || (q.from_ms && e.t_ms < *q.from_ms) ||
          (q.to_ms && e.t_ms > *q.to_ms)) {
        continue;
      }
      out.push_back(e);
      if (out.size() > static_cast<std::size_t>(q.limit)) break;
    }
    return out;
  }

  std::vector<api::AuditEntry> entries() const {
    std::lock_guard lock(mutex_);
    return entries_;
  }
  void FailWith(engine::Status status) {
    std::lock_guard lock(mutex_);
    fail_with_ = std::move(status);
  }

 private:
  mutable std::mutex mutex_;
  std::vector<api::AuditEntry> entries_;
  engine::Status fail_with_ = engine::Status::Ok();
};

}  // namespace campos::testing
