// The quality report of a calibration: how well it explains the points it was solved from (or
// checked against), known lengths measured through it (the paper's check with its equation 4),
// and how far a ground position moves for one pixel of error, across the image.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "engine/calib/calibration.hpp"

namespace campos::engine::calib {

struct PointQuality {
  std::string name;
  Eigen::Vector2d pixel;
  Eigen::Vector3d world;
  Eigen::Vector2d projected_px;  // the world point through the calibration; NaN if it cannot be
  double reprojection_px = 0;    // |projected - pixel|; NaN if the point is behind the camera
  // |back-projection of the pixel onto the point's height - the point| in X, Y (metres); NaN if
  // the pixel's ray does not meet that plane in front of the camera.
  double ground_error_m = 0;
  bool inlier = true;  // false: RANSAC rejected it (it is still reported)
};

struct SegmentQuality {
  std::string name;
  double length_m = 0;    // known
  double measured_m = 0;  // through the calibration; NaN if an end is above the horizon
  double error_m = 0;     // measured - known
};

// Expected ground position error (metres, RMS over both axes) for 1 px of isotropic pixel noise,
// sampled at the centres of a grid of square cells over the image; row-major, NaN where the
// pixel lies on or above the horizon. sqrt(trace(J J^T)), J = d(X, Y)/d(u, v). At most 16 rows
// per column: an image more than 16 times taller than wide gets cells taller than cell_px.
struct ErrorGrid {
  int columns = 0;
  int rows = 0;
  double cell_px = 0;
  std::vector<double> metres;
};

struct QualityReport {
  std::vector<PointQuality> points;
  double rms_px = 0;        // over inliers with a finite error; 0 when there are none
  double max_px = 0;        // over inliers
  double rms_ground_m = 0;  // over inliers with a finite ground error
  std::vector<SegmentQuality> segments;
  ErrorGrid grid;
};

// `inliers`, when given, has one entry per correspondence. The grid has `grid_columns` columns.
QualityReport Assess(const Calibration& calibration, const std::vector<Correspondence>& points,
                     const std::vector<KnownSegment>& segments,
                     const std::vector<bool>* inliers = nullptr, int grid_columns = 16);

// The length of a known segment measured through a calibration (metres); fails when an end's ray
// misses the ground. Vertical segments: the height above a's ground point of the vertical line's
// point nearest b's ray.
Result<double> MeasureSegment(const Calibration& calibration, const KnownSegment& segment);

}  // namespace campos::engine::calib
