// The simulator's floor plan: north up, the site where its placement says, the boxes dark on it.
#include "engine/sim/plan.hpp"

#include <gtest/gtest.h>

namespace campos::engine::sim {
namespace {

TEST(Plan, PlacesTheSiteAndDrawsTheBoxesWhereTheyAre) {
  Scene scene = DefaultScene(4, 5, 30, 10, {640, 480}, 7);
  ASSERT_FALSE(scene.boxes.empty());
  const PlanImage plan = RenderPlan(scene, 20);
  ASSERT_FALSE(plan.bgr.empty());
  EXPECT_NEAR(plan.metres_per_px, 0.05, 1e-6);
  // The site [0, 20] x [0, 15] with a 10 m margin: 40 m x 35 m, its top-left corner at
  // (-10, 25) (north up: the image's top row is the largest Y).
  EXPECT_EQ(plan.bgr.cols, 800);
  EXPECT_EQ(plan.bgr.rows, 700);
  EXPECT_NEAR(plan.top_left_m.x(), -10, 0.02);
  EXPECT_NEAR(plan.top_left_m.y(), 25, 0.02);
  auto pixel = [&](double x, double y) {
    return plan.bgr.at<cv::Vec3b>(static_cast<int>((plan.top_left_m.y() - y) / plan.metres_per_px),
                                  static_cast<int>((x - plan.top_left_m.x()) / plan.metres_per_px));
  };
  // Each box's centre is drawn in its dark grey; the open ground around is lighter.
  for (const StaticBox& box : scene.boxes) {
    const cv::Vec3b c = pixel(box.centre_m.x(), box.centre_m.y());
    EXPECT_EQ(c, cv::Vec3b(70, 70, 70)) << "box at " << box.centre_m.transpose();
  }
  const cv::Vec3b open = pixel(2, 2);
  EXPECT_GT(open[0] + open[1] + open[2], 3 * 90);
  // Too large a scale is capped at 4096 px a side.
  const PlanImage capped = RenderPlan(scene, 100);
  EXPECT_LE(std::max(capped.bgr.cols, capped.bgr.rows), 4096);
}

}  // namespace
}  // namespace campos::engine::sim
