// Positioning on the ground (the paper's section 4.2, equations 6 and 7): a target's foot pixel
// becomes a point on the ground plane Z = ground_z_m of the world frame, in metres, with the
// covariance that pixel noise gives it; its head pixel gives its height and its box's width in
// pixels its width in metres.
//
// The paper fixes the depth Zc by the flat-ground constraint and maps camera coordinates to the
// world with R and T; we do the same as a ray-plane intersection through the full camera model
// (its lens distortion included), and add what the paper leaves out: the uncertainty, from the
// Jacobian of the back-projection, Sigma = J (sigma_px^2 I) J^T, and the rejection of pixels whose
// ray never meets the ground in front of the camera (on or above the horizon), with the reason.
//
// Immutable after construction; thread-safe.
#pragma once

#include <string>

#include <Eigen/Core>

#include "engine/calib/calibration.hpp"
#include "engine/status.hpp"

namespace campos::engine::position {

struct PositionOptions {
  double pixel_sigma_px = 1.0;  // standard deviation of the foot pixel (each axis), pixels
  double max_range_m = 1000;    // a ground point farther than this from the camera is refused:
                                // near the horizon one pixel spans tens of metres

  bool IsValid(std::string* error) const;
};

struct GroundPoint {
  Eigen::Vector2d xy_m;           // world X, Y on the ground plane
  Eigen::Matrix2d covariance_m2;  // of xy_m, from pixel noise
  double range_m = 0;             // distance from the camera centre
};

struct TargetMeasure {
  GroundPoint ground;
  double height_m = 0;  // head above foot; NaN when no head pixel was given or it gave none
  double width_m = 0;   // the box's width at the foot's depth; NaN when no width was given
};

class GroundPositioner {
 public:
  // Fails when the calibration is not valid.
  static Result<GroundPositioner> Create(const calib::Calibration& calibration,
                                         const PositionOptions& options);

  // Foot pixel to ground point; fails (OutOfRange, saying why) on or above the horizon, behind
  // the camera or beyond max_range_m.
  Result<GroundPoint> Locate(const Eigen::Vector2d& foot_px) const;

  // Locate, plus the height from the head pixel (when finite) and the width from the box's
  // width in pixels (when positive).
  Result<TargetMeasure> Measure(const Eigen::Vector2d& foot_px, const Eigen::Vector2d& head_px,
                                double width_px) const;

  // The ground point from both ends of an upright target: the foot pixel on the ground, and the
  // head pixel on the plane `assumed_height_m` above it (a person's height is known to about
  // height_sigma_m), each with its covariance (the head's includes the height's uncertainty,
  // through d(X, Y)/d(plane height)), combined by their information. A box's bottom edge and its
  // top err independently, so the two together are steadier than the foot alone, most of all far
  // away. Falls back to the foot alone when the head's ray misses that plane.
  // pixel_sigma_px > 0 overrides the options' pixel noise for this target (a detector's box edges
  // err in proportion to the box).
  Result<GroundPoint> LocateUpright(const Eigen::Vector2d& foot_px, const Eigen::Vector2d& head_px,
                                    double assumed_height_m, double height_sigma_m,
                                    double pixel_sigma_px = 0) const;
  // The same with the pixel noise per image axis (u, v), both positive: a box's centre column
  // errs with its side edges, its bottom and top rows with its height, which differ.
  Result<GroundPoint> LocateUpright(const Eigen::Vector2d& foot_px, const Eigen::Vector2d& head_px,
                                    double assumed_height_m, double height_sigma_m,
                                    const Eigen::Vector2d& pixel_sigma_uv) const;

  const calib::Calibration& calibration() const { return calibration_; }

 private:
  GroundPositioner(const calib::Calibration& calibration, const PositionOptions& options)
      : calibration_(calibration), options_(options) {}

  calib::Calibration calibration_;
  PositionOptions options_;
};

}  // namespace campos::engine::position
