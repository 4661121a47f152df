#include "engine/pipeline/frame_detector.hpp"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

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
  if (!(flow_min_score >= 0 && flow_min_score <= 1)) {
    *error = "the hybrid's flow_min_score must be in [0, 1]";
    return false;
  }
  if (flow_points < 1 || flow_points > 500 || flow_min_points < 1 ||
      flow_min_points > flow_points) {
    *error = "the hybrid's flow_points must be in [1, 500] and flow_min_points in [1, flow_points]";
    return false;
  }
  if (!(flow_max_error_px > 0)) {
    *error = "the hybrid's flow_max_error_px must be positive";
    return false;
  }
  return true;
}

std::vector<detect::Detection> CarryByFlow(const cv::Mat& previous, const cv::Mat& current,
                                           const std::vector<detect::Detection>& boxes,
                                           const HybridOptions& options, FlowCarryStats* stats) {
  FlowCarryStats local;
  if (stats == nullptr) stats = &local;
  std::vector<detect::Detection> moved;
  if (previous.empty() || current.empty() || previous.size() != current.size() ||
      previous.type() != CV_8UC1 || current.type() != CV_8UC1) {
    stats->dropped += static_cast<long>(boxes.size());
    return moved;
  }
  const cv::Rect image(0, 0, previous.cols, previous.rows);
  std::vector<cv::Point2f> from;
  std::vector<std::size_t> owner;  // from[i] lies in boxes[owner[i]]
  std::vector<cv::Point2f> corners;
  for (std::size_t b = 0; b < boxes.size(); ++b) {
    const cv::Rect2f& box = boxes[b].box_px;
    const cv::Rect body = cv::Rect(cv::Rect2f(box.x + 0.25f * box.width, box.y, 0.5f * box.width,
                                              0.6f * box.height)) &
                          image;
    if (body.width < 3 || body.height < 3) continue;
    corners.clear();
    cv::goodFeaturesToTrack(previous(body), corners, options.flow_points, 0.01, 2.0);
    for (const cv::Point2f& p : corners) {
      from.push_back(p + cv::Point2f(static_cast<float>(body.x), static_cast<float>(body.y)));
      owner.push_back(b);
    }
  }
  std::vector<std::vector<float>> dx(boxes.size()), dy(boxes.size());
  if (!from.empty()) {
    std::vector<cv::Point2f> to, back;
    std::vector<unsigned char> ok, ok_back;
    std::vector<float> error;
    const cv::Size window(15, 15);
    cv::calcOpticalFlowPyrLK(previous, current, from, to, ok, error, window, 2);
    cv::calcOpticalFlowPyrLK(current, previous, to, back, ok_back, error, window, 2);
    const float max2 = options.flow_max_error_px * options.flow_max_error_px;
    for (std::size_t i = 0; i < from.size(); ++i) {
      const cv::Point2f round_trip = back[i] - from[i];
      if (!ok[i] || !ok_back[i] || round_trip.dot(round_trip) > max2) continue;
      dx[owner[i]].push_back(to[i].x - from[i].x);
      dy[owner[i]].push_back(to[i].y - from[i].y);
    }
  }
  auto median = [](std::vector<float>& v) {
    std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
    return v[v.size() / 2];
  };
  for (std::size_t b = 0; b < boxes.size(); ++b) {
    if (static_cast<int>(dx[b].size()) < options.flow_min_points) {
      ++stats->dropped;
      continue;
    }
    const cv::Point2f shift(median(dx[b]), median(dy[b]));
    detect::Detection d = boxes[b];
    d.box_px.x += shift.x;
    d.box_px.y += shift.y;
    d.centroid_px += shift;
    d.foot_px += shift;
    d.head_px += shift;
    moved.push_back(d);
    ++stats->carried;
  }
  return moved;
}

AnalysisScale ChooseAnalysisScale(cv::Size stream, int long_side) {
  AnalysisScale scale;
  scale.working = stream;
  const int longer = std::max(stream.width, stream.height);
  if (long_side <= 0 || longer <= long_side || stream.width <= 0 || stream.height <= 0) {
    return scale;
  }
  scale.factor = (longer + long_side - 1) / long_side;
  scale.working =
      cv::Size(std::max(1, stream.width / scale.factor), std::max(1, stream.height / scale.factor));
  scale.sx = static_cast<double>(stream.width) / scale.working.width;
  scale.sy = static_cast<double>(stream.height) / scale.working.height;
  return scale;
}

