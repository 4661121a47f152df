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
//           The CNN's last boxes, carried to each frame by sparse optical flow (CarryByFlow),
//           are continuation too: between runs they keep the CNN's shapes, which the motion
//           model's blobs do not.
// Every kind analyses the frames scaled down to a working size (FrameDetectorOptions::
// analysis_long_side, AnalysisScale) and hands back its boxes in the stream's own pixels, so
// that tracking, positioning (the calibration is the stream's) and the overlays never see the
// working size. The motion and cnn kinds can analyse fewer frames than the stream has
// (detect_hz); the frames between are decoded and passed over (FrameDetections::analysed).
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
  // The CNN's boxes of its last run carried by optical flow (CarryByFlow) to every frame until
  // the next, as continuation, on the CNN's own frames too (where they keep a person it missed
  // this once); only the boxes scoring at least flow_min_score. On PETS S2L1 1-450 (min-hits 2)
  // they lifted the hybrid from MOTA 0.744 / IDF1 0.802 to 0.789 / 0.862 with the motion
  // model, and to 0.768 / 0.850 without it (the cheapest: no background model at all).
  bool flow_between = true;
  float flow_min_score = 0.5f;
  int flow_points = 20;  // corners sought in each box's body
  int flow_min_points = 4;
  float flow_max_error_px = 1.0f;

  bool IsValid(std::string* error) const;
};

struct FlowCarryStats {
  long carried = 0;  // boxes moved to the frame
  long dropped = 0;  // boxes whose points did not agree (or had none)
};

// The boxes of `previous` (grey, CV_8UC1) moved to `current` (grey, the same size): each by the
// median sparse Lucas-Kanade flow of up to options.flow_points corners inside its body (the
// middle half of its width, the upper 60 % of its height: the trunk and head, where neither the
// legs' swing nor the background the box takes in pulls the median), a point kept only when the
// flow back from `current` lands within flow_max_error_px of where it started. A box with fewer
// than flow_min_points kept is dropped (its track coasts on its filter). Boxes keep their size,
// score and class; order is kept among those carried. Deterministic.
std::vector<detect::Detection> CarryByFlow(const cv::Mat& previous, const cv::Mat& current,
                                           const std::vector<detect::Detection>& boxes,
                                           const HybridOptions& options,
                                           FlowCarryStats* stats = nullptr);

// The working size of a stream's frames: the stream's size divided by the smallest whole factor
// that brings its longer side to at most `long_side` pixels (0: the stream's size). A whole
// factor keeps the working pixels whole blocks of the stream's (so that OpenCV's area
// resampling takes its fast path and the mapping back is exact): 768x576 stays as it is at 800,
// 1280x720 and 1920x1080 become 640x360, 3840x2160 768x432.
struct AnalysisScale {
  cv::Size working;
  int factor = 1;         // stream pixels a working pixel spans, on each axis
  double sx = 1, sy = 1;  // stream / working, per axis (the factor, but for a ragged edge)
};
AnalysisScale ChooseAnalysisScale(cv::Size stream, int long_side);

// A detection found at the working size, in the stream's pixels: every coordinate (pixel
// edges, as boxes are) times the scale, the mask's area times both.
detect::Detection ToStreamPixels(const detect::Detection& d, const AnalysisScale& scale);

// When a detector at a given rate runs (the hybrid's CNN at cnn_hz, the motion or cnn kind at
// detect_hz): on the first frame, then on the first frame at or after one period (1 / hz) since
// its last run, within half a frame interval (so that 10 fps at 2.5 Hz is exactly every 4th
// frame, whatever the timestamps' rounding). A timestamp that goes back (a source that
// restarted) runs it at once and starts over. A rate of 0 runs on every frame.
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
  // The working size's longest side, in pixels (ChooseAnalysisScale); 0 analyses the frames as
  // they come. Settings in pixels (the motion model's smallest blob, the CNN's input) are the
  // working size's.
  int analysis_long_side = kDefaultAnalysisLongSide;
  // How often the detector runs, a second of the stream's time (0: the kind's default). The
  // motion and cnn kinds analyse the frames of that schedule and pass over the rest (default:
  // every frame); the hybrid runs its motion model on every frame and its CNN at this rate
  // (default: hybrid.cnn_hz).
  double detect_hz = 0;

  static constexpr int kDefaultAnalysisLongSide = 800;
  bool IsValid(std::string* error) const;
};

struct FrameDetections {
  // What the tracker takes for this frame.
  track::TrackerInput input;
  // What the frame's overlays and `campos detect` show: the CNN's boxes when it ran, else the
  // motion model's.
  std::vector<detect::Detection> shown;
  bool cnn_ran = false;
  // False for a frame the detection rate passes over: nothing was looked for, and the tracker
  // should not count it as a frame where its targets went unseen.
  bool analysed = true;
};

struct FrameDetectorStats {
  long frames = 0;
  long analysed = 0;  // frames the detection rate did not pass over
  long cnn_runs = 0;
  long motion_runs = 0;
  FlowCarryStats flow;  // the hybrid's flow_between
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
  // The working size, known from the first frame on.
  const AnalysisScale& scale() const { return scale_; }

 private:
  explicit FrameDetector(const FrameDetectorOptions& options)
      : options_(options),
        schedule_(options.detect_hz > 0 ? options.detect_hz : options.hybrid.cnn_hz),
        rate_(options.kind == DetectorKind::kHybrid ? 0 : options.detect_hz) {}
  // The frame at the working size (the frame itself when the factor is 1).
  const cv::Mat& Working(const cv::Mat& frame);
  // The kind's detection on the working frame, its boxes in working pixels.
  Status Detect(const cv::Mat& frame, double time_s, FrameDetections* out);

  FrameDetectorOptions options_;
  std::unique_ptr<detect::Detector> motion_;
  // flow_between: the last frame's grey and the CNN's boxes carried up to it.
  cv::Mat grey_, previous_grey_;
  std::vector<detect::Detection> carried_;
  CnnSchedule schedule_;
  CnnSchedule rate_;  // detect_hz
  cv::Size stream_size_;
  AnalysisScale scale_;
  cv::Mat working_;
  FrameDetectorStats stats_;
};

}  // namespace campos::engine::pipeline
