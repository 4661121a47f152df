#include "server/live/camera_stage.hpp"

#include <chrono>
#include <cmath>
#include <utility>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace campos::server {
namespace {

using SteadyClock = std::chrono::steady_clock;

std::int64_t UnixNowMs() {
  const double s =
      std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
  return static_cast<std::int64_t>(std::llround(s * 1000));
}

// A track's label on the pictures: its id, and its class when known ("12 person").
std::string TrackLabel(const engine::track::TrackOutput& track) {
  if (track.cls == engine::ObjectClass::kUnknown) return std::to_string(track.id);
  return std::to_string(track.id) + " " + std::string(engine::ClassName(track.cls));
}

// The snapshot's and the live MJPEG's picture: the frame, with the overlay its detections
// (orange, thin) and its tracks with their labels (green), as JPEG quality 80. `image` is the
// caller's own copy (LastPicture), so the overlay is drawn on it in place.
engine::Result<std::string> EncodePicture(cv::Mat image,
                                          const std::vector<engine::detect::Detection>& detections,
                                          const std::vector<engine::track::TrackOutput>& tracks,
                                          bool overlay) {
  if (overlay) {
    if (image.channels() == 1) cv::cvtColor(image, image, cv::COLOR_GRAY2BGR);
    for (const auto& d : detections) {
      cv::rectangle(image, cv::Rect(d.box_px), cv::Scalar(0, 200, 255), 1);
    }
    for (const auto& t : tracks) {
      cv::rectangle(image, cv::Rect(t.box_px), cv::Scalar(0, 255, 0), 2);
      cv::putText(image, TrackLabel(t),
                  cv::Point(static_cast<int>(t.box_px.x), static_cast<int>(t.box_px.y) - 3),
                  cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 255, 0), 1);
    }
  }
  std::vector<unsigned char> jpeg;
  if (!cv::imencode(".jpg", image, jpeg, {cv::IMWRITE_JPEG_QUALITY, 80})) {
    return engine::Internal("JPEG encoding failed");
  }
  return std::string(jpeg.begin(), jpeg.end());
}

}  // namespace

CameraStage::CameraStage(const api::Camera& record,
                         std::optional<engine::calib::Calibration> calibration,
                         const engine::pipeline::PipelineOptions& base,
                         const std::string& model_error, std::atomic<std::uint64_t>* frame_serials,
                         const Logger* logger)
    : id_(record.id),
      name_(record.name),
      enabled_(record.enabled),
      calibration_(record.enabled ? std::move(calibration) : std::nullopt),
      max_range_m_(record.options.max_range_m),
      frame_serials_(frame_serials),
      logger_(logger) {
  MutexLock lock(&state_mutex_);
  since_ms_ = UnixNowMs();
  if (!record.enabled) {
    state_ = api::CameraState::kDisabled;
    return;
  }
  engine::pipeline::PipelineOptions options = base;
  options.model = record.options.model;
  options.shadow = record.options.shadow;
  if (record.options.grey) options.vibe.colour = false;
  options.analysis_long_side = record.options.analysis_long_side;
  options.detect_hz = record.options.detect_fps;
  // The detector the camera asks for, or the motion model when the CNN cannot serve it.
  auto kind = engine::pipeline::ParseDetectorKind(record.options.detector);
  options.detector = kind.ok() ? *kind : engine::pipeline::DetectorKind::kMotion;
  if (!kind.ok()) {
    detector_note_ = kind.status().message() + ": running motion";
  } else if (options.detector != engine::pipeline::DetectorKind::kMotion && !options.cnn_model) {
    detector_note_ =
        (model_error.empty() ? std::string("no detector model is loaded") : model_error) +
        ": running motion";
    options.detector = engine::pipeline::DetectorKind::kMotion;
  }
  // A hybrid's rate is its CNN's: a hybrid camera fallen back to motion analyses every frame.
  if (record.options.detector == "hybrid" &&
      options.detector != engine::pipeline::DetectorKind::kHybrid) {
    options.detect_hz = 0;
  }
  auto pipeline = engine::pipeline::CameraPipeline::Create(record.id, options, calibration_);
  if (!pipeline.ok() && options.detector != engine::pipeline::DetectorKind::kMotion) {
    detector_note_ = "the " + record.options.detector + " detector cannot be built (" +
                     pipeline.status().message() + "): running motion";
    options.detector = engine::pipeline::DetectorKind::kMotion;
    if (record.options.detector == "hybrid") options.detect_hz = 0;
    pipeline = engine::pipeline::CameraPipeline::Create(record.id, options, calibration_);
  }
  if (!pipeline.ok()) {
    state_ = api::CameraState::kFailed;
    last_error_ = "cannot build its pipeline: " + pipeline.status().message();
    return;
  }
  detector_ = std::string(engine::pipeline::DetectorKindName(options.detector));
  if (!detector_note_.empty()) {
    logger_->Warn("camera_detector_fallback", {{"camera", id_},
                                               {"name", name_},
                                               {"asked", record.options.detector},
                                               {"running", detector_},
                                               {"reason", detector_note_}});
  }
  pipeline_ = std::move(*pipeline);
  positioning_ = pipeline_->positioning();
  positioning_error_ = pipeline_->positioning_error();
}

