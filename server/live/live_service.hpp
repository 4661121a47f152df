// The running site: every enabled camera's stream read, processed and fused into world tracks,
// continuously. Data flow (design.md):
//   CameraCapture (a thread per camera) --Frame--> the camera's slot (bounded: the oldest frame
//   is dropped and counted when processing falls behind) --> a worker of the pool (sized to the
//   cores) runs the camera's CameraPipeline --CameraScan, a plain timestamped message--> the
//   fusion thread (WorldTracker, reporting) --> StreamHub (WebSocket), TrackWriter (SQLite).
// A worker never runs one camera's pipeline on two threads at once; each camera takes one frame
// per turn, so one busy camera cannot starve the others.
//
// Changes apply live: CameraChanged(id) (created, updated, calibration activated) and
// CameraDeleted(id) queue the camera for the control thread, which stops and restarts only its
// capture and pipeline; the HTTP thread that asked never waits for a stream to close.
//
// Owns its threads. The repositories, hub, writer and logger outlive it. Thread-safe.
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
#include "server/log.hpp"

namespace campos::server {

class StreamHub;
namespace store {
class TrackWriter;
}  // namespace store

struct LiveServiceOptions {
  int workers = 0;                // processing threads; 0: one per core
  std::size_t frame_queue = 2;    // frames waiting per camera; more are dropped (oldest first)
  double positions_rate_hz = 10;  // positions messages and stored points per second
  // Fusion takes scans in capture-time order, up to the oldest of every delivering camera's
  // newest scan (a watermark), so that one camera processed later than another does not put its
  // scans out of order (fusion would drop them, counted). Scans wait at least reorder_window_s
  // and at most max_hold_s for a camera that lags.
  double reorder_window_s = 0.0;
  double max_hold_s = 0.5;
  std::size_t fusion_queue = 4096;  // scans waiting for fusion; more drop the oldest, counted
  engine::pipeline::PipelineOptions pipeline;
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
  // `hub` and `writer` may be null (no stream, no storage).
  LiveService(LiveServiceOptions options, api::CameraRepository* cameras,
              api::CalibrationRepository* calibrations, StreamHub* hub, store::TrackWriter* writer,
              const Logger* logger);
  ~LiveService() override;
  LiveService(const LiveService&) = delete;
  LiveService& operator=(const LiveService&) = delete;

  // Starts the threads and every enabled camera in the repository.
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
