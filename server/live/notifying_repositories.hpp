// Repositories that tell the live service what changed: each forwards to the store it wraps
// and, after a change that succeeded, calls `changed(camera_id)` (a camera created, updated or
// deleted; a calibration activated). A failed request changes nothing and notifies nobody.
// Thread-safe when the wrapped store is; `changed` must not block (LiveService queues it).
#pragma once

#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "api/calibration_repository.hpp"
#include "api/camera_repository.hpp"

namespace campos::server {

using CameraChanged = std::function<void(std::int64_t camera_id)>;

class NotifyingCameraRepository final : public api::CameraRepository {
 public:
  NotifyingCameraRepository(api::CameraRepository* inner, CameraChanged changed)
      : inner_(inner), changed_(std::move(changed)) {}

  engine::Result<std::vector<api::Camera>> List() override { return inner_->List(); }
  engine::Result<api::Camera> Get(std::int64_t id) override { return inner_->Get(id); }
  engine::Result<api::Camera> Create(const api::CameraCreate& camera) override {
    auto r = inner_->Create(camera);
    if (r.ok()) changed_(r->id);
    return r;
  }
  engine::Result<api::Camera> Update(std::int64_t id, const api::CameraPatch& patch) override {
    auto r = inner_->Update(id, patch);
    if (r.ok() && !patch.empty()) changed_(id);
    return r;
  }
  engine::Status Delete(std::int64_t id) override {
    auto s = inner_->Delete(id);
    if (s.ok()) changed_(id);
    return s;
  }
  std::optional<std::uint64_t> Revision() const override { return inner_->Revision(); }

 private:
  api::CameraRepository* inner_;
  CameraChanged changed_;
};

class NotifyingCalibrationRepository final : public api::CalibrationRepository {
 public:
  NotifyingCalibrationRepository(api::CalibrationRepository* inner, CameraChanged changed)
      : inner_(inner), changed_(std::move(changed)) {}

  engine::Result<api::StoredCalibration> Add(std::int64_t camera_id,
                                             const engine::calib::Calibration& calibration,
                                             std::string method, std::string quality_json,
                                             bool activate) override {
    auto r =
        inner_->Add(camera_id, calibration, std::move(method), std::move(quality_json), activate);
    if (r.ok() && activate) changed_(camera_id);
    return r;
  }
  engine::Result<api::StoredCalibration> Active(std::int64_t camera_id) override {
    return inner_->Active(camera_id);
  }
  engine::Result<std::vector<api::StoredCalibration>> History(std::int64_t camera_id) override {
    return inner_->History(camera_id);
  }
  engine::Result<api::StoredCalibration> Activate(std::int64_t camera_id, int version) override {
    auto r = inner_->Activate(camera_id, version);
    if (r.ok()) changed_(camera_id);
    return r;
  }

  std::optional<std::uint64_t> Revision() const override { return inner_->Revision(); }

 private:
  api::CalibrationRepository* inner_;
  CameraChanged changed_;
};

}  // namespace campos::server
