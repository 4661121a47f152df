// The scene description: the default scene, automatic camera placement, and the refusal of
// invalid options with a message naming the field.
#include "engine/sim/scene.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <functional>

namespace campos::engine::sim {
namespace {

using ::testing::HasSubstr;

TEST(Scene, DefaultSceneIsValid) {
  Scene s = DefaultScene(4, 5, 30, 10, {640, 480}, 7);
  std::string error;
  EXPECT_TRUE(s.IsValid(&error)) << error;
  EXPECT_EQ(s.cameras.size(), 4u);
  EXPECT_EQ(s.targets.count, 5);
  EXPECT_EQ(s.seed, 7u);
  EXPECT_EQ(s.FrameCount(), 300);
  EXPECT_FALSE(s.boxes.empty());
  EXPECT_EQ(s.trees.size(), 1u);
  EXPECT_EQ(s.cameras[0].name, "cam1");
  EXPECT_EQ(s.cameras[3].name, "cam4");
  EXPECT_EQ(s.cameras[2].model.image_size, cv::Size(640, 480));
}

TEST(Scene, PlacedCamerasStandOnThePerimeterAndAllSeeTheSite) {
  Site site;
  CameraPlacement placement;
  placement.count = 5;
  placement.min_height_m = 3;
  placement.max_height_m = 8;
  const auto cameras = PlaceCameras(site, placement);
  ASSERT_EQ(cameras.size(), 5u);
  for (const SimCamera& c : cameras) {
    std::string error;
    ASSERT_TRUE(c.IsValid(&error)) << c.name << ": " << error;
    const Eigen::Vector3d centre = c.model.Centre();
    EXPECT_GE(centre.z(), 3 - 1e-9);
    EXPECT_LE(centre.z(), 8 + 1e-9);
    // setback_m outside the rectangle: its distance to the rectangle is the setback.
    const double dx = std::max({0.0, -centre.x(), centre.x() - site.size_x_m});
    const double dy = std::max({0.0, -centre.y(), centre.y() - site.size_y_m});
    EXPECT_NEAR(std::hypot(dx, dy), placement.setback_m, 1e-9) << c.name;
    // The site's centre is at the image centre, and its four corners are in front of it; most of
    // the site is in the image.
    auto mid = c.model.Project({10, 7.5, 0});
    ASSERT_TRUE(mid.ok());
    EXPECT_NEAR(mid->x(), 319.5, 1e-6);
    EXPECT_NEAR(mid->y(), 239.5, 1e-6);
    int inside = 0;
    for (double x = 0.5; x < 20; x += 1) {
      for (double y = 0.5; y < 15; y += 1) {
        auto p = c.model.Project({x, y, 0});
        if (p.ok() && p->x() >= 0 && p->x() < 640 && p->y() >= 0 && p->y() < 480) ++inside;
      }
    }
    EXPECT_GT(inside, 0.5 * 300) << c.name << " sees too little of the site";
  }
  // Heights spread over the range.
  EXPECT_NEAR(cameras.front().model.Centre().z(), 3, 1e-9);
  EXPECT_NEAR(cameras.back().model.Centre().z(), 8, 1e-9);
}

TEST(Scene, CameraLookingAtPutsTheTargetAtTheImageCentre) {
  const auto m = CameraLookingAt({320, 240}, 90, {0, -10, 5}, {3, 4, 0});
  std::string error;
  ASSERT_TRUE(m.IsValid(&error)) << error;
  EXPECT_NEAR(m.intrinsics.fx, 160, 1e-9);  // (width / 2) / tan(45 degrees)
  auto p = m.Project({3, 4, 0});
  ASSERT_TRUE(p.ok());
  EXPECT_NEAR(p->x(), 159.5, 1e-9);
  EXPECT_NEAR(p->y(), 119.5, 1e-9);
  EXPECT_NEAR((m.Centre() - Eigen::Vector3d(0, -10, 5)).norm(), 0, 1e-9);
}

TEST(Scene, CalibrationOfIsTheExactModelOnTheGround) {
  Scene s = DefaultScene(2, 1, 1, 10, {320, 240}, 1);
  const calib::Calibration c = CalibrationOf(s.cameras[1]);
  std::string error;
  EXPECT_TRUE(c.IsValid(&error)) << error;
  EXPECT_EQ(c.ground_z_m, 0);
  EXPECT_EQ(c.source, "simulated");
  EXPECT_TRUE(c.camera.rotation.isApprox(s.cameras[1].model.rotation));
}

// Each case breaks one field; the message must name it.
TEST(Scene, InvalidOptionsAreRefusedNamingTheField) {
  struct Case {
    const char* field;
    std::function<void(Scene*)> breaks;
  };
  const std::vector<Case> cases = {
      {"site.size_x_m", [](Scene* s) { s->site.size_x_m = 0; }},
      {"site.size_y_m", [](Scene* s) { s->site.size_y_m = std::nan(""); }},
      {"cameras must hold", [](Scene* s) { s->cameras.clear(); }},
      {"cameras[1].name", [](Scene* s) { s->cameras[1].name = "a/b"; }},
      {"cameras[1].name 'cam1' is used", [](Scene* s) { s->cameras[1].name = "cam1"; }},
      {"cameras[0].model: focal", [](Scene* s) { s->cameras[0].model.intrinsics.fx = -1; }},
      {"cameras[0].model: the camera centre must be above the ground",
       [](Scene* s) {
         s->cameras[0].model.translation =
             -s->cameras[0].model.rotation * Eigen::Vector3d(0, 0, -1);
       }},
      {"boxes[0].length_m", [](Scene* s) { s->boxes[0].length_m = 0; }},
      {"boxes[1].colour_bgr", [](Scene* s) { s->boxes[1].colour_bgr[2] = 300; }},
      {"trees[0].sway_period_s", [](Scene* s) { s->trees[0].sway_period_s = 0; }},
      {"targets.count", [](Scene* s) { s->targets.count = -1; }},
      {"targets.max_speed_mps must be at least targets.min_speed_mps",
       [](Scene* s) { s->targets.max_speed_mps = 0.5; }},
      {"targets.min_height_m", [](Scene* s) { s->targets.min_height_m = 3; }},
      {"targets.stop_probability", [](Scene* s) { s->targets.stop_probability = 1.5; }},
      {"targets.max_waypoints", [](Scene* s) { s->targets.max_waypoints = 0; }},
      {"targets.colours_bgr[1]",
       [](Scene* s) {
         s->targets.colours_bgr = {{1, 2, 3}, {-1, 0, 0}};
       }},
      {"lighting.sun_elevation_deg", [](Scene* s) { s->lighting.sun_elevation_deg = 2; }},
      {"lighting.ambient", [](Scene* s) { s->lighting.ambient = 1.2; }},
      {"lighting.illumination_period_s", [](Scene* s) { s->lighting.illumination_period_s = 0; }},
      {"sensor.noise_sigma", [](Scene* s) { s->sensor.noise_sigma = -1; }},
      {"ground.texels_per_m", [](Scene* s) { s->ground.texels_per_m = 1; }},
      {"ground.texels_per_m: the ground texture",
       [](Scene* s) {
         s->ground.texels_per_m = 200;
         s->ground.margin_m = 20;
       }},
      {"fps", [](Scene* s) { s->fps = 0; }},
      {"duration_s", [](Scene* s) { s->duration_s = -3; }},
      {"duration_s: at most 10 million person-frames",
       [](Scene* s) {
         s->duration_s = 86400;
         s->targets.count = 20;
       }},
  };
  for (const Case& c : cases) {
    Scene s = DefaultScene(2, 3, 2, 10, {320, 240}, 1);
    c.breaks(&s);
    std::string error;
    EXPECT_FALSE(s.IsValid(&error)) << c.field;
    EXPECT_THAT(error, HasSubstr(c.field));
  }
}

TEST(Scene, InvalidPlacementIsRefusedNamingTheField) {
  CameraPlacement p;
  std::string error;
  EXPECT_TRUE(p.IsValid(&error)) << error;
  p.count = 0;
  EXPECT_FALSE(p.IsValid(&error));
  EXPECT_THAT(error, HasSubstr("auto_cameras.count"));
  p = {};
  p.max_height_m = 2;
  EXPECT_FALSE(p.IsValid(&error));
  EXPECT_THAT(error,
              HasSubstr("auto_cameras.max_height_m must be at least auto_cameras.min_height_m"));
  p = {};
  p.horizontal_fov_deg = 170;
  EXPECT_FALSE(p.IsValid(&error));
  EXPECT_THAT(error, HasSubstr("auto_cameras.horizontal_fov_deg"));
  p = {};
  p.distortion = {calib::DistortionModel::kTsai, 0.1, 0.2, 0, 0, 0};
  EXPECT_FALSE(p.IsValid(&error));
  EXPECT_THAT(error, HasSubstr("auto_cameras.distortion"));
}

TEST(Scene, SunDirectionIsAUnitVectorTowardsTheSun) {
  Lighting l;
  l.sun_azimuth_deg = 90;
  l.sun_elevation_deg = 30;
  const Eigen::Vector3d s = l.SunDirection();
  EXPECT_NEAR(s.norm(), 1, 1e-12);
  EXPECT_NEAR(s.x(), 0, 1e-12);
  EXPECT_NEAR(s.y(), std::cos(M_PI / 6), 1e-12);
  EXPECT_NEAR(s.z(), 0.5, 1e-12);
}

}  // namespace
}  // namespace campos::engine::sim
