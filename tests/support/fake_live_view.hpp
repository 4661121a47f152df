// An api::LiveView for unit tests: statuses, snapshots and metrics set by the test.
// Thread-safe.
#pragma once

#include <map>
#include <memory>
#include <optional>
#include <string>

#include "api/live_view.hpp"
#include "engine/thread_annotations.hpp"

namespace campos::testing {

class FakeLiveView final : public api::LiveView {
 public:
  void SetStatus(const api::CameraStatus& status) {
    MutexLock lock(&mutex_);
    statuses_[status.id] = status;
  }
  void SetSnapshot(std::int64_t id, std::string jpeg) {
    MutexLock lock(&mutex_);
    snapshots_[id] = std::move(jpeg);
    ++serial_;
  }
  // Every LiveJpeg call then gives a new frame (a camera faster than any client's rate).
  void SetEveryLiveFrameNew(bool every) {
    MutexLock lock(&mutex_);
    every_frame_new_ = every;
  }
  // Forgets the camera: its status and picture (a deleted camera).
  void Remove(std::int64_t id) {
    MutexLock lock(&mutex_);
    statuses_.erase(id);
    snapshots_.erase(id);
  }
  int live_calls() const {
    MutexLock lock(&mutex_);
    return live_calls_;
  }
  void SetMetrics(std::string text) {
    MutexLock lock(&mutex_);
    metrics_ = std::move(text);
  }
  // The overlay flag of the last snapshot asked for.
  std::optional<bool> last_overlay() const {
    MutexLock lock(&mutex_);
    return last_overlay_;
  }

  engine::Result<api::CameraStatus> Status(std::int64_t id) const override {
    MutexLock lock(&mutex_);
    auto it = statuses_.find(id);
    if (it == statuses_.end()) return engine::NotFound("not running");
    return it->second;
  }
  engine::Result<std::string> SnapshotJpeg(std::int64_t id, bool overlay) const override {
    MutexLock lock(&mutex_);
    last_overlay_ = overlay;
    if (statuses_.count(id) == 0) return engine::NotFound("not running");
    auto it = snapshots_.find(id);
    if (it == snapshots_.end()) return engine::Unavailable("camera has no frame yet");
    return it->second;
  }
  engine::Result<api::LiveFrame> LiveJpeg(std::int64_t id, bool overlay) const override {
    MutexLock lock(&mutex_);
    ++live_calls_;
    last_overlay_ = overlay;
    if (statuses_.count(id) == 0) return engine::NotFound("not running");
    auto it = snapshots_.find(id);
    if (it == snapshots_.end()) return engine::Unavailable("camera has no frame yet");
    if (every_frame_new_) ++serial_;
    return api::LiveFrame{serial_, std::make_shared<const std::string>(it->second)};
  }
  std::optional<std::pair<int, int>> FrameSize(std::int64_t id) const override {
    MutexLock lock(&mutex_);
    auto it = statuses_.find(id);
    if (it == statuses_.end() || it->second.width <= 0) return std::nullopt;
    return std::make_pair(it->second.width, it->second.height);
  }
  std::string PrometheusMetrics() const override {
    MutexLock lock(&mutex_);
    return metrics_;
  }

 private:
  mutable Mutex mutex_;
  std::map<std::int64_t, api::CameraStatus> statuses_ GUARDED_BY(mutex_);
  std::map<std::int64_t, std::string> snapshots_ GUARDED_BY(mutex_);
  std::string metrics_ GUARDED_BY(mutex_);
  mutable std::optional<bool> last_overlay_ GUARDED_BY(mutex_);
  mutable std::uint64_t serial_ GUARDED_BY(mutex_) = 0;
  mutable int live_calls_ GUARDED_BY(mutex_) = 0;
  bool every_frame_new_ GUARDED_BY(mutex_) = false;
};

}  // namespace campos::testing
