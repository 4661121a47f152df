// The hop between the camera stages and the fusion stage: each CameraScan (one camera's
// positioned targets at one capture time) is published by the worker that made it and taken by
// the site's fusion stage at its next tick.
//
// The interface is what a broker can carry too (a topic per site, one message per scan: a
// CameraScan is plain numbers): Publish never waits for the consumer, and Take hands over what
// has arrived by a deadline. InProcessScanBus is the one in this process; a broker's (MQTT) comes
// with the scale-out work.
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <vector>

#include "engine/fuse/observation.hpp"
#include "engine/thread_annotations.hpp"

namespace campos::server {

// What a camera hands to fusion: its positioned targets at one capture time.
struct CameraScan {
  std::int64_t camera_id = 0;
  double time_s = 0;  // capture time, Unix seconds
  std::vector<engine::fuse::WorldObservation> observations;
};

class ScanBus {
 public:
  virtual ~ScanBus() = default;

  // From any camera stage's thread; never blocks on the consumer. A full bus drops its oldest
  // scan and counts it (dropped()).
  virtual void Publish(CameraScan scan) = 0;
  // The consumer's: appends to `*scans` every scan waiting, after waiting until `deadline` (or
  // Close). True once the bus is closed: the scans appended are then the last.
  virtual bool Take(std::chrono::steady_clock::time_point deadline,
                    std::vector<CameraScan>* scans) = 0;
  // No more scans are coming: a Take waiting returns now. Idempotent.
  virtual void Close() = 0;
  // Scans dropped because the consumer fell behind, since the start.
  virtual long dropped() const = 0;
};

// A bounded queue in memory. Thread-safe: any number of publishers, one consumer.
class InProcessScanBus final : public ScanBus {
 public:
  explicit InProcessScanBus(std::size_t capacity) : capacity_(capacity) {}

  void Publish(CameraScan scan) override EXCLUDES(mutex_);
  bool Take(std::chrono::steady_clock::time_point deadline, std::vector<CameraScan>* scans) override
      EXCLUDES(mutex_);
  void Close() override EXCLUDES(mutex_);
  long dropped() const override EXCLUDES(mutex_);

 private:
  const std::size_t capacity_;
  mutable Mutex mutex_;
  // Wakes the consumer only to close: it takes the queue at its own ticks, so a scan's arrival
  // costs no wake-up.
  CondVar closed_cv_;
  std::deque<CameraScan> queue_ GUARDED_BY(mutex_);  // oldest first
  long dropped_ GUARDED_BY(mutex_) = 0;
  bool closed_ GUARDED_BY(mutex_) = false;
};

}  // namespace campos::server
