// The capture stage of one running camera: its ingest::CameraCapture (a capture thread and a
// watchdog thread that read the stream and reconnect), wired to the camera's slot in the
// CameraScheduler (each frame) and to its CameraStage (each change of state).
//
// Owns the capture and its threads, from Start to Stop. The frames and states are handled on
// the capture's threads; `on_state` is called there too, after the stage took a change (to
// publish it). Start, Stop and Snapshot are thread-safe.
#pragma once

#include <functional>
#include <memory>

#include "api/camera_repository.hpp"
#include "server/live/camera_scheduler.hpp"
#include "server/live/camera_stage.hpp"
#include "server/live/ingest/camera_capture.hpp"
#include "server/log.hpp"

namespace campos::server {

class CaptureStage {
 public:
  using StateChanged = std::function<void(const CameraStage&)>;

  // The capture of `record`'s URL for `stage`, offering frames to the scheduler. The scheduler,
  // the logger and whatever `on_state` uses outlive the capture stage.
  CaptureStage(const api::Camera& record, const ingest::CaptureOptions& options,
               std::shared_ptr<CameraStage> stage, CameraScheduler* scheduler,
               StateChanged on_state, const Logger* logger);
  ~CaptureStage();  // Stop()
  CaptureStage(const CaptureStage&) = delete;
  CaptureStage& operator=(const CaptureStage&) = delete;

  void Start();
  // No more frames or states: the slot closes (a capture waiting for room gives up), then the
  // capture's threads end. Idempotent.
  void Stop();

  ingest::CaptureSnapshot Snapshot() const { return capture_->Snapshot(); }
  std::int64_t frames_dropped() const { return slot_->dropped(); }

 private:
  const std::shared_ptr<CameraStage> stage_;
  CameraScheduler* const scheduler_;
  const std::shared_ptr<CameraSlot> slot_;
  std::unique_ptr<ingest::CameraCapture> capture_;
};

}  // namespace campos::server
