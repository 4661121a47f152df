// An in-memory CameraRepository: the test seam for the API, and the reference the SQLite store is
// checked against (tests/server/camera_store_test.cpp). Thread-safe.
#pragma once

#include <algorithm>
#include <atomic>
#include <map>

#include "api/camera_repository.hpp"
#include "api/http.hpp"
#include "engine/thread_annotations.hpp"

namespace campos::testing {

class MemoryCameraRepository final : public api::CameraRepository {
 public:
  engine::Result<std::vector<api::Camera>> List() override {
    MutexLock lock(&mutex_);
    std::vector<api::Camera> out;
    for (const auto& [id, c] : cameras_) out.push_back(c);
    return out;
  }
  engine::Result<api::Camera> Get(std::int64_t id) override {
    MutexLock lock(&mutex_);
    auto it = cameras_.find(id);
    if (it == cameras_.end()) return engine::NotFound("no camera with id " + std::to_string(id));
    return it->second;
  }
  engine::Result<api::Camera> Create(const api::CameraCreate& create) override {
    MutexLock lock(&mutex_);
    ++revision_;
    if (NameTaken(create.name, 0)) return Taken(create.name);
    api::Camera c;
    c.id = ++last_id_;
    c.name = create.name;
    c.url = create.url;
    c.enabled = create.enabled;
    c.description = create.description;
    c.options = create.options;
    c.created_at_ms = c.updated_at_ms = ++clock_;
    cameras_[c.id] = c;
    return c;
  }
  engine::Result<api::Camera> Update(std::int64_t id, const api::CameraPatch& patch) override {
    MutexLock lock(&mutex_);
    ++revision_;
    auto it = cameras_.find(id);
    if (it == cameras_.end()) return engine::NotFound("no camera with id " + std::to_string(id));
    if (patch.empty()) return it->second;
    if (patch.name && NameTaken(*patch.name, id)) return Taken(*patch.name);
    api::Camera& c = it->second;
    if (patch.name) c.name = *patch.name;
    if (patch.url) c.url = *patch.url;
    if (patch.enabled) c.enabled = *patch.enabled;
    if (patch.description) c.description = *patch.description;
    if (patch.options) c.options = *patch.options;
    c.updated_at_ms = ++clock_;
    return c;
  }
  engine::Status Delete(std::int64_t id) override {
    MutexLock lock(&mutex_);
    ++revision_;
    if (cameras_.erase(id) == 0) return engine::NotFound("no camera with id " + std::to_string(id));
    return engine::Status::Ok();
  }
  std::optional<std::uint64_t> Revision() const override { return revision_.load(); }

 private:
  bool NameTaken(const std::string& name, std::int64_t except) const REQUIRES(mutex_) {
    return std::any_of(cameras_.begin(), cameras_.end(), [&](const auto& entry) {
      return entry.first != except && api::EqualsIgnoreCase(entry.second.name, name);
    });
  }
  static engine::Status Taken(const std::string& name) {
    return engine::AlreadyExists("a camera named '" + name + "' already exists");
  }

  Mutex mutex_;
  std::atomic<std::uint64_t> revision_{1};
  std::map<std::int64_t, api::Camera> cameras_ GUARDED_BY(mutex_);
  std::int64_t last_id_ GUARDED_BY(mutex_) = 0;
  std::int64_t clock_ GUARDED_BY(mutex_) = 1'700'000'000'000;
};

}  // namespace campos::testing
