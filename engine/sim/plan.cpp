#include "engine/sim/plan.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "engine/sim/ground.hpp"
#include "engine/sim/shapes.hpp"

namespace campos::engine::sim {

PlanImage RenderPlan(const Scene& scene, double px_per_m) {
  const GroundTexture ground = MakeGroundTexture(scene);
  const double tpm = ground.texels_per_m;
  const double width_m = ground.image.cols / tpm;
  const double height_m = ground.image.rows / tpm;
  px_per_m = std::clamp(px_per_m, 1.0, 100.0);
  px_per_m = std::min(px_per_m, 4096 / std::max(width_m, height_m));

  PlanImage plan;
  // Texture rows grow with world Y; a plan's rows grow southwards.
  cv::Mat flipped;
  cv::flip(ground.image, flipped, 0);
  const cv::Size size(std::max(1, static_cast<int>(std::lround(width_m * px_per_m))),
                      std::max(1, static_cast<int>(std::lround(height_m * px_per_m))));
  cv::resize(flipped, plan.bgr, size, 0, 0, cv::INTER_AREA);
  plan.metres_per_px = width_m / size.width;
  // Texel (0, 0)'s centre is at origin_m; its outer corner half a texel further.
  plan.top_left_m = {ground.origin_m.x() - 0.5 / tpm, ground.origin_m.y() + height_m - 0.5 / tpm};

  auto px = [&](const Eigen::Vector2d& w) {
    return cv::Point2d((w.x() - plan.top_left_m.x()) / plan.metres_per_px,
                       (plan.top_left_m.y() - w.y()) / plan.metres_per_px);
  };
  constexpr int kShift = 4;  // fixed-point vertices: sub-pixel outlines
  auto fixed = [&](const Eigen::Vector2d& w) {
    cv::Point2d p = px(w);
    return cv::Point(static_cast<int>(std::lround(p.x * (1 << kShift))),
                     static_cast<int>(std::lround(p.y * (1 << kShift))));
  };

  // The site's edge.
  const std::vector<Eigen::Vector2d> corners = {{0, 0},
                                                {scene.site.size_x_m, 0},
                                                {scene.site.size_x_m, scene.site.size_y_m},
                                                {0, scene.site.size_y_m}};
  std::vector<cv::Point> edge;
  for (const auto& c : corners) edge.push_back(fixed(c));
  cv::polylines(plan.bgr, edge, true, cv::Scalar(40, 40, 40), 2, cv::LINE_AA, kShift);

  // Boxes and tree trunks: their footprints (the bottom four corners).
  auto draw_box = [&](const StaticBox& box, const cv::Scalar& colour) {
    const auto c = BoxCorners(box);
    std::vector<cv::Point> footprint;
    for (int i = 0; i < 4; ++i) footprint.push_back(fixed(c[i].head<2>()));
    cv::fillConvexPoly(plan.bgr, footprint, colour, cv::LINE_AA, kShift);
  };
  for (const StaticBox& box : scene.boxes) draw_box(box, cv::Scalar(70, 70, 70));
  for (const Tree& tree : scene.trees) {
    const cv::Point centre = fixed(tree.position_m);
    const int radius =
        static_cast<int>(std::lround(tree.crown_radius_m / plan.metres_per_px * (1 << kShift)));
    cv::Mat crown = plan.bgr.clone();
    cv::circle(crown, centre, radius, tree.crown_colour_bgr, cv::FILLED, cv::LINE_AA, kShift);
    cv::addWeighted(crown, 0.6, plan.bgr, 0.4, 0, plan.bgr);
    draw_box(TrunkBox(tree), tree.trunk_colour_bgr);
  }
  return plan;
}

}  // namespace campos::engine::sim
