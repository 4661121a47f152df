#pragma once

// Rasterising helpers shared by the renderer's set-up (renderer_setup.cpp) and its frames
// (renderer.cpp): clipping, convex fills in fixed point, hulls and bounds. Internal to
// engine/sim. Pure functions, safe on any thread.

#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

namespace campos::engine::sim::raster {

inline constexpr double kNearM = 0.05;  // camera Z_c below which nothing is drawn
inline constexpr int kNoisePad = 32;  // the noise pool is this much larger than the image each way
inline constexpr int kTile = 64;      // side of the texture tiles, pixels

// Sutherland-Hodgman: the part of a planar polygon (camera frame) with Z_c >= near.
std::vector<Eigen::Vector3d> ClipNear(const std::vector<Eigen::Vector3d>& polygon, double near);

// Fills the convex polygon `points` (pixels, relative to `origin`) with sub-pixel precision;
// nothing for fewer than 3 points.
void FillConvex(cv::Mat& image, const std::vector<Eigen::Vector2d>& points, cv::Point origin,
                const cv::Scalar& colour);

// The convex hull of `points`; empty for fewer than 3.
std::vector<Eigen::Vector2d> Hull(const std::vector<Eigen::Vector2d>& points);

// The pixel rectangle holding `points`, grown by `margin`; empty for no points.
cv::Rect Bounds(const std::vector<Eigen::Vector2d>& points, int margin);

cv::Scalar Shade(const cv::Scalar& colour, double brightness);

}  // namespace campos::engine::sim::raster