detect::Detection ToStreamPixels(const detect::Detection& d, const AnalysisScale& scale) {
  if (scale.factor == 1) return d;
  const auto sx = static_cast<float>(scale.sx);
  const auto sy = static_cast<float>(scale.sy);
  detect::Detection out = d;
  out.box_px =
      cv::Rect2f(d.box_px.x * sx, d.box_px.y * sy, d.box_px.width * sx, d.box_px.height * sy);
  out.centroid_px = cv::Point2f(d.centroid_px.x * sx, d.centroid_px.y * sy);
  out.foot_px = cv::Point2f(d.foot_px.x * sx, d.foot_px.y * sy);
  out.head_px = cv::Point2f(d.head_px.x * sx, d.head_px.y * sy);
  out.area_px = d.area_px * sx * sy;
  return out;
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
  if (analysis_long_side != 0 && (analysis_long_side < 64 || analysis_long_side > 8192)) {
    *error = "analysis_long_side must be 0 (the stream's size) or in [64, 8192] pixels";
    return false;
  }
  if (!(detect_hz >= 0 && detect_hz <= 1000)) {
    *error = "detect_hz must be 0 (the kind's default) or in (0, 1000] runs a second";
    return false;
  }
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

const cv::Mat& FrameDetector::Working(const cv::Mat& frame) {
  if (frame.size() != stream_size_) {  // the first frame (the models refuse a later change)
    stream_size_ = frame.size();
    scale_ = ChooseAnalysisScale(stream_size_, options_.analysis_long_side);
  }
  if (scale_.factor == 1) return frame;
  cv::resize(frame, working_, scale_.working, 0, 0, cv::INTER_AREA);
  return working_;
}

Result<FrameDetections> FrameDetector::Process(const cv::Mat& stream_frame, double time_s) {
  if (stream_frame.empty()) return InvalidArgument("empty frame");
  ++stats_.frames;
  FrameDetections out;
  if (!rate_.Due(time_s)) {
    out.analysed = false;
    return out;
  }
  ++stats_.analysed;
  const cv::Mat& frame = Working(stream_frame);
  auto result = Detect(frame, time_s, &out);
  if (!result.ok()) return result;
  if (scale_.factor != 1) {
    for (auto* list : {&out.input.detections, &out.input.continuation, &out.shown}) {
      for (detect::Detection& d : *list) d = ToStreamPixels(d, scale_);
    }
  }
  return out;
}

Status FrameDetector::Detect(const cv::Mat& frame, double time_s, FrameDetections* result) {
  FrameDetections& out = *result;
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
      return Status::Ok();
    case DetectorKind::kCnn:
      out.cnn_ran = true;
      break;
    case DetectorKind::kHybrid:
      out.cnn_ran = schedule_.Due(time_s);
      break;
  }
  const bool flow = options_.kind == DetectorKind::kHybrid && options_.hybrid.flow_between;
  if (flow) {
    if (frame.channels() == 1) {
      frame.copyTo(grey_);
    } else {
      cv::cvtColor(frame, grey_, frame.channels() == 4 ? cv::COLOR_BGRA2GRAY : cv::COLOR_BGR2GRAY);
    }
    carried_ = CarryByFlow(previous_grey_, grey_, carried_, options_.hybrid, &stats_.flow);
    moving.insert(moving.end(), carried_.begin(), carried_.end());
    std::swap(previous_grey_, grey_);
  }
  if (out.cnn_ran) {
    auto found = options_.cnn_model->Detect(frame, options_.cnn);
    if (!found.ok()) return found.status();
    ++stats_.cnn_runs;
    out.input.detections = std::move(*found);
    out.shown = out.input.detections;
    if (flow) {
      carried_.clear();
      for (const detect::Detection& d : out.input.detections) {
        if (d.score >= options_.hybrid.flow_min_score) carried_.push_back(d);
      }
    }
  } else {
    out.input.detected = false;
    out.shown = moving;
  }
  out.input.continuation = std::move(moving);
  return Status::Ok();
}

}  // namespace campos::engine::pipeline
