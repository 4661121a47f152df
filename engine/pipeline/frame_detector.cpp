#include "engine/pipeline/frame_detector.hpp"

#include <cmath>

namespace campos::engine::pipeline {

std::string_view DetectorKindName(DetectorKind kind) {
  switch (kind) {
    case DetectorKind::kMotion:
      return "motion";
    case DetectorKind::kCnn:
      return "cnn";
    case DetectorKind::kHybrid:
      return "hybrid";
  }
  return "motion";
}

Result<DetectorKind> ParseDetectorKind(std::string_view name) {
  if (name == "motion") return DetectorKind::kMotion;
  if (name == "cnn") return DetectorKind::kCnn;
  if (name == "hybrid") return DetectorKind::kHybrid;
  return InvalidArgument("detector '" + std::string(name) +
                         "' is not one of motion, cnn and hybrid");
}

bool HybridOptions::IsValid(std::string* error) const {
  if (!(cnn_hz > 0 && cnn_hz <= 100)) {
    *error = "the hybrid's cnn_hz must be in (0, 100] runs a second";
    return false;
  }
  return true;
}

bool CnnSchedule::Due(double time_s) {
  if (!started_ || time_s < last_frame_s_) {
    started_ = true;
    frame_interval_s_ = 0;
    last_frame_s_ = time_s;
    last_run_s_ = time_s;
    return true;
  }
  const double dt = time_s - last_frame_s_;
  last_frame_s_ = time_s;
  // Smoothed, so that one late frame does not move the tolerance much.
  frame_interval_s_ = frame_interval_s_ == 0 ? dt : 0.8 * frame_interval_s_ + 0.2 * dt;
  if (time_s + 0.5 * frame_interval_s_ >= last_run_s_ + period_s_) {
    last_run_s_ = time_s;
    return true;
  }
  return false;
}

bool FrameDetectorOptions::IsValid(std::string* error) const {
  if (kind != DetectorKind::kMotion) {
    if (cnn_model == nullptr) {
      *error = "the " + std::string(DetectorKindName(kind)) + " detector needs the CNN model";
      return false;
    }
    if (!cnn.IsValid(error)) return false;
  }
  if (kind == DetectorKind::kHybrid && !hybrid.IsValid(error)) return false;
  return true;
}

Result<std::unique_ptr<FrameDetector>> FrameDetector::Create(const FrameDetectorOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) return InvalidArgument(error);
  std::unique_ptr<FrameDetector> d(new FrameDetector(options));
  const bool motion = options.kind == DetectorKind::kMotion ||
                      (options.kind == DetectorKind::kHybrid && options.hybrid.motion_between);
  if (motion) {
    auto made = detect::CreateDetector(options.model, options.shadow, options.vibe, options.mog2);
    if (!made.ok()) return made.status();
    d->motion_ = std::move(*made);
  }
  return d;
}

Result<FrameDetections> FrameDetector::Process(const cv::Mat& frame, double time_s) {
  if (frame.empty()) return InvalidArgument("empty frame");
  ++stats_.frames;
  FrameDetections out;
  std::vector<detect::Detection> moving;
  if (motion_) {
    auto found = motion_->Process(frame);
    if (!found.ok()) return found.status();
    moving = std::move(*found);
    ++stats_.motion_runs;
  }
  switch (options_.kind) {
    case DetectorKind::kMotion:
      out.input.detections = moving;
      out.shown = std::move(moving);
      return out;
    case DetectorKind::kCnn:
      out.cnn_ran = true;
      break;
    case DetectorKind::kHybrid:
      out.cnn_ran = schedule_.Due(time_s);
      break;
  }
  if (out.cnn_ran) {
    auto found = options_.cnn_model->Detect(frame, options_.cnn);
    if (!found.ok()) return found.status();
    ++stats_.cnn_runs;
    out.input.detections = std::move(*found);
    out.shown = out.input.detections;
  } else {
    out.input.detected = false;
    out.shown = moving;
  }
  out.input.continuation = std::move(moving);
  return out;
}

}  // namespace campos::engine::pipeline
