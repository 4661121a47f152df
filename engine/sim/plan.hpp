// A floor plan of a simulated scene, as an operator's site plan would be: the ground seen from
// above (the same texture the cameras see, north up), the site's edge, the static boxes (walls,
// posts) in dark grey and the trees' crowns in green. The map draws it under the targets.
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "engine/sim/scene.hpp"

namespace campos::engine::sim {

struct PlanImage {
  cv::Mat bgr;                                           // 8 bits a channel
  double metres_per_px = 0.05;                           // square pixels
  Eigen::Vector2d top_left_m = Eigen::Vector2d::Zero();  // world X, Y of the image's top-left
                                                         // corner; x right = +X, y down = -Y
};

// The scene must be valid; `px_per_m` in [1, 100]. The image covers the site and its margin
// (Ground::margin_m), at most 4096 px a side (coarser when the site is larger).
PlanImage RenderPlan(const Scene& scene, double px_per_m = 20);

}  // namespace campos::engine::sim