std::optional<CameraScan> CameraStage::Process(ingest::Frame& frame) {
  const auto t0 = SteadyClock::now();
  auto out = pipeline_->Process(frame.image, frame.capture_unix_s);
  const auto t1 = SteadyClock::now();
  if (!out.ok()) {
    CountFailure(out.status());
    return std::nullopt;
  }
  bool positioning = false;
  {
    MutexLock lock(&state_mutex_);
    ++processed_;
    analysed_ += out->analysed;
    processing_ms_.Add(std::chrono::duration<double, std::milli>(t1 - t0).count());
    latency_ms_.Add(std::chrono::duration<double, std::milli>(t1 - frame.captured).count());
    out_rate_.Tick(t1);
    last_frame_ = frame.image;  // the frame is ours: no copy
    frame_serial_ = ++*frame_serials_;
    if (out->analysed) {  // a frame passed over keeps the last boxes on the overlay
      last_detections_ = out->detections;
      last_tracks_ = out->tracks;
    }
    if (positioning_ && !pipeline_->positioning()) {
      positioning_ = false;
      positioning_error_ = pipeline_->positioning_error();
      logger_->Warn("camera_cannot_position",
                    {{"camera", id_}, {"name", name_}, {"reason", positioning_error_}});
    }
    positioning = positioning_;
  }
  // A frame passed over (detect_fps) sends a scan with no observations: fusion takes it as the
  // camera's clock moving on (its watermark), never as seeing nothing there, so a camera
  // analysed a few times a second does not hold the other cameras' positions back.
  if (!positioning || stopped_) return std::nullopt;
  CameraScan scan;
  scan.camera_id = id_;
  scan.time_s = frame.capture_unix_s;
  scan.observations = std::move(out->observations);
  return scan;
}

void CameraStage::CountFailure(const engine::Status& status) {
  std::int64_t errors = 0;
  {
    MutexLock lock(&state_mutex_);
    errors = ++pipeline_errors_;
    last_error_ = "processing failed: " + status.message();
  }
  if (errors == 1 || errors % 1000 == 0) {
    logger_->Warn(
        "camera_processing_failed",
        {{"camera", id_}, {"name", name_}, {"error", status.message()}, {"count", errors}});
  }
}

bool CameraStage::SetState(api::CameraState state, const std::string& error) {
  if (stopped_) return false;
  MutexLock lock(&state_mutex_);
  if (state_ == state && last_error_ == error) return false;
  state_ = state;
  if (!error.empty() || state == api::CameraState::kStreaming) last_error_ = error;
  since_ms_ = UnixNowMs();
  return true;
}

api::CameraMessage CameraStage::StateMessage() const {
  MutexLock lock(&state_mutex_);
  api::CameraMessage m;
  m.time_ms = UnixNowMs();
  m.camera_id = id_;
  m.name = name_;
  m.state = api::CameraStateName(state_);
  m.error = last_error_;
  return m;
}

