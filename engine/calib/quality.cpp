#include "engine/calib/quality.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace campos::engine::calib {
namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// The error grid's rows at most, per column: square cells down to images 16 times taller than
// wide. Image sizes come from requests (the API takes 1 x 100000): without a bound such an image
// asked for 1.6 million rows of 16 cells, minutes of work and gigabytes of report.
constexpr long kMaxGridRowsPerColumn = 16;
}  // namespace

Result<double> MeasureSegment(const Calibration& calibration, const KnownSegment& segment) {
  const CameraModel& cam = calibration.camera;
  auto a = cam.BackProjectToPlane(segment.a_px, calibration.ground_z_m);
  if (!a.ok()) return a.status();
  if (segment.vertical) return cam.HeightAbove(a.value(), segment.b_px);
  auto b = cam.BackProjectToPlane(segment.b_px, calibration.ground_z_m);
  if (!b.ok()) return b.status();
  return (a.value() - b.value()).norm();
}

QualityReport Assess(const Calibration& calibration, const std::vector<Correspondence>& points,
                     const std::vector<KnownSegment>& segments, const std::vector<bool>* inliers,
                     int grid_columns) {
  const CameraModel& cam = calibration.camera;
  QualityReport report;
  double sum2 = 0;
  int n = 0;
  double ground2 = 0;
  int ground_n = 0;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Correspondence& c = points[i];
    PointQuality q;
    q.name = c.name;
    q.pixel = c.pixel;
    q.world = c.world;
    q.inlier = inliers == nullptr || (*inliers)[i];
    auto projected = cam.Project(c.world);
    q.projected_px = projected.ok() ? projected.value() : Eigen::Vector2d(kNaN, kNaN);
    q.reprojection_px = projected.ok() ? (projected.value() - c.pixel).norm() : kNaN;
    auto back = cam.BackProjectToPlane(c.pixel, c.world.z());
    q.ground_error_m = back.ok() ? (back->head<2>() - c.world.head<2>()).norm() : kNaN;
    if (q.inlier && std::isfinite(q.reprojection_px)) {
      sum2 += q.reprojection_px * q.reprojection_px;
      report.max_px = std::max(report.max_px, q.reprojection_px);
      ++n;
    }
    if (q.inlier && std::isfinite(q.ground_error_m)) {
      ground2 += q.ground_error_m * q.ground_error_m;
      ++ground_n;
    }
    report.points.push_back(q);
  }
  report.rms_px = n > 0 ? std::sqrt(sum2 / n) : 0;
  report.rms_ground_m = ground_n > 0 ? std::sqrt(ground2 / ground_n) : 0;

  for (const KnownSegment& s : segments) {
    auto measured = MeasureSegment(calibration, s);
    SegmentQuality q{s.name, s.length_m, measured.ok() ? measured.value() : kNaN, kNaN};
    q.error_m = q.measured_m - q.length_m;
    report.segments.push_back(q);
  }

  ErrorGrid& grid = report.grid;
  grid.columns = std::max(1, grid_columns);
  grid.cell_px = static_cast<double>(cam.image_size.width) / grid.columns;
  grid.rows = static_cast<int>(std::clamp(std::lround(cam.image_size.height / grid.cell_px), 1L,
                                          kMaxGridRowsPerColumn * grid.columns));
  const double cell_h = static_cast<double>(cam.image_size.height) / grid.rows;
  grid.metres.reserve(static_cast<std::size_t>(grid.columns) * grid.rows);
  for (int r = 0; r < grid.rows; ++r) {
    for (int col = 0; col < grid.columns; ++col) {
      Eigen::Vector2d px((col + 0.5) * grid.cell_px - 0.5, (r + 0.5) * cell_h - 0.5);
      auto j = cam.PlaneJacobian(px, calibration.ground_z_m);
      grid.metres.push_back(j.ok() ? std::sqrt((j.value() * j->transpose()).trace()) : kNaN);
    }
  }
  return report;
}

}  // namespace campos::engine::calib
