// CalibrationRepository on SQLite: the table `calibrations` of migrations/0002_calibrations.sql.
// Each calibration is kept as its JSON text (api/calibration_json.hpp); a camera's deletion
// deletes its calibrations (ON DELETE CASCADE, foreign keys on in every Database).
// Thread-safe: one connection behind a mutex shared with the other stores of that connection.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include "engine/thread_annotations.hpp"

#include "api/calibration_repository.hpp"
#include "server/store/sqlite.hpp"

namespace campos::server::store {

class SqliteCalibrationStore final : public api::CalibrationRepository {
 public:
  // Unix time in milliseconds; a test passes a fake clock.
  using Clock = std::function<std::int64_t()>;

  // `db` is migrated and outlives the store; the store uses it only under `db_mutex`, the same
  // mutex every other user of `db` holds (SqliteCameraStore's).
  SqliteCalibrationStore(Database* db, Mutex* db_mutex, Clock clock = nullptr);

  engine::Result<api::StoredCalibration> Add(std::int64_t camera_id,
                                             const engine::calib::Calibration& calibration,
                                             std::string method, std::string quality_json,
                                             bool activate) override;
  engine::Result<api::StoredCalibration> Active(std::int64_t camera_id) override;
  engine::Result<std::vector<api::StoredCalibration>> History(std::int64_t camera_id) override;
  engine::Result<api::StoredCalibration> Activate(std::int64_t camera_id, int version) override;
  std::optional<std::uint64_t> Revision() const override { return revision_.load(); }

 private:
  engine::Status CheckCameraLocked(std::int64_t camera_id) REQUIRES(mutex_);
  engine::Result<api::StoredCalibration> GetLocked(std::int64_t camera_id, int version)
      REQUIRES(mutex_);

  Database* const db_ PT_GUARDED_BY(mutex_);
  Mutex* const mutex_;
  Clock clock_;
  std::atomic<std::uint64_t> revision_{0};  // changed by this store's commits
};

}  // namespace campos::server::store