void CameraStage::FillStatus(const std::optional<ingest::CaptureSnapshot>& capture,
                             api::CameraStatus* st) const {
  const auto now = SteadyClock::now();
  MutexLock lock(&state_mutex_);
  st->state = state_;
  st->last_error = last_error_;
  // The capture's class goes with the capture's error; an error of the pipeline's has none.
  if (capture && capture->failure && !st->last_error.empty() &&
      capture->last_error == st->last_error) {
    st->failure = ingest::StreamFailureName(*capture->failure);
  }
  st->since_ms = since_ms_;
  st->frames_processed = processed_;
  st->frames_analysed = analysed_;
  st->fps_out = out_rate_.PerSecond(now);
  st->processing_ms = processing_ms_.Quantile(0.5);
  st->latency_ms = latency_ms_.Quantile(0.5);
  st->positioning = positioning_;
  st->positioning_error = positioning_error_;
  st->tracks = static_cast<int>(last_tracks_.size());
  st->detector = detector_;
  st->detector_note = detector_note_;
}

bool CameraStage::positioning() const {
  MutexLock lock(&state_mutex_);
  return positioning_;
}

std::string CameraStage::positioning_error() const {
  MutexLock lock(&state_mutex_);
  return positioning_error_;
}

std::optional<engine::fuse::CameraCoverage> CameraStage::Coverage(
    const engine::fuse::CoverageOptions& options) const {
  if (!positioning() || !calibration_) return std::nullopt;
  return engine::fuse::CameraCoverage(*calibration_, max_range_m_, options);
}

engine::Status CameraStage::NoFrameYet() const {
  return engine::Unavailable("camera " + std::to_string(id_) + " has no frame yet (state " +
                             api::CameraStateName(state_) +
                             (last_error_.empty() ? "" : ": " + last_error_) + ")");
}

engine::Result<cv::Mat> CameraStage::LastPicture(bool overlay,
                                                 std::vector<engine::detect::Detection>* dets,
                                                 std::vector<engine::track::TrackOutput>* tracks,
                                                 std::uint64_t* serial) const {
  MutexLock lock(&state_mutex_);
  if (last_frame_.empty()) return NoFrameYet();
  if (serial != nullptr) *serial = frame_serial_;
  if (overlay) {
    *dets = last_detections_;
    *tracks = last_tracks_;
  }
  // A deep copy, taken under the lock: the caller encodes it on its own thread while the worker
  // replaces and frees last_frame_. Sharing the buffer instead would order that free after the
  // caller's reads only through cv::Mat's reference count, which OpenCV also drops inside its
  // library (cvtColor, imencode), where ThreadSanitizer cannot see it; a copy of a D1 frame costs
  // about 0.1 ms, once per frame and picture kind (LiveJpeg's cache).
  return last_frame_.clone();
}

engine::Result<std::string> CameraStage::SnapshotJpeg(bool overlay) const {
  std::vector<engine::detect::Detection> detections;
  std::vector<engine::track::TrackOutput> tracks;
  auto image = LastPicture(overlay, &detections, &tracks, nullptr);
  if (!image.ok()) return image.status();
  return EncodePicture(*image, detections, tracks, overlay);
}

engine::Result<api::LiveFrame> CameraStage::LiveJpeg(bool overlay,
                                                     std::atomic<std::int64_t>* encodes) {
  MutexLock jpeg_lock(&jpeg_mutex_);
  api::LiveFrame& cached = encoded_[overlay ? 1 : 0];
  std::uint64_t serial = 0;
  {
    // The serial first: a frame already encoded is not copied out again.
    MutexLock lock(&state_mutex_);
    if (last_frame_.empty()) return NoFrameYet();
    if (cached.serial == frame_serial_) return cached;
  }
  std::vector<engine::detect::Detection> detections;
  std::vector<engine::track::TrackOutput> tracks;
  auto image = LastPicture(overlay, &detections, &tracks, &serial);
  if (!image.ok()) return image.status();
  auto jpeg = EncodePicture(*image, detections, tracks, overlay);
  if (!jpeg.ok()) return jpeg.status();
  ++*encodes;
  cached.serial = serial;
  cached.jpeg = std::make_shared<const std::string>(std::move(*jpeg));
  return cached;
}

}  // namespace campos::server
