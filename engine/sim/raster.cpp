#include "engine/sim/raster.hpp"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

namespace campos::engine::sim::raster {
namespace {

// Fixed-point vertices (4 fractional bits) for cv::fillConvexPoly, relative to `origin`, clamped
// far outside any image so that the integers cannot overflow.
std::vector<cv::Point> Fixed(const std::vector<Eigen::Vector2d>& points, cv::Point origin) {
  std::vector<cv::Point> out;
  out.reserve(points.size());
  for (const Eigen::Vector2d& p : points) {
    const double x = std::clamp((p.x() - origin.x) * 16, -1e8, 1e8);
    const double y = std::clamp((p.y() - origin.y) * 16, -1e8, 1e8);
    out.emplace_back(static_cast<int>(std::lround(x)), static_cast<int>(std::lround(y)));
  }
  return out;
}

}  // namespace

// Sutherland-Hodgman: the part of a planar polygon (camera frame) with Z_c >= near.
std::vector<Eigen::Vector3d> ClipNear(const std::vector<Eigen::Vector3d>& polygon, double near) {
  std::vector<Eigen::Vector3d> out;
  const std::size_t n = polygon.size();
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d& a = polygon[i];
    const Eigen::Vector3d& b = polygon[(i + 1) % n];
    const bool a_in = a.z() >= near;
    const bool b_in = b.z() >= near;
    if (a_in) out.push_back(a);
    if (a_in != b_in) out.push_back(a + (b - a) * ((near - a.z()) / (b.z() - a.z())));
  }
  return out;
}

void FillConvex(cv::Mat& image, const std::vector<Eigen::Vector2d>& points, cv::Point origin,
                const cv::Scalar& colour) {
  if (points.size() < 3) return;
  cv::fillConvexPoly(image, Fixed(points, origin), colour, cv::LINE_8, 4);
}

std::vector<Eigen::Vector2d> Hull(const std::vector<Eigen::Vector2d>& points) {
  std::vector<cv::Point2f> in;
  in.reserve(points.size());
  for (const Eigen::Vector2d& p : points) {
    in.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()));
  }
  std::vector<cv::Point2f> hull;
  if (in.size() >= 3) cv::convexHull(in, hull);
  std::vector<Eigen::Vector2d> out;
  for (const cv::Point2f& p : hull) out.emplace_back(p.x, p.y);
  return out;
}

cv::Rect Bounds(const std::vector<Eigen::Vector2d>& points, int margin) {
  double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
  for (const Eigen::Vector2d& p : points) {
    x0 = std::min(x0, p.x());
    y0 = std::min(y0, p.y());
    x1 = std::max(x1, p.x());
    y1 = std::max(y1, p.y());
  }
  if (points.empty()) return {};
  x0 = std::clamp(x0, -1e7, 1e7);
  y0 = std::clamp(y0, -1e7, 1e7);
  x1 = std::clamp(x1, -1e7, 1e7);
  y1 = std::clamp(y1, -1e7, 1e7);
  const int l = static_cast<int>(std::floor(x0)) - margin;
  const int t = static_cast<int>(std::floor(y0)) - margin;
  const int r = static_cast<int>(std::ceil(x1)) + margin;
  const int b = static_cast<int>(std::ceil(y1)) + margin;
  return {l, t, r - l + 1, b - t + 1};
}

cv::Scalar Shade(const cv::Scalar& colour, double brightness) {
  return {colour[0] * brightness, colour[1] * brightness, colour[2] * brightness};
}

}  // namespace campos::engine::sim::raster
