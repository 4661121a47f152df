#include "engine/pipeline/camera_pipeline.hpp"

#include <algorithm>
#include <cmath>

namespace campos::engine::pipeline {

bool ObservationOptions::IsValid(std::string* error) const {
  if (!(foot_sigma_px > 0 && foot_sigma_px < 1000)) {
    *error = "foot_sigma_px must be in (0, 1000) pixels";
    return false;
  }
  if (!(foot_sigma_rel >= 0 && foot_sigma_rel < 1)) {
    *error = "foot_sigma_rel must be in [0, 1)";
    return false;
  }
  if (!(upright_height_m >= 0 && upright_height_m < 10)) {
    *error = "upright_height_m must be in [0, 10) metres";
    return false;
  }
  if (!(height_sigma_m > 0 && height_sigma_m < 10)) {
    *error = "height_sigma_m must be in (0, 10) metres";
    return false;
  }
  if (!(edge_px >= 0 && edge_px < 100)) {
    *error = "edge_px must be in [0, 100) pixels";
    return false;
  }
  return true;
}

bool PipelineOptions::IsValid(std::string* error) const {
  if (!tracker.IsValid(error) || !position.IsValid(error) || !observation.IsValid(error)) {
    return false;
  }
  if (auto s = detect::ParseShadowTest(shadow); !s.ok()) {
    *error = s.status().message();
    return false;
  }
  return DetectorOptions().IsValid(error);
}

std::optional<fuse::WorldObservation> ObserveBox(const position::GroundPositioner& positioner,
                                                 const ObservationOptions& options,
                                                 const cv::Rect2f& b, long track_id,
                                                 std::int64_t camera_id, double time_s,
                                                 bool* clipped, bool* refused) {
  *clipped = false;
  *refused = false;
  const cv::Size size = positioner.calibration().camera.image_size;
  if (b.y + b.height >= static_cast<float>(size.height) - options.edge_px) {
    *clipped = true;
    return std::nullopt;
  }
  const Eigen::Vector2d foot(b.x + b.width / 2.0, b.y + b.height);
  const Eigen::Vector2d head(b.x + b.width / 2.0, b.y);
  auto m = positioner.Measure(foot, head, b.width);
  if (!m.ok()) {
    *refused = true;
    return std::nullopt;
  }
  fuse::WorldObservation o;
  o.time_s = time_s;
  o.camera_id = camera_id;
  o.local_track_id = track_id;
  // The pixel noise per axis: the centre column errs with the side edges (their mean: 1/sqrt(2)
  // of one edge's), the bottom and top rows with the height. The foot-only point takes the
  // row's, the larger, on both axes (Measure's covariance is for 1 px).
  const Eigen::Vector2d sigma(
      std::max(options.foot_sigma_px, options.foot_sigma_rel * b.width / std::sqrt(2.0)),
      std::max(options.foot_sigma_px, options.foot_sigma_rel * b.height));
  o.xy_m = m->ground.xy_m;
  o.covariance_m2 = m->ground.covariance_m2 * sigma.y() * sigma.y();
  if (options.upright_height_m > 0) {
    auto u = positioner.LocateUpright(foot, head, options.upright_height_m, options.height_sigma_m,
                                      sigma);
    if (u.ok()) {
      o.xy_m = u->xy_m;
      o.covariance_m2 = u->covariance_m2;
    }
  }
  o.height_m = m->height_m;
  o.width_m = m->width_m;
  return o;
}

FrameDetectorOptions PipelineOptions::DetectorOptions() const {
  FrameDetectorOptions o;
  o.kind = detector;
  o.model = model;
  o.shadow = shadow;
  o.vibe = vibe;
  o.mog2 = mog2;
  o.cnn_model = cnn_model;
  o.cnn = cnn;
  o.hybrid = hybrid;
  o.analysis_long_side = analysis_long_side;
  o.detect_hz = detect_hz;
  return o;
}

void CameraPipeline::SetExpectedHeights() {
  // A person of the observation's assumed height standing at the foot pixel: the rows between
  // the foot and the head's projection. Nothing where the foot is not on the visible ground.
  const double height_m =
      options_.observation.upright_height_m > 0 ? options_.observation.upright_height_m : 1.7;
  const calib::Calibration calibration = positioner_->calibration();
  tracker_->SetExpectedHeight([calibration, height_m](const cv::Point2f& foot_px) -> float {
    const double z = calibration.ground_z_m;
    auto ground = calibration.camera.BackProjectToPlane(Eigen::Vector2d(foot_px.x, foot_px.y), z);
    if (!ground.ok()) return 0;
    auto head = calibration.camera.Project(Eigen::Vector3d(ground->x(), ground->y(), z + height_m));
    if (!head.ok()) return 0;
    const double rows = foot_px.y - head->y();
    return rows > 0 ? static_cast<float>(rows) : 0.0f;
  });
}

Result<std::unique_ptr<CameraPipeline>> CameraPipeline::Create(
    std::int64_t camera_id, const PipelineOptions& options,
    const std::optional<calib::Calibration>& calibration) {
  std::string error;
  if (!options.IsValid(&error)) return InvalidArgument(error);
  auto detector = FrameDetector::Create(options.DetectorOptions());
  if (!detector.ok()) return detector.status();
  std::unique_ptr<CameraPipeline> p(new CameraPipeline());
  p->camera_id_ = camera_id;
  p->options_ = options;
  p->detector_ = std::move(*detector);
  p->tracker_ = std::make_unique<track::Tracker>(options.tracker);
  if (!calibration) {
    p->positioning_error_ = "no calibration: targets are tracked in pixels only";
  } else {
    position::PositionOptions position = options.position;
    position.pixel_sigma_px = 1;  // scaled per observation (ObserveBox)
    auto positioner = position::GroundPositioner::Create(*calibration, position);
    if (positioner.ok()) {
      p->positioner_ = std::move(*positioner);
      p->SetExpectedHeights();
    } else {
      p->positioning_error_ = "calibration not usable: " + positioner.status().message();
    }
  }
  return p;
}

Result<PipelineOutput> CameraPipeline::Process(const cv::Mat& frame, double time_s) {
  if (frame.empty()) return InvalidArgument("empty frame");
  if (positioner_ && !size_checked_) {
    size_checked_ = true;
    const cv::Size expected = positioner_->calibration().camera.image_size;
    if (frame.size() != expected) {
      positioning_error_ = "the calibration is for " + std::to_string(expected.width) + "x" +
                           std::to_string(expected.height) + " images, the stream gives " +
                           std::to_string(frame.cols) + "x" + std::to_string(frame.rows);
      positioner_.reset();
    }
  }
  PipelineOutput out;
  auto found = detector_->Process(frame, time_s);
  if (!found.ok()) return found.status();
  out.cnn_ran = found->cnn_ran;
  // A frame the detection rate passes over: the tracks wait for the next analysed one (their
  // filters count analysed frames), and fusion carries the targets on the ground meanwhile.
  out.analysed = found->analysed;
  if (!found->analysed) return out;
  std::vector<cv::Rect2f> boxes;
  if (options_.detector == DetectorKind::kMotion) {
    out.detections = std::move(found->shown);
    boxes.reserve(out.detections.size());
    for (const auto& d : out.detections) boxes.push_back(d.box_px);
    // Boxes only, as `campos fuse` measured it: appearance and flow cost time for little on the
    // ground, where fusion's filter carries identities.
    out.tracks = tracker_->Update(boxes);
  } else {
    out.tracks = tracker_->Update(found->input, options_.cnn_appearance ? frame : cv::Mat());
    out.detections = std::move(found->shown);
  }
  if (!positioner_) return out;
  // A box found at the working size is as coarse as its pixels: the foot's floor of noise is
  // that many of the stream's.
  ObservationOptions observation = options_.observation;
  observation.foot_sigma_px *= detector_->scale().factor;
  for (const auto& t : out.tracks) {
    // The measured box, not the image filter's estimate: the filtering is fusion's, where all
    // cameras' evidence meets. Tracks not updated by a box (the CNN's, or the motion model's
    // between its runs) give no observation.
    const cv::Rect2f* box = nullptr;
    if (options_.detector == DetectorKind::kMotion) {
      if (t.detection >= 0) box = &boxes[static_cast<std::size_t>(t.detection)];
    } else if (t.detection >= 0) {
      box = &found->input.detections[static_cast<std::size_t>(t.detection)].box_px;
    } else if (t.continuation >= 0) {
      box = &found->input.continuation[static_cast<std::size_t>(t.continuation)].box_px;
    }
    if (box == nullptr) continue;
    bool clipped = false;
    bool refused = false;
    auto o =
        ObserveBox(*positioner_, observation, *box, t.id, camera_id_, time_s, &clipped, &refused);
    out.clipped += clipped;
    out.refused += refused;
    if (!o) continue;
    o->cls = t.cls;
    out.observations.push_back(std::move(*o));
  }
  return out;
}

}  // namespace campos::engine::pipeline
