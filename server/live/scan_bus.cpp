#include "server/live/scan_bus.hpp"

#include <utility>

namespace campos::server {

void InProcessScanBus::Publish(CameraScan scan) {
  MutexLock lock(&mutex_);
  queue_.push_back(std::move(scan));
  while (queue_.size() > capacity_) {
    queue_.pop_front();
    ++dropped_;
  }
}

bool InProcessScanBus::Take(std::chrono::steady_clock::time_point deadline,
                            std::vector<CameraScan>* scans) {
  MutexLock lock(&mutex_);
  while (!closed_ && std::chrono::steady_clock::now() < deadline) {
    closed_cv_.WaitUntil(lock, deadline);
  }
  for (auto& s : queue_) scans->push_back(std::move(s));
  queue_.clear();
  return closed_;
}

void InProcessScanBus::Close() {
  {
    MutexLock lock(&mutex_);
    closed_ = true;
  }
  closed_cv_.NotifyAll();
}

long InProcessScanBus::dropped() const {
  MutexLock lock(&mutex_);
  return dropped_;
}

}  // namespace campos::server
