// The camera pipeline stage: one running camera's processing (engine::pipeline::CameraPipeline:
// detection, image tracking, positioning) and what the API reads of it (state, counters, the
// last frame with its detections and tracks, the live JPEGs).
//
// Owns the camera's pipeline, which runs on a worker of the CameraScheduler, one worker at a
// time (the scheduler guarantees it): Process is called from there only. Everything else is
// thread-safe: the capture thread sets the state, the HTTP threads read the status and the
// pictures. A restart of the camera makes a new CameraStage; an old one lives on until the last
// worker and HTTP reader let go of it.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "api/camera_repository.hpp"
#include "api/live_view.hpp"
#include "api/stream_messages.hpp"
#include "engine/calib/calibration.hpp"
#include "engine/fuse/coverage.hpp"
#include "engine/pipeline/camera_pipeline.hpp"
#include "engine/thread_annotations.hpp"
#include "server/live/ingest/camera_capture.hpp"
#include "server/live/ingest/frame.hpp"
#include "server/live/recent_stats.hpp"
#include "server/live/scan_bus.hpp"
#include "server/log.hpp"

namespace campos::server {

class CameraStage {
 public:
  // The camera of `record`, with its active `calibration` (if any) and `base` pipeline options
  // (the record's own options override them). Disabled, or failed when its pipeline cannot be
  // built: it then has no pipeline (has_pipeline() false) and its state says why. `frame_serials`
  // numbers the processed frames of every camera (api::LiveFrame::serial); it and `logger`
  // outlive the stage.
  // The record's detector (motion, cnn, hybrid) needs base.cnn_model for the CNN kinds; without
  // it, or when the CNN pipeline cannot be built, the camera runs the motion model and its
  // status's detector_note says why (`model_error`: why the service has no model).
  CameraStage(const api::Camera& record, std::optional<engine::calib::Calibration> calibration,
              const engine::pipeline::PipelineOptions& base, const std::string& model_error,
              std::atomic<std::uint64_t>* frame_serials, const Logger* logger);
  CameraStage(const CameraStage&) = delete;
  CameraStage& operator=(const CameraStage&) = delete;

  std::int64_t id() const { return id_; }
  const std::string& name() const { return name_; }
  bool enabled() const { return enabled_; }
  bool has_pipeline() const { return pipeline_ != nullptr; }

  // On a worker: runs the pipeline on `frame` (the image is kept as the last frame, not copied).
  // The scan for fusion, when the camera positions and the stage has not stopped.
  std::optional<CameraScan> Process(ingest::Frame& frame) EXCLUDES(state_mutex_);

  // From the capture: a new state. False when nothing changed (or the stage has stopped): then
  // there is nothing to publish.
  bool SetState(api::CameraState state, const std::string& error) EXCLUDES(state_mutex_);
  // The stage takes no more states and hands no more scans to fusion.
  void MarkStopped() { stopped_ = true; }

  api::CameraMessage StateMessage() const EXCLUDES(state_mutex_);
  // The stage's part of the status (state, processing, positioning), on top of the capture's:
  // `capture` is its snapshot, if the camera has a capture.
  void FillStatus(const std::optional<ingest::CaptureSnapshot>& capture,
                  api::CameraStatus* status) const EXCLUDES(state_mutex_);
  // Whether it positions, and so counts in fusion's coverage.
  bool positioning() const EXCLUDES(state_mutex_);
  std::string positioning_error() const EXCLUDES(state_mutex_);
  // Where the camera sees, when it positions.
  std::optional<engine::fuse::CameraCoverage> Coverage(
      const engine::fuse::CoverageOptions& options) const EXCLUDES(state_mutex_);

  // The last frame as JPEG, with the overlay when asked (api::LiveView::SnapshotJpeg).
  engine::Result<std::string> SnapshotJpeg(bool overlay) const EXCLUDES(state_mutex_);
  // The same, encoded once per processed frame and overlay and shared by every client that asks;
  // `*encodes` counts the encodings.
  engine::Result<api::LiveFrame> LiveJpeg(bool overlay, std::atomic<std::int64_t>* encodes)
      EXCLUDES(jpeg_mutex_, state_mutex_);

 private:
  // A copy of the last frame and, for the overlay, its detections and tracks; Unavailable before
  // the first frame. `serial`, when not null, gets the frame's serial.
  engine::Result<cv::Mat> LastPicture(bool overlay, std::vector<engine::detect::Detection>* dets,
                                      std::vector<engine::track::TrackOutput>* tracks,
                                      std::uint64_t* serial) const EXCLUDES(state_mutex_);
  // Counts a failed frame and logs the first and every thousandth.
  void CountFailure(const engine::Status& status) EXCLUDES(state_mutex_);
  engine::Status NoFrameYet() const REQUIRES(state_mutex_);

  const std::int64_t id_;
  const std::string name_;
  const bool enabled_;
  const std::optional<engine::calib::Calibration> calibration_;
  const double max_range_m_;  // the camera's own range for fusion's coverage (0: none)
  std::atomic<std::uint64_t>* const frame_serials_;
  const Logger* const logger_;
  std::atomic<bool> stopped_{false};

  // Used by one worker at a time (the scheduler guarantees it); null when disabled or failed.
  std::unique_ptr<engine::pipeline::CameraPipeline> pipeline_;

  // What the API reads.
  mutable Mutex state_mutex_;
  api::CameraState state_ GUARDED_BY(state_mutex_) = api::CameraState::kConnecting;
  std::string last_error_ GUARDED_BY(state_mutex_);
  std::int64_t since_ms_ GUARDED_BY(state_mutex_) = 0;
  std::int64_t processed_ GUARDED_BY(state_mutex_) = 0;
  std::int64_t analysed_ GUARDED_BY(state_mutex_) = 0;
  std::int64_t pipeline_errors_ GUARDED_BY(state_mutex_) = 0;
  Window processing_ms_ GUARDED_BY(state_mutex_){200};
  Window latency_ms_ GUARDED_BY(state_mutex_){200};
  RateMeter out_rate_ GUARDED_BY(state_mutex_);
  cv::Mat last_frame_ GUARDED_BY(state_mutex_);
  std::uint64_t frame_serial_ GUARDED_BY(state_mutex_) = 0;  // last_frame_'s
  std::vector<engine::detect::Detection> last_detections_ GUARDED_BY(state_mutex_);
  std::vector<engine::track::TrackOutput> last_tracks_ GUARDED_BY(state_mutex_);
  bool positioning_ GUARDED_BY(state_mutex_) = false;
  // The detector kind running, and why it is not the one the camera asks for (empty if it is).
  std::string detector_ GUARDED_BY(state_mutex_) = "motion";
  std::string detector_note_ GUARDED_BY(state_mutex_);
  std::string positioning_error_ GUARDED_BY(state_mutex_);

  // The live MJPEG's JPEG of the latest frame, without and with the overlay ([0], [1]): encoded
  // by the first client that asks for a new frame, shared by the others. Held while encoding, so
  // that a second client asking at the same tick waits for it rather than encoding again.
  // Taken before state_mutex_, never after.
  Mutex jpeg_mutex_;
  api::LiveFrame encoded_[2] GUARDED_BY(jpeg_mutex_);
};

}  // namespace campos::server
