// One camera's processing, frame by frame: detection -> image tracking -> positioning on the
// ground. Its output for fusion is a list of WorldObservation, the plain timestamped message
// that could cross a process (engine/fuse/observation.hpp). A camera without a calibration still
// detects and tracks in pixels; it says why it cannot position.
//
// The observation of a tracked box is what `campos fuse` measured (docs/benchmarks.md, fusion):
// the box's bottom centre as the foot and its top centre as the head, positioned as an upright
// target of assumed height (GroundPositioner::LocateUpright), the pixel noise a floor or a share
// of the box. A box cut by the image's bottom edge has no foot in view and gives none.
//
// The detector is one of the kinds of frame_detector.hpp (motion, cnn, hybrid). The motion kind
// tracks as it always has (boxes only, Tracker::Update of rectangles); the CNN kinds give the
// tracker their scored, classified boxes and, for the hybrid, the motion model's as
// continuation (track::TrackerInput). Once calibrated, the tracker knows how tall a person
// standing at each foot pixel is (Tracker::SetExpectedHeight).
//
// Owns its detector, tracker and positioner. Not thread-safe: one pipeline per camera, fed in
// frame order (frames may be skipped: the tracker sees a larger step).
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "engine/calib/calibration.hpp"
#include "engine/detect/detector.hpp"
#include "engine/fuse/observation.hpp"
#include "engine/pipeline/frame_detector.hpp"
#include "engine/position/ground_positioner.hpp"
#include "engine/status.hpp"
#include "engine/track/tracker.hpp"

namespace campos::engine::pipeline {

struct ObservationOptions {
  double foot_sigma_px = 1.0;     // floor of the pixel noise of a box edge, pixels
  double foot_sigma_rel = 0.0;    // the noise as a share of the box's side (0: the floor alone)
  double upright_height_m = 1.7;  // assumed target height; 0: the foot point alone
  double height_sigma_m = 0.1;
  float edge_px = 2;  // a box whose bottom is this close to the image's bottom edge is cut

  bool IsValid(std::string* error) const;
};

struct PipelineOptions {
  DetectorKind detector = DetectorKind::kMotion;
  std::string model = "ours";   // background model: "ours" or "mog2"
  std::string shadow = "both";  // shadow tests, as ParseShadowTest reads them
  detect::VibeOptions vibe;
  detect::Mog2Options mog2;
  std::shared_ptr<const detect::CnnModel> cnn_model;  // for the cnn and hybrid detectors
  detect::CnnOptions cnn;
  HybridOptions hybrid;
  // The working size and the detector's rate (FrameDetectorOptions says how).
  int analysis_long_side = FrameDetectorOptions::kDefaultAnalysisLongSide;
  double detect_hz = 0;
  // The CNN kinds' tracker also compares the boxes' colours (track::TrackerOptions'
  // appearance), which needs the frame; the motion kind tracks boxes only, as `campos fuse`
  // measured it.
  bool cnn_appearance = true;
  track::TrackerOptions tracker;  // min_hits 1 by default here: fusion confirms on the ground
  position::PositionOptions position;
  ObservationOptions observation;

  PipelineOptions() { tracker.min_hits = 1; }
  bool IsValid(std::string* error) const;
  // The detection stage's part of these options.
  FrameDetectorOptions DetectorOptions() const;
};

struct PipelineOutput {
  std::vector<detect::Detection> detections;  // the frame's boxes (FrameDetections::shown)
  bool cnn_ran = false;
  bool analysed = true;  // false: the detection rate passed this frame over (nothing else set)
  std::vector<track::TrackOutput> tracks;            // confirmed image tracks this frame updated
  std::vector<fuse::WorldObservation> observations;  // empty without a calibration
  int refused = 0;  // tracked boxes whose foot is above the horizon or too far
  int clipped = 0;  // tracked boxes cut by the image's bottom edge
};

// The observation of box `box_px` of local track `track_id` seen at `time_s` by camera
// `camera_id`.
// Nothing when the box is cut by the bottom edge (`*clipped` set) or its foot cannot be put on
// the ground (`*refused` set).
std::optional<fuse::WorldObservation> ObserveBox(const position::GroundPositioner& positioner,
                                                 const ObservationOptions& options,
                                                 const cv::Rect2f& box_px, long track_id,
                                                 std::int64_t camera_id, double time_s,
                                                 bool* clipped, bool* refused);

class CameraPipeline {
 public:
  // `calibration` may be absent; a present but invalid one is not an error here: the pipeline
  // runs without positioning and positioning_error() says why. InvalidArgument for bad options.
  static Result<std::unique_ptr<CameraPipeline>> Create(
      std::int64_t camera_id, const PipelineOptions& options,
      const std::optional<calib::Calibration>& calibration);

  // One frame (BGR or grey, the same size every time) captured at `time_s` (seconds, the site's
  // clock). A frame whose size differs from the calibration's image size disables positioning
  // (positioning_error says so) rather than placing targets wrongly.
  Result<PipelineOutput> Process(const cv::Mat& frame, double time_s);

  bool positioning() const { return positioner_.has_value(); }
  const std::string& positioning_error() const { return positioning_error_; }
  std::int64_t camera_id() const { return camera_id_; }
  DetectorKind detector_kind() const { return detector_->kind(); }
  const FrameDetectorStats& detector_stats() const { return detector_->stats(); }
  const track::TrackerStats& tracker_stats() const { return tracker_->stats(); }

 private:
  CameraPipeline() = default;
  // Tells the tracker the height of a person at each foot pixel, from the calibration.
  void SetExpectedHeights();

  std::int64_t camera_id_ = 0;
  PipelineOptions options_;
  std::unique_ptr<FrameDetector> detector_;
  std::unique_ptr<track::Tracker> tracker_;
  std::optional<position::GroundPositioner> positioner_;
  std::string positioning_error_;
  bool size_checked_ = false;
};

}  // namespace campos::engine::pipeline
