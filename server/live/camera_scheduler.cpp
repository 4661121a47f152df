#include "server/live/camera_scheduler.hpp"

#include <utility>

namespace campos::server {

std::int64_t CameraSlot::dropped() const {
  MutexLock lock(&mutex_);
  return dropped_;
}

CameraScheduler::~CameraScheduler() { Stop(); }

void CameraScheduler::Start(int workers) {
  if (!workers_.empty()) return;
  for (int i = 0; i < workers; ++i) workers_.emplace_back([this] { WorkerLoop(); });
}

void CameraScheduler::Stop() {
  {
    MutexLock lock(&ready_mutex_);
    stopping_ = true;
  }
  ready_cv_.NotifyAll();
  for (auto& t : workers_) t.join();
  workers_.clear();
}

void CameraScheduler::Offer(const std::shared_ptr<CameraSlot>& slot, ingest::Frame&& frame) {
  bool schedule = false;
  {
    MutexLock lock(&slot->mutex_);
    if (slot->closed_) return;
    if (slot->backpressure_) {
      while (!slot->closed_ && slot->frames_.size() >= frame_queue_) slot->space_.Wait(lock);
      if (slot->closed_) return;
    }
    slot->frames_.push_back(std::move(frame));
    while (slot->frames_.size() > frame_queue_) {
      slot->frames_.pop_front();
      ++slot->dropped_;
    }
    if (!slot->scheduled_) {
      slot->scheduled_ = true;
      schedule = true;
    }
  }
  if (schedule) MakeReady(slot);
}

void CameraScheduler::Close(CameraSlot& slot) {
  {
    MutexLock lock(&slot.mutex_);
    slot.closed_ = true;
    slot.frames_.clear();
  }
  slot.space_.NotifyAll();
}

void CameraScheduler::MakeReady(std::shared_ptr<CameraSlot> slot) {
  MutexLock lock(&ready_mutex_);
  ready_.push_back(std::move(slot));
  ready_cv_.NotifyOne();
}

std::shared_ptr<CameraSlot> CameraScheduler::NextReady() {
  MutexLock lock(&ready_mutex_);
  while (!stopping_ && ready_.empty()) ready_cv_.Wait(lock);
  if (ready_.empty()) return nullptr;  // stopping and nothing left
  auto slot = std::move(ready_.front());
  ready_.pop_front();
  return slot;
}

void CameraScheduler::WorkerLoop() {
  while (std::shared_ptr<CameraSlot> slot = NextReady()) {
    // To the back of the queue after one frame: fair between cameras.
    if (RunOne(*slot)) MakeReady(std::move(slot));
  }
}

bool CameraScheduler::RunOne(CameraSlot& slot) {
  ingest::Frame frame;
  {
    MutexLock lock(&slot.mutex_);
    if (slot.frames_.empty() || slot.closed_) {
      slot.scheduled_ = false;
      return false;
    }
    frame = std::move(slot.frames_.front());
    slot.frames_.pop_front();
  }
  slot.space_.NotifyOne();
  if (std::optional<CameraScan> scan = slot.stage_->Process(frame)) bus_->Publish(std::move(*scan));
  MutexLock lock(&slot.mutex_);
  const bool again = !slot.frames_.empty() && !slot.closed_;
  if (!again) slot.scheduled_ = false;
  return again;
}

}  // namespace campos::server
