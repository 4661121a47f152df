// The detection stage of one camera's pipeline, for each of the detector kinds a camera may use:
//   motion  the background model (engine/detect/detector.hpp) on every frame: anything that
//           moves, class unknown;
//   cnn     the CNN (engine/detect/cnn_detector.hpp) on every frame: persons and vehicles, with
//           their classes and scores;
//   hybrid  the CNN a few times a second (HybridOptions::cnn_hz, by the frames' timestamps, so
//           that the rate follows the camera's frame rate: every 4th frame at 10 fps, every 10th
//           at 25 fps for 2.5 Hz) and the motion model on every frame. The CNN's boxes start,
//           confirm and continue tracks; the motion model's only continue them, between the
//           CNN's runs and where it missed (track::TrackerInput::continuation), so the motion
//           model's merged groups, split bodies and shadows never become targets of their own.
// Owns its background model; the CNN model is shared (one net per worker thread, inside
// CnnModel). Not thread-safe: one per camera, fed in frame order.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <opencv2/core.hpp>

#include "engine/detect/cnn_detector.hpp"
#include "engine/detect/detector.hpp"
#include "engine/status.hpp"
#include "engine/track/tracker.hpp"

namespace campos::engine::pipeline {

enum class DetectorKind { kMotion, kCnn, kHybrid };

// "motion", "cnn" or "hybrid".
std::string_view DetectorKindName(DetectorKind kind);
Result<DetectorKind> ParseDetectorKind(std::string_view name);

struct HybridOptions {
  // How often the CNN runs, per second of the stream's time. At a frame rate at or under it the
  // CNN runs on every frame.
  double cnn_hz = 2.5;
  // The motion model's boxes between the CNN's runs (continuation only). Off: the tracks coast
  // on their filters between runs, and the motion model is not run at all (cheaper).
  bool motion_between = true;

  bool IsValid(std::string* error) const;
};

// When the hybrid's CNN runs: on the first frame, then on the first frame at or after one
// period (1 / cnn_hz) since its last run, within half a frame interval (so that 10 fps at 2.5 Hz
// is exactly every 4th frame, whatever the timestamps' rounding). A timestamp that goes back
// (a source that restarted) runs it at once and starts over.
class CnnSchedule {
 public:
  explicit CnnSchedule(double hz) : period_s_(hz > 0 ? 1.0 / hz : 0) {}
  // Whether the CNN runs on the frame captured at `time_s`; call once per frame, in order.
  bool Due(double time_s);

 private:
  double period_s_;
  double last_run_s_ = 0;
  double last_frame_s_ = 0;
  double frame_interval_s_ = 0;  // the frames' spacing, smoothed
  bool started_ = false;
};

struct FrameDetectorOptions {
  DetectorKind kind = DetectorKind::kMotion;
  // The motion model: "ours" or "mog2", the shadow tests as detect::ParseShadowTest reads them.
  std::string model = "ours";
  std::string shadow = "both";
  detect::VibeOptions vibe;
  detect::Mog2Options mog2;
  // The CNN, for kCnn and kHybrid (required there, ignored by kMotion).
  std::shared_ptr<const detect::CnnModel> cnn_model;
  detect::CnnOptions cnn;
  HybridOptions hybrid;

  bool IsValid(std::string* error) const;
};

struct FrameDetections {
  // What the tracker takes for this frame.
  track::TrackerInput input;
  // What the frame's overlays and `campos detect` show: the CNN's boxes when it ran, else the
  // motion model's.
  std::vector<detect::Detection> shown;
  bool cnn_ran = false;
};

struct FrameDetectorStats {
  long frames = 0;
  long cnn_runs = 0;
  long motion_runs = 0;
};

class FrameDetector {
 public:
  // InvalidArgument for bad options (kCnn or kHybrid without a model among them).
  static Result<std::unique_ptr<FrameDetector>> Create(const FrameDetectorOptions& options);

  // One frame (BGR or grey, the same size every time) captured at `time_s` (seconds).
  Result<FrameDetections> Process(const cv::Mat& frame, double time_s);

  DetectorKind kind() const { return options_.kind; }
  // The motion model's detector; null for kCnn, and for kHybrid without motion_between.
  const detect::Detector* motion() const { return motion_.get(); }
  const FrameDetectorStats& stats() const { return stats_; }

 private:
  explicit FrameDetector(const FrameDetectorOptions& options)
      : options_(options), schedule_(options.hybrid.cnn_hz) {}

  FrameDetectorOptions options_;
  std::unique_ptr<detect::Detector> motion_;
  CnnSchedule schedule_;
  FrameDetectorStats stats_;
};

}  // namespace campos::engine::pipeline
