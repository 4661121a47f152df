#include "server/store/camera_store.hpp"

#include <chrono>

#include <nlohmann/json.hpp>

namespace campos::server::store {

using api::Camera;
using engine::Result;
using engine::Status;

namespace {

constexpr const char* kColumns =
    "id, name, url, enabled, description, created_at_ms, updated_at_ms, options";

// The options column holds CameraOptionsToJson's text; only this store writes it.
std::string OptionsText(const api::CameraOptions& options) {
  return api::CameraOptionsToJson(options).dump();
}

api::CameraOptions ReadOptions(const std::string& text) {
  std::vector<api::FieldError> errors;
  auto parsed = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  auto options = api::ParseCameraOptions(parsed, "/options", &errors);
  return options.value_or(api::CameraOptions{});
}

Camera ReadCamera(const Statement& row) {
  Camera c;
  c.id = row.ColumnInt(0);
  c.name = row.ColumnText(1);
  c.url = row.ColumnText(2);
  c.enabled = row.ColumnInt(3) != 0;
  c.description = row.ColumnText(4);
  c.created_at_ms = row.ColumnInt(5);
  c.updated_at_ms = row.ColumnInt(6);
  c.options = ReadOptions(row.ColumnText(7));
  return c;
}

// The columns a client sets, as ?1 to ?5, in the order of both INSERT and UPDATE.
void BindClientColumns(Statement* stmt, const std::string& name, const std::string& url,
                       bool enabled, const std::string& description,
                       const api::CameraOptions& options) {
  stmt->Bind(1, name)
      .Bind(2, url)
      .Bind(3, std::int64_t{enabled ? 1 : 0})
      .Bind(4, description)
      .Bind(5, OptionsText(options));
}

// A UNIQUE failure on the name becomes a message about the name.
Status NameTaken(const Status& s, const std::string& name) {
  if (s.code() != engine::StatusCode::kAlreadyExists) return s;
  return engine::AlreadyExists("a camera named '" + name + "' already exists");
}

}  // namespace

std::int64_t SqliteCameraStore::SystemNowMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

SqliteCameraStore::SqliteCameraStore(Database* db, Mutex* db_mutex, Clock clock)
    : db_(db),
      mutex_(db_mutex),
      clock_(std::move(clock)),
      revision_(static_cast<std::uint64_t>(std::chrono::duration_cast<std::chrono::microseconds>(
                                               std::chrono::system_clock::now().time_since_epoch())
                                               .count())) {}

Result<std::vector<Camera>> SqliteCameraStore::List() {
  MutexLock lock(mutex_);
  auto stmt = db_->Prepare(std::string("SELECT ") + kColumns + " FROM cameras ORDER BY id");
  if (!stmt.ok()) return stmt.status();
  std::vector<Camera> cameras;
  while (true) {
    Result<bool> row = stmt->Step();
    if (!row.ok()) return row.status();
    if (!*row) break;
    cameras.push_back(ReadCamera(*stmt));
  }
  return cameras;
}

Result<Camera> SqliteCameraStore::GetLocked(std::int64_t id) {
  auto stmt = db_->Prepare(std::string("SELECT ") + kColumns + " FROM cameras WHERE id = ?");
  if (!stmt.ok()) return stmt.status();
  stmt->Bind(1, id);
  Result<bool> row = stmt->Step();
  if (!row.ok()) return row.status();
  if (!*row) return engine::NotFound("no camera with id " + std::to_string(id));
  return ReadCamera(*stmt);
}

Result<Camera> SqliteCameraStore::Get(std::int64_t id) {
  MutexLock lock(mutex_);
  return GetLocked(id);
}

Result<Camera> SqliteCameraStore::Create(const api::CameraCreate& camera) {
  MutexLock lock(mutex_);
  ++revision_;
  std::int64_t now = clock_();
  auto stmt = db_->Prepare(
      "INSERT INTO cameras (name, url, enabled, description, options, created_at_ms,"
      " updated_at_ms) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?6)");
  if (!stmt.ok()) return stmt.status();
  BindClientColumns(&*stmt, camera.name, camera.url, camera.enabled, camera.description,
                    camera.options);
  stmt->Bind(6, now);
  if (Status s = stmt->Run(); !s.ok()) return NameTaken(s, camera.name);
  return GetLocked(db_->LastInsertRowId());
}

Result<Camera> SqliteCameraStore::Update(std::int64_t id, const api::CameraPatch& patch) {
  MutexLock lock(mutex_);
  ++revision_;
  Result<Camera> current = GetLocked(id);
  if (!current.ok() || patch.empty()) return current;
  Camera next = *current;
  if (patch.name) next.name = *patch.name;
  if (patch.url) next.url = *patch.url;
  if (patch.enabled) next.enabled = *patch.enabled;
  if (patch.description) next.description = *patch.description;
  if (patch.options) next.options = *patch.options;
  next.updated_at_ms = clock_();
  // One statement: it applies in full or not at all.
  auto stmt = db_->Prepare(
      "UPDATE cameras SET name = ?1, url = ?2, enabled = ?3, description = ?4, options = ?5,"
      " updated_at_ms = ?6 WHERE id = ?7");
  if (!stmt.ok()) return stmt.status();
  BindClientColumns(&*stmt, next.name, next.url, next.enabled, next.description, next.options);
  stmt->Bind(6, next.updated_at_ms).Bind(7, id);
  if (Status s = stmt->Run(); !s.ok()) return NameTaken(s, next.name);
  return next;
}

Status SqliteCameraStore::Delete(std::int64_t id) {
  MutexLock lock(mutex_);
  ++revision_;
  auto stmt = db_->Prepare("DELETE FROM cameras WHERE id = ?");
  if (!stmt.ok()) return stmt.status();
  stmt->Bind(1, id);
  if (Status s = stmt->Run(); !s.ok()) return s;
  if (db_->Changes() == 0) return engine::NotFound("no camera with id " + std::to_string(id));
  return Status::Ok();
}

}  // namespace campos::server::store
