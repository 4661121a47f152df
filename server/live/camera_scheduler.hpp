// The camera scheduler: each camera's slot of frames waiting for processing, and the pool of
// workers that run the cameras' pipeline stages.
//
// A capture thread offers each frame to its camera's slot (bounded: frame_queue frames; when it
// is full the oldest is dropped and counted, or, for a file read as fast as possible, the capture
// waits for room). A camera with frames waiting is in the ready queue once; a worker takes it,
// runs one frame through its CameraStage, hands the scan to the ScanBus, and puts the camera at
// the back of the queue if more frames wait. So a worker never runs one camera's pipeline on two
// threads at once, and one busy camera cannot starve the others.
//
// Owns the worker threads (Start to Stop). Offer, Close and the slot's counters are thread-safe.
#pragma once

#include <cstddef>
#include <cstdint>
#include <deque>
#include <memory>
#include <thread>
#include <vector>

#include "engine/thread_annotations.hpp"
#include "server/live/camera_stage.hpp"
#include "server/live/ingest/frame.hpp"
#include "server/live/scan_bus.hpp"

namespace campos::server {

class CameraScheduler;

// One camera's place in the scheduler: its frames waiting, oldest first.
class CameraSlot {
 public:
  // `backpressure`: the capture waits for room instead of dropping (a file read as fast as
  // possible, pace=fast: its frames are all wanted, as fast as processing takes them).
  CameraSlot(std::shared_ptr<CameraStage> stage, bool backpressure)
      : stage_(std::move(stage)), backpressure_(backpressure) {}

  std::int64_t dropped() const EXCLUDES(mutex_);  // frames dropped because processing fell behind

 private:
  friend class CameraScheduler;

  const std::shared_ptr<CameraStage> stage_;
  const bool backpressure_;
  mutable Mutex mutex_;
  CondVar space_;  // a backpressure capture waits on it for room
  std::deque<ingest::Frame> frames_ GUARDED_BY(mutex_);
  bool scheduled_ GUARDED_BY(mutex_) = false;  // in the ready queue or being run
  bool closed_ GUARDED_BY(mutex_) = false;
  std::int64_t dropped_ GUARDED_BY(mutex_) = 0;
};

class CameraScheduler {
 public:
  // `frame_queue` frames wait per camera; `bus` takes the scans and outlives the scheduler.
  CameraScheduler(std::size_t frame_queue, ScanBus* bus) : frame_queue_(frame_queue), bus_(bus) {}
  ~CameraScheduler();  // Stop()
  CameraScheduler(const CameraScheduler&) = delete;
  CameraScheduler& operator=(const CameraScheduler&) = delete;

  // Starts `workers` threads; once.
  void Start(int workers) EXCLUDES(ready_mutex_);
  // Joins the workers once the cameras in the ready queue are through (closed slots are
  // skipped). Idempotent.
  void Stop() EXCLUDES(ready_mutex_);

  // On the camera's capture thread.
  void Offer(const std::shared_ptr<CameraSlot>& slot, ingest::Frame&& frame) EXCLUDES(ready_mutex_);
  // The camera stops: its frames are dropped, and a capture waiting for room gives up.
  void Close(CameraSlot& slot);

 private:
  void WorkerLoop() EXCLUDES(ready_mutex_);
  // Takes the next camera with a frame to run; nothing when stopping and nothing is left.
  std::shared_ptr<CameraSlot> NextReady() EXCLUDES(ready_mutex_);
  void MakeReady(std::shared_ptr<CameraSlot> slot) EXCLUDES(ready_mutex_);
  // One frame of `slot` through its stage; true when more frames wait.
  bool RunOne(CameraSlot& slot);

  const std::size_t frame_queue_;
  ScanBus* const bus_;
  std::vector<std::thread> workers_;  // Start and Stop only

  Mutex ready_mutex_;
  CondVar ready_cv_;
  std::deque<std::shared_ptr<CameraSlot>> ready_ GUARDED_BY(ready_mutex_);
  bool stopping_ GUARDED_BY(ready_mutex_) = false;
};

}  // namespace campos::server
