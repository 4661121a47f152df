#include "server/store/calibration_store.hpp"

#include <nlohmann/json.hpp>

#include "api/calibration_json.hpp"
#include "server/store/camera_store.hpp"  // SqliteCameraStore::SystemNowMs

namespace campos::server::store {

using api::StoredCalibration;
using engine::Result;
using engine::Status;

namespace {

constexpr const char* kColumns =
    "camera_id, version, calibration, method, quality, active, created_at_ms";

// A row back into a StoredCalibration. The text was written by CalibrationToJson; a row that no
// longer parses was changed behind campos's back, and says so.
Result<StoredCalibration> ReadRow(const Statement& row) {
  StoredCalibration c;
  c.camera_id = row.ColumnInt(0);
  c.version = static_cast<int>(row.ColumnInt(1));
  c.method = row.ColumnText(3);
  c.quality_json = row.ColumnIsNull(4) ? "" : row.ColumnText(4);
  c.active = row.ColumnInt(5) != 0;
  c.created_at_ms = row.ColumnInt(6);
  const std::string where = "the database's calibration version " + std::to_string(c.version) +
                            " of camera " + std::to_string(c.camera_id);
  nlohmann::json j = nlohmann::json::parse(row.ColumnText(2), nullptr, false);
  if (j.is_discarded()) return engine::DataLoss(where + " is not valid JSON");
  std::vector<api::FieldError> errors;
  auto parsed = api::ParseCalibration(j, &errors);
  if (!parsed) {
    return engine::DataLoss(where + " is not a valid calibration: " + errors.front().field + " " +
                            errors.front().detail);
  }
  c.calibration = std::move(*parsed);
  return c;
}

std::string NoVersion(std::int64_t camera_id, int version) {
  return "camera " + std::to_string(camera_id) + " has no calibration version " +
         std::to_string(version);
}

}  // namespace

SqliteCalibrationStore::SqliteCalibrationStore(Database* db, Mutex* db_mutex, Clock clock)
    : db_(db),
      mutex_(db_mutex),
      clock_(clock ? std::move(clock) : SqliteCameraStore::SystemNowMs) {}

Status SqliteCalibrationStore::CheckCameraLocked(std::int64_t camera_id) {
  auto stmt = db_->Prepare("SELECT 1 FROM cameras WHERE id = ?");
  if (!stmt.ok()) return stmt.status();
  stmt->Bind(1, camera_id);
  Result<bool> row = stmt->Step();
  if (!row.ok()) return row.status();
  if (!*row) return engine::NotFound("no camera with id " + std::to_string(camera_id));
  return Status::Ok();
}

Result<StoredCalibration> SqliteCalibrationStore::GetLocked(std::int64_t camera_id, int version) {
  auto stmt = db_->Prepare(std::string("SELECT ") + kColumns +
                           " FROM calibrations WHERE camera_id = ? AND version = ?");
  if (!stmt.ok()) return stmt.status();
  stmt->Bind(1, camera_id).Bind(2, static_cast<std::int64_t>(version));
  Result<bool> row = stmt->Step();
  if (!row.ok()) return row.status();
  if (!*row) return engine::NotFound(NoVersion(camera_id, version));
  return ReadRow(*stmt);
}

Result<StoredCalibration> SqliteCalibrationStore::Add(std::int64_t camera_id,
                                                      const engine::calib::Calibration& calibration,
                                                      std::string method, std::string quality_json,
                                                      bool activate) {
  std::string why;
  if (!calibration.IsValid(&why)) return engine::InvalidArgument("invalid calibration: " + why);
  const std::string text = api::CalibrationToJson(calibration).dump();
  MutexLock lock(mutex_);
  Transaction tx(db_);
  if (!tx.begin_status().ok()) return tx.begin_status();
  if (Status s = CheckCameraLocked(camera_id); !s.ok()) return s;

  auto next =
      db_->Prepare("SELECT coalesce(max(version), 0) + 1 FROM calibrations WHERE camera_id = ?");
  if (!next.ok()) return next.status();
  next->Bind(1, camera_id);
  if (Result<bool> row = next->Step(); !row.ok()) return row.status();
  const std::int64_t version = next->ColumnInt(0);

  if (activate) {
    auto off =
        db_->Prepare("UPDATE calibrations SET active = 0 WHERE camera_id = ? AND active = 1");
    if (!off.ok()) return off.status();
    off->Bind(1, camera_id);
    if (Status s = off->Run(); !s.ok()) return s;
  }
  auto insert = db_->Prepare(
      "INSERT INTO calibrations (camera_id, version, calibration, method, quality, active,"
      " created_at_ms) VALUES (?, ?, ?, ?, ?, ?, ?)");
  if (!insert.ok()) return insert.status();
  insert->Bind(1, camera_id).Bind(2, version).Bind(3, text).Bind(4, method);
  if (quality_json.empty()) {
    insert->BindNull(5);
  } else {
    insert->Bind(5, quality_json);
  }
  insert->Bind(6, std::int64_t{activate ? 1 : 0}).Bind(7, clock_());
  if (Status s = insert->Run(); !s.ok()) return s;
  Result<StoredCalibration> stored = GetLocked(camera_id, static_cast<int>(version));
  if (!stored.ok()) return stored.status();
  if (Status s = tx.Commit(); !s.ok()) return s;
  if (activate) ++revision_;
  return stored;
}

Result<StoredCalibration> SqliteCalibrationStore::Active(std::int64_t camera_id) {
  MutexLock lock(mutex_);
  auto stmt = db_->Prepare(std::string("SELECT ") + kColumns +
                           " FROM calibrations WHERE camera_id = ? AND active = 1");
  if (!stmt.ok()) return stmt.status();
  stmt->Bind(1, camera_id);
  Result<bool> row = stmt->Step();
  if (!row.ok()) return row.status();
  if (*row) return ReadRow(*stmt);
  if (Status s = CheckCameraLocked(camera_id); !s.ok()) return s;
  return engine::NotFound("camera " + std::to_string(camera_id) + " has no active calibration");
}

Result<std::vector<StoredCalibration>> SqliteCalibrationStore::History(std::int64_t camera_id) {
  MutexLock lock(mutex_);
  if (Status s = CheckCameraLocked(camera_id); !s.ok()) return s;
  auto stmt = db_->Prepare(std::string("SELECT ") + kColumns +
                           " FROM calibrations WHERE camera_id = ? ORDER BY version DESC");
  if (!stmt.ok()) return stmt.status();
  stmt->Bind(1, camera_id);
  std::vector<StoredCalibration> out;
  while (true) {
    Result<bool> row = stmt->Step();
    if (!row.ok()) return row.status();
    if (!*row) break;
    Result<StoredCalibration> c = ReadRow(*stmt);
    if (!c.ok()) return c.status();
    out.push_back(std::move(c).value());
  }
  return out;
}

Result<StoredCalibration> SqliteCalibrationStore::Activate(std::int64_t camera_id, int version) {
  MutexLock lock(mutex_);
  Transaction tx(db_);
  if (!tx.begin_status().ok()) return tx.begin_status();
  if (Status s = CheckCameraLocked(camera_id); !s.ok()) return s;
  Result<StoredCalibration> target = GetLocked(camera_id, version);
  if (!target.ok() || target->active) return target;
  // Off first, then on: the partial unique index allows one active row per camera at any time.
  auto off = db_->Prepare("UPDATE calibrations SET active = 0 WHERE camera_id = ? AND active = 1");
  if (!off.ok()) return off.status();
  off->Bind(1, camera_id);
  if (Status s = off->Run(); !s.ok()) return s;
  auto on = db_->Prepare("UPDATE calibrations SET active = 1 WHERE camera_id = ? AND version = ?");
  if (!on.ok()) return on.status();
  on->Bind(1, camera_id).Bind(2, static_cast<std::int64_t>(version));
  if (Status s = on->Run(); !s.ok()) return s;
  if (Status s = tx.Commit(); !s.ok()) return s;
  ++revision_;
  target->active = true;
  return target;
}

}  // namespace campos::server::store
