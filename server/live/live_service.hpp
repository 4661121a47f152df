// The running site: every enabled camera's stream read, processed and fused into world tracks,
// continuously. LiveService is the owner that builds the stages, starts and stops them, and
// answers the API's questions about the cameras (api::LiveView). The stages, each in its file
// (docs/live-service.md):
//   CaptureStage (a capture thread per camera) --Frame--> CameraScheduler (a bounded slot per
//   camera; a pool of workers, one frame of one camera per turn) --> CameraStage (the camera's
//   engine pipeline) --CameraScan--> ScanBus (in-process) --> FusionStage (the fusion thread)
//   --> the sinks (sinks.hpp): the stream, the track writer; and the metrics (metrics.hpp).
//
// Changes apply live: CameraChanged(id) (created, updated, calibration activated) and
// CameraDeleted(id) queue the camera for the control thread, which stops and restarts only its
// capture and pipeline; the HTTP thread that asked never waits for a stream to close.
//
// Owns its stages and the control thread. The repositories, sinks and logger outlive it.
// Thread-safe.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "api/calibration_repository.hpp"
#include "api/camera_repository.hpp"
#include "api/live_view.hpp"
#include "engine/fuse/coverage.hpp"
#include "engine/fuse/reporting.hpp"
#include "engine/fuse/world_tracker.hpp"
#include "engine/pipeline/camera_pipeline.hpp"
#include "server/live/ingest/camera_capture.hpp"
#include "server/live/sinks.hpp"
#include "server/log.hpp"

namespace campos::server {

struct LiveServiceOptions {
  int workers = 0;                // processing threads; 0: one per core
  std::size_t frame_queue = 2;    // frames waiting per camera; more are dropped (oldest first)
  double positions_rate_hz = 10;  // positions messages and stored points per second
  // Fusion takes scans in capture-time order (fusion_stage.hpp): they wait at least
  // reorder_window_s and at most max_hold_s for a camera that lags.
  double reorder_window_s = 0.0;
  double max_hold_s = 0.5;
  std::size_t fusion_queue = 4096;  // scans waiting for fusion; more drop the oldest, counted
  engine::pipeline::PipelineOptions pipeline;  // pipeline.cnn_model: null when not loaded ...
  std::string model_error;                     // ... and then why, for the cameras' status
  engine::fuse::FusionOptions fusion;
  engine::fuse::ReportOptions report;
  engine::fuse::CoverageOptions coverage;  // which cameras can see where, for `report`
  ingest::CaptureOptions capture;
  // World track ids continue after this (the largest stored), so they stay unique across runs.
  std::int64_t first_track_id = 1;

  bool IsValid(std::string* error) const;
};

class LiveService final : public api::LiveView {
 public:
  // Either sink may be null (no stream, no storage).
  LiveService(LiveServiceOptions options, api::CameraRepository* cameras,
              api::CalibrationRepository* calibrations, LiveSinks sinks, const Logger* logger);
  ~LiveService() override;
  LiveService(const LiveService&) = delete;
  LiveService& operator=(const LiveService&) = delete;

  // Starts the stages and every enabled camera in the repository.
  void Start();
  // Stops the cameras, lets fusion publish and hand its last points to the writer, and joins
  // every thread. Idempotent.
  void Stop();

  void CameraChanged(std::int64_t camera_id);
  void CameraDeleted(std::int64_t camera_id);

  // The camera-state messages a new WebSocket client gets first.
  std::vector<std::string> CameraStateMessages() const;

  // api::LiveView
  engine::Result<api::CameraStatus> Status(std::int64_t camera_id) const override;
  engine::Result<std::string> SnapshotJpeg(std::int64_t camera_id, bool overlay) const override;
  // Encoded once per processed frame and overlay (the latest kept per camera), shared by every
  // client that asks; live_jpeg_encodes() counts the encodings.
  engine::Result<api::LiveFrame> LiveJpeg(std::int64_t camera_id, bool overlay) const override;
  std::optional<std::pair<int, int>> FrameSize(std::int64_t camera_id) const override;
  std::string PrometheusMetrics() const override;

  std::int64_t live_jpeg_encodes() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace campos::server
