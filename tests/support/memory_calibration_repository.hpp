// An in-memory CalibrationRepository: the test seam for the calibration resource, and the
// reference the SQLite store is checked against (tests/server/calibration_store_test.cpp).
// It asks `cameras` (not owned, outlives it) whether a camera exists; it does not see a camera's
// deletion (the SQLite store's cascade does). Thread-safe.
#pragma once

#include <atomic>
#include <map>
#include <string>
#include <vector>

#include "api/calibration_repository.hpp"
#include "api/camera_repository.hpp"
#include "engine/thread_annotations.hpp"

namespace campos::testing {

class MemoryCalibrationRepository final : public api::CalibrationRepository {
 public:
  explicit MemoryCalibrationRepository(api::CameraRepository* cameras) : cameras_(cameras) {}

  engine::Result<api::StoredCalibration> Add(std::int64_t camera_id,
                                             const engine::calib::Calibration& calibration,
                                             std::string method, std::string quality_json,
                                             bool activate) override {
    std::string why;
    if (!calibration.IsValid(&why)) return engine::InvalidArgument("invalid calibration: " + why);
    MutexLock lock(&mutex_);
    if (engine::Status s = CheckCamera(camera_id); !s.ok()) return s;
    std::vector<api::StoredCalibration>& versions = by_camera_[camera_id];
    if (activate) {
      for (auto& v : versions) v.active = false;
    }
    api::StoredCalibration c;
    c.camera_id = camera_id;
    c.version = static_cast<int>(versions.size()) + 1;
    c.calibration = calibration;
    c.method = std::move(method);
    c.quality_json = std::move(quality_json);
    c.active = activate;
    c.created_at_ms = ++clock_;
    versions.push_back(c);
    if (activate) ++revision_;
    return c;
  }

  engine::Result<api::StoredCalibration> Active(std::int64_t camera_id) override {
    MutexLock lock(&mutex_);
    if (engine::Status s = CheckCamera(camera_id); !s.ok()) return s;
    for (const auto& v : by_camera_[camera_id]) {
      if (v.active) return v;
    }
    return engine::NotFound("camera " + std::to_string(camera_id) + " has no active calibration");
  }

  engine::Result<std::vector<api::StoredCalibration>> History(std::int64_t camera_id) override {
    MutexLock lock(&mutex_);
    if (engine::Status s = CheckCamera(camera_id); !s.ok()) return s;
    const auto& versions = by_camera_[camera_id];
    return std::vector<api::StoredCalibration>(versions.rbegin(), versions.rend());
  }

  engine::Result<api::StoredCalibration> Activate(std::int64_t camera_id, int version) override {
    MutexLock lock(&mutex_);
    if (engine::Status s = CheckCamera(camera_id); !s.ok()) return s;
    auto& versions = by_camera_[camera_id];
    if (version < 1 || version > static_cast<int>(versions.size())) {
      return engine::NotFound("camera " + std::to_string(camera_id) +
                              " has no calibration version " + std::to_string(version));
    }
    for (auto& v : versions) v.active = v.version == version;
    ++revision_;
    return versions[static_cast<std::size_t>(version - 1)];
  }

  std::optional<std::uint64_t> Revision() const override { return revision_.load(); }

 private:
  engine::Status CheckCamera(std::int64_t camera_id) {
    engine::Result<api::Camera> camera = cameras_->Get(camera_id);
    return camera.ok() ? engine::Status::Ok() : camera.status();
  }

  api::CameraRepository* cameras_;
  Mutex mutex_;
  std::atomic<std::uint64_t> revision_{0};
  std::map<std::int64_t, std::vector<api::StoredCalibration>> by_camera_ GUARDED_BY(mutex_);
  std::int64_t clock_ GUARDED_BY(mutex_) = 1'700'000'000'000;
};

}  // namespace campos::testing
