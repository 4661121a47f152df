// CameraRepository on SQLite: the table `cameras` of migrations/0001_cameras.sql.
// Thread-safe: one connection behind a mutex (camera changes are rare and small).
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include "engine/thread_annotations.hpp"

#include "api/camera_repository.hpp"
#include "server/store/sqlite.hpp"

namespace campos::server::store {

class SqliteCameraStore final : public api::CameraRepository {
 public:
  // Unix time in milliseconds; a test passes a fake clock.
  using Clock = std::function<std::int64_t()>;
  static std::int64_t SystemNowMs();

  // `db` is migrated and outlives the store; the store uses it only under its own mutex, and so
  // must every other user of `db` (pass the same mutex to them).
  SqliteCameraStore(Database* db, Mutex* db_mutex, Clock clock = SystemNowMs);

  engine::Result<std::vector<api::Camera>> List() override;
  engine::Result<api::Camera> Get(std::int64_t id) override;
  engine::Result<api::Camera> Create(const api::CameraCreate& camera) override;
  engine::Result<api::Camera> Update(std::int64_t id, const api::CameraPatch& patch) override;
  engine::Status Delete(std::int64_t id) override;
  std::optional<std::uint64_t> Revision() const override { return revision_.load(); }

 private:
  engine::Result<api::Camera> GetLocked(std::int64_t id) REQUIRES(mutex_);

  Database* const db_ PT_GUARDED_BY(mutex_);
  Mutex* const mutex_;
  Clock clock_;
  // Starts at the time the store opened (in microseconds), so that revisions of two runs differ;
  // moved on, under the mutex, by every mutating call before it writes.
  std::atomic<std::uint64_t> revision_;
};

}  // namespace campos::server::store
