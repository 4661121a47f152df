// What the API may ask of the running cameras: their status, their latest frame, and the
// service's metrics. The server's LiveService implements it; API tests use a fake. Thread-safe.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "engine/status.hpp"

namespace campos::api {

// A camera's life, as GET /cameras/{id}/status and the WebSocket `camera` message name it.
enum class CameraState { kConnecting, kStreaming, kStalled, kReconnecting, kFailed, kDisabled };
const char* CameraStateName(CameraState state);  // "connecting", "streaming", ...

struct CameraStatus {
  std::int64_t id = 0;
  CameraState state = CameraState::kConnecting;
  std::string last_error;  // in words; empty when none yet
  // The class of last_error: "refused", "no_route", "unauthorized", "not_found", "timeout",
  // "codec", "closed" or "other" (server/ingest/stream_failure.hpp); empty while there is none.
  std::string failure;
  // The stream's failures since the camera (re)started, by class, every class listed.
  std::vector<std::pair<std::string, std::int64_t>> failures;
  std::int64_t since_ms = 0;  // Unix ms: when it entered `state`
  int width = 0;              // of its frames; 0 before the first
  int height = 0;
  double fps_in = 0;   // frames read per second, over the last few seconds
  double fps_out = 0;  // frames processed per second
  std::int64_t frames_in = 0;
  std::int64_t frames_processed = 0;
  // Of them, those the detector analysed (options.detect_fps passes the others over).
  std::int64_t frames_analysed = 0;
  std::int64_t frames_dropped = 0;  // read but never processed: processing fell behind
  std::int64_t reconnects = 0;
  double processing_ms = 0;        // median over the last frames
  double latency_ms = 0;           // capture to the end of processing, median over the last frames
  std::int64_t last_frame_ms = 0;  // Unix ms of the last frame read; 0: none
  bool positioning = false;        // has a valid calibration: its targets reach the world
  std::string positioning_error;   // why not, when not
  int tracks = 0;                  // image tracks it follows now
  // The detector kind actually running ("motion", "cnn" or "hybrid"; see CameraOptions::detector),
  // and, when it is not the one its options ask for, why in words ("the model ... is missing:
  // running motion"); empty when it is.
  std::string detector;
  std::string detector_note;
};

// GET /api/v1/cameras/{id}/live.mjpeg: multipart/x-mixed-replace with this boundary, at the
// client's ?fps= (frames per second, from kMjpegMinFps to kMjpegMaxFps).
inline constexpr std::string_view kMjpegBoundary = "campos-mjpeg-frame";
inline constexpr double kMjpegMinFps = 0.1;
inline constexpr double kMjpegMaxFps = 10;
inline constexpr double kMjpegDefaultFps = 5;

// A camera's latest processed frame as JPEG, shared: every client of the live MJPEG that asks
// for the same frame (same serial, same overlay) gets the same bytes, encoded once.
struct LiveFrame {
  std::uint64_t serial = 0;  // grows with every frame processed (of any camera); 0: none
  std::shared_ptr<const std::string> jpeg;
};

class LiveView {
 public:
  virtual ~LiveView() = default;

  // NotFound when the service runs no such camera (unknown id).
  virtual engine::Result<CameraStatus> Status(std::int64_t camera_id) const = 0;
  // The latest frame as JPEG; with `overlay` its detections and tracks are drawn on it.
  // NotFound (no such camera) or Unavailable (no frame yet).
  virtual engine::Result<std::string> SnapshotJpeg(std::int64_t camera_id, bool overlay) const = 0;
  // The same picture as SnapshotJpeg, for the live MJPEG: encoded at most once per processed
  // frame and overlay, however many clients ask. NotFound or Unavailable as SnapshotJpeg. The
  // default encodes on every call (SnapshotJpeg) and numbers a picture by a hash of its bytes, so
  // that an unchanged one is not sent again; the live service overrides it.
  virtual engine::Result<LiveFrame> LiveJpeg(std::int64_t camera_id, bool overlay) const;
  // The size of the camera's frames, once one was read (for checking a calibration's image size).
  virtual std::optional<std::pair<int, int>> FrameSize(std::int64_t camera_id) const = 0;
  // The Prometheus text exposition (version 0.0.4) of every metric of the service.
  virtual std::string PrometheusMetrics() const = 0;
};

}  // namespace campos::api
