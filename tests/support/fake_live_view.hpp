// An api::LiveView for unit tests: statuses, snapshots and metrics set by the test.
// Thread-safe.
#pragma once

#include <map>
#include <mutex>
#include <optional>
#include <string>

#include "api/live_view.hpp"

namespace campos::testing {

class FakeLiveView final : public api::LiveView {
 public:
  void SetStatus(const api::CameraStatus& status) {
    std::lock_guard lock(mutex_);
    statuses_[status.id] = status;
  }
  void SetSnapshot(std::int64_t id, std::string jpeg) {
    std::lock_guard lock(mutex_);
    snapshots_[id] = std::move(jpeg);
  }
  void SetMetrics(std::string text) {
    std::lock_guard lock(mutex_);
    metrics_ = std::move(text);
  }
  // The overlay flag of the last snapshot asked for.
  std::optional<bool> last_overlay() const {
    std::lock_guard lock(mutex_);
    return last_overlay_;
  }

  engine::Result<api::CameraStatus> Status(std::int64_t id) const override {
    std::lock_guard lock(mutex_);
    auto it = statuses_.find(id);
    if (it == statuses_.end()) return engine::NotFound("not running");
    return it->second;
  }
  engine::Result<std::string> SnapshotJpeg(std::int64_t id, bool overlay) const override {
    std::lock_guard lock(mutex_);
    last_overlay_ = overlay;
    if (statuses_.count(id) == 0) return engine::NotFound("not running");
    auto it = snapshots_.find(id);
    if (it == snapshots_.end()) return engine::Unavailable("camera has no frame yet");
    return it->second;
  }
  std::optional<std::pair<int, int>> FrameSize(std::int64_t id) const override {
    std::lock_guard lock(mutex_);
    auto it = statuses_.find(id);
    if (it == statuses_.end() || it->second.width <= 0) return std::nullopt;
    return std::make_pair(it->second.width, it->second.height);
  }
  std::string PrometheusMetrics() const override {
    std::lock_guard lock(mutex_);
    return metrics_;
  }

 private:
  mutable std::mutex mutex_;
  std::map<std::int64_t, api::CameraStatus> statuses_;
  std::map<std::int64_t, std::string> snapshots_;
  std::string metrics_;
  mutable std::optional<bool> last_overlay_;
};

}  // namespace campos::testing
