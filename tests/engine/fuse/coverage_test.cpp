// The coverage model: which cameras can see a person at a ground point, with each camera's
// useful range from its calibration (people too small in its image are not its to veto), its
// own range limit, and what that changes in the reporting policy: a track only a near camera
// sees, in a far camera's image just under its horizon, is reported.
#include "engine/fuse/coverage.hpp"

#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "engine/fuse/reporting.hpp"
#include "engine/sim/scene.hpp"

namespace campos::engine::fuse {
namespace {

constexpr std::int64_t kNear = 1;  // a camera id

// A 768 x 576 camera with a 70 degree field of view (fx = 548 px) at `centre`, looking at
// `target`.
calib::Calibration CameraAt(const Eigen::Vector3d& centre, const Eigen::Vector3d& target) {
  calib::Calibration c;
  c.camera = sim::CameraLookingAt(cv::Size(768, 576), 70, centre, target);
  c.ground_z_m = 0;
  return c;
}

WorldTrack SeenBy(long id, const Eigen::Vector2d& xy, std::vector<std::int64_t> cameras) {
  WorldTrack t;
  t.id = id;
  t.xy_m = xy;
  t.height_m = 1.75;
  t.covariance_m2 = 0.01 * Eigen::Matrix2d::Identity();
  t.cameras = std::move(cameras);
  t.corroborated_s = std::nan("");
  return t;
}

TEST(Coverage, ACameraSeesAPersonInFrontOfItNotBehindIt) {
  const CameraCoverage c(CameraAt({0, 0, 4}, {10, 0, 0}), 0, CoverageOptions{});
  EXPECT_TRUE(c.Sees({10, 0}));
  EXPECT_TRUE(c.Sees({15, 1}));
  EXPECT_FALSE(c.Sees({-10, 0}));  // behind it
  EXPECT_FALSE(c.Sees({10, 40}));  // beside it, out of the image
}

TEST(Coverage, PeopleTooSmallInTheImageAreOutOfItsRange) {
  // Looking almost level along its ground: points far away are in the image, just under the
  // horizon, where a person is a few pixels tall.
  const CoverageOptions options;
  const CameraCoverage c(CameraAt({0, 0, 3}, {200, 0, 0}), 0, options);
  for (double x : {10.0, 20.0, 25.0}) EXPECT_TRUE(c.Sees({x, 0})) << x;
  for (double x : {40.0, 60.0, 150.0}) {
    EXPECT_LT(c.PersonHeightPx({x, 0}), options.min_person_px) << x;
    EXPECT_FALSE(c.Sees({x, 0})) << x;
  }
  // fx = 548 px: a 1.7 m person 20 m away is about 548 * 1.7 / 20 = 47 px tall.
  EXPECT_NEAR(c.PersonHeightPx({20, 0}), 548.0 * 1.7 / 20, 2.0);
  // With a lower threshold the same camera reaches farther.
  CoverageOptions keen;
  keen.min_person_px = 10;
  EXPECT_TRUE(CameraCoverage(CameraAt({0, 0, 3}, {200, 0, 0}), 0, keen).Sees({60, 0}));
}

TEST(Coverage, ACamerasOwnRangeLimitsIt) {
  const CameraCoverage c(CameraAt({0, 0, 4}, {10, 0, 0}), 12, CoverageOptions{});
  EXPECT_NEAR(c.GroundDistanceM({10, 0}), 10, 1e-9);
  EXPECT_TRUE(c.Sees({10, 0}));
  EXPECT_FALSE(c.Sees({14, 0}));  // in the image and tall enough, past its 12 m
}

TEST(Coverage, CountsTheCamerasThatSee) {
  const std::vector<CameraCoverage> cameras = {
      CameraCoverage(CameraAt({0, 0, 4}, {10, 0, 0}), 0, CoverageOptions{}),
      CameraCoverage(CameraAt({20, 0, 4}, {10, 0, 0}), 0, CoverageOptions{}),
  };
  EXPECT_EQ(CountSeeing(cameras, {10, 0}), 2);
  EXPECT_EQ(CountSeeing(cameras, {-20, 0}), 0);  // behind the first, 25 px in the second
  EXPECT_EQ(CountSeeing({}, {10, 0}), 0);
}

TEST(Coverage, ATrackOnlyANearCameraSeesIsReportedWhereAFarOneLooksToo) {
  // Camera "near" looks at (10, 0) from 10 m; camera "far", 60 m away, looks the same way along
  // its ground, so that (10, 0) is in its image, 50 m off and about 19 px tall.
  const calib::Calibration near = CameraAt({0, 0, 4}, {10, 0, 0});
  const calib::Calibration far = CameraAt({60, 0, 3}, {0, 0, 0});
  ASSERT_TRUE(far.camera.Project({10, 0, 0.85}).ok());
  const std::vector<CameraCoverage> cameras = {CameraCoverage(near, 0, CoverageOptions{}),
                                               CameraCoverage(far, 0, CoverageOptions{})};
  const CoverageFn covering = [&](const Eigen::Vector2d& xy) { return CountSeeing(cameras, xy); };
  EXPECT_EQ(covering({10, 0}), 1);
  const auto reported =
      SelectReported({SeenBy(7, {10, 0}, {kNear})}, 10.0, covering, ReportOptions{});
  ASSERT_EQ(reported.size(), 1u);
  EXPECT_EQ(reported[0].id, 7);

  // The same far camera 15 m off does see there: the track is suspect, as before.
  const std::vector<CameraCoverage> close = {
      CameraCoverage(near, 0, CoverageOptions{}),
      CameraCoverage(CameraAt({25, 0, 3}, {0, 0, 0}), 0, CoverageOptions{})};
  const CoverageFn covering_close = [&](const Eigen::Vector2d& xy) {
    return CountSeeing(close, xy);
  };
  EXPECT_EQ(covering_close({10, 0}), 2);
  EXPECT_TRUE(
      SelectReported({SeenBy(7, {10, 0}, {kNear})}, 10.0, covering_close, ReportOptions{}).empty());
}

TEST(Coverage, OptionsAreChecked) {
  std::string why;
  EXPECT_TRUE(CoverageOptions{}.IsValid(&why));
  CoverageOptions bad;
  bad.min_person_px = 0;
  EXPECT_FALSE(bad.IsValid(&why));
  EXPECT_NE(why.find("min_person_px"), std::string::npos);
  bad = CoverageOptions{};
  bad.person_height_m = std::nan("");
  EXPECT_FALSE(bad.IsValid(&why));
  EXPECT_NE(why.find("person_height_m"), std::string::npos);
}

}  // namespace
}  // namespace campos::engine::fuse
