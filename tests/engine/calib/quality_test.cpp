// The quality report: residuals per point, known segments, and the 1 px error grid.
#include "engine/calib/quality.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>

namespace campos::engine::calib {
namespace {

Calibration Camera() {
  Calibration c;
  c.camera.image_size = {800, 600};
  c.camera.intrinsics = {700, 700, 399.5, 299.5, 0};
  const Eigen::Vector3d centre(0, 0, 5);
  // Looking slightly down: the horizon crosses the upper part of the image.
  c.camera.rotation = LookAtRotation(centre, Eigen::Vector3d(0, 40, 0));
  c.camera.translation = -c.camera.rotation * centre;
  return c;
}

TEST(Quality, PointResidualsInPixelsAndMetres) {
  Calibration c = Camera();
  const Eigen::Vector3d w(1, 10, 0);
  const Eigen::Vector2d px = c.camera.Project(w).value();
  std::vector<Correspondence> points = {{px, w, "exact"},
                                        {px + Eigen::Vector2d(3, 4), w, "off by 5 px"}};
  std::vector<bool> inliers = {true, false};
  QualityReport q = Assess(c, points, {}, &inliers);
  ASSERT_EQ(q.points.size(), 2u);
  EXPECT_NEAR(q.points[0].reprojection_px, 0, 1e-9);
  EXPECT_NEAR(q.points[0].ground_error_m, 0, 1e-9);
  EXPECT_NEAR(q.points[1].reprojection_px, 5, 1e-9);
  EXPECT_GT(q.points[1].ground_error_m, 0.05);  // 10 m away, 5 px is decimetres
  EXPECT_FALSE(q.points[1].inlier);
  EXPECT_NEAR(q.rms_px, 0, 1e-9);  // the outlier is reported, not counted
  EXPECT_EQ(q.points[1].name, "off by 5 px");
}

TEST(Quality, ErrorGridGrowsWithDistanceAndIsNaNAboveTheHorizon) {
  Calibration c = Camera();
  QualityReport q = Assess(c, {}, {}, nullptr, 8);
  ASSERT_EQ(q.grid.columns, 8);
  ASSERT_EQ(q.grid.rows, 6);  // square cells of 100 px
  ASSERT_EQ(q.grid.metres.size(), 48u);
  auto at = [&](int r, int col) { return q.grid.metres[static_cast<std::size_t>(r * 8 + col)]; };
  EXPECT_TRUE(std::isnan(at(0, 4)));  // the top row is sky
  for (int r = 2; r + 1 < q.grid.rows; ++r) EXPECT_GT(at(r, 4), at(r + 1, 4));
  // Near the bottom centre, 5 m high and ~7.5 m away: about a centimetre per pixel.
  EXPECT_GT(at(5, 4), 0.005);
  EXPECT_LT(at(5, 4), 0.05);
}

// Found by fuzz_vanishing_input: a solve for a 1 x 100000 image (the API takes any size up to
// 100000) asked for 1.6 million rows of cells; square cells stay for portrait cameras.
TEST(Quality, ErrorGridRowsAreBoundedForExtremelyTallImages) {
  Calibration c = Camera();
  c.camera.image_size = {1, 100000};
  QualityReport q = Assess(c, {}, {});
  EXPECT_EQ(q.grid.columns, 16);
  EXPECT_EQ(q.grid.rows, 16 * 16);
  EXPECT_EQ(q.grid.metres.size(), 16u * 16u * 16u);

  c.camera.image_size = {720, 1280};
  QualityReport portrait = Assess(c, {}, {});
  EXPECT_EQ(portrait.grid.rows, 28);  // square cells of 45 px
}

TEST(Quality, SegmentsAreMeasuredThroughTheCalibration) {
  Calibration c = Camera();
  KnownSegment wall{c.camera.Project({-1, 12, 0}).value(), c.camera.Project({2, 12, 0}).value(),
                    3.1, false, "wall"};
  KnownSegment sky{{400, 2}, {420, 2}, 1, false, "above the horizon"};
  QualityReport q = Assess(c, {}, {wall, sky});
  ASSERT_EQ(q.segments.size(), 2u);
  EXPECT_NEAR(q.segments[0].measured_m, 3, 1e-9);
  EXPECT_NEAR(q.segments[0].error_m, -0.1, 1e-9);
  EXPECT_TRUE(std::isnan(q.segments[1].measured_m));
  auto m = MeasureSegment(c, sky);
  ASSERT_FALSE(m.ok());
  EXPECT_THAT(m.status().message(), ::testing::HasSubstr("horizon"));
}

}  // namespace
}  // namespace campos::engine::calib
