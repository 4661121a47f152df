// Rendering and its ground truth: boxes are the projections of the true world positions, masks
// and boxes agree, occlusion gives visibility, shadows darken the ground, the sky is above the
// horizon, lighting, sway and noise change what they should.
#include "engine/sim/renderer.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include "engine/sim/live_scene.hpp"
#include "engine/sim/shapes.hpp"

namespace campos::engine::sim {
namespace {

// A bare stage: one low camera looking along +Y over the site, no people of its own, no noise,
// steady light, no trees or boxes unless a test adds them.
Scene Stage(const calib::Distortion& distortion = {}) {
  Scene s;
  s.cameras = {
      SimCamera{"low", CameraLookingAt({320, 240}, 60, {10, -5, 1.6}, {10, 10, 0.8}, distortion)}};
  s.targets.count = 0;
  s.sensor.noise_sigma = 0;
  s.lighting.illumination_amplitude = 0;
  s.duration_s = 1;
  s.fps = 10;
  s.ground.margin_m = 5;
  return s;
}

CameraRenderer MakeRenderer(const Scene& s) {
  auto r = CameraRenderer::Create(s, 0, MakeGroundTexture(s));
  EXPECT_TRUE(r.ok()) << r.status().ToString();
  return std::move(r).value();
}

TargetState Person(int id, double x, double y, double height, double heading = -M_PI / 2) {
  TargetState p;
  p.id = id;
  p.position_m = {x, y};
  p.heading_rad = heading;
  p.height_m = height;
  p.on_site = true;
  return p;
}

TargetLook Look(double height, cv::Scalar torso = {40, 40, 200}) {
  TargetLook l;
  l.height_m = height;
  l.shoulder_half_width_m = 0.2;
  l.torso_half_depth_m = 0.12;
  l.torso_bgr = torso;
  l.legs_bgr = {120, 60, 30};
  l.skin_bgr = {140, 160, 210};
  l.hair_bgr = {20, 30, 40};
  return l;
}

const TargetTruth* Find(const RenderedFrame& f, int id) {
  for (const TargetTruth& t : f.truth) {
    if (t.id == id) return &t;
  }
  return nullptr;
}

bool TouchesBorder(const cv::Rect2f& b, cv::Size size) {
  return b.x <= 0 || b.y <= 0 || b.x + b.width >= size.width - 1 ||
         b.y + b.height >= size.height - 1;
}

// The test: over a whole simulated scene, every box is the projection of the true foot
// (x, y, 0) and head (x, y, height) through the camera: its bottom at the foot, its top at the
// head, both inside it across. The soles reach 0.09 m from the foot point, so the bottom may lie
// below the foot's projection by what 0.09 m on the ground spans in the image at that distance.
TEST(Renderer, BoxesAreTheProjectionsOfTheTrueFootAndHead) {
  Scene s = DefaultScene(3, 6, 6, 10, {320, 240}, 5);
  s.cameras[2].model.distortion = {calib::DistortionModel::kOpenCv, -0.2, 0.04, 0, 0, 0};
  auto live = LiveScene::Create(s);
  ASSERT_TRUE(live.ok()) << live.status().ToString();
  int checked = 0;
  int far = 0;
  for (int c = 0; c < live->camera_count(); ++c) {
    const calib::CameraModel& m = live->camera(c).model;
    for (long k = 0; k < live->frame_count(); k += 3) {
      auto f = live->Render(c, k);
      ASSERT_TRUE(f.ok());
      for (const TargetTruth& t : f->truth) {
        const cv::Rect2f& b = t.box_px;
        ASSERT_GE(b.x, -0.5f);
        ASSERT_GE(b.y, -0.5f);
        ASSERT_LE(b.x + b.width, 319.5f + 1e-3f);
        ASSERT_LE(b.y + b.height, 239.5f + 1e-3f);
        ASSERT_GT(t.visibility, 0);
        ASSERT_LE(t.visibility, 1);
        if (TouchesBorder(b, m.image_size)) continue;
        ++checked;
        const double sole =
            1.5 * m.intrinsics.fy * m.Centre().z() * 0.09 / (t.distance_m * t.distance_m);
        const double bottom = b.y + b.height;
        EXPECT_GE(bottom, t.foot_px.y() - 1.5) << "camera " << c << " frame " << k;
        EXPECT_LE(bottom, t.foot_px.y() + 2 + sole) << "camera " << c << " frame " << k;
        EXPECT_NEAR(b.y, t.head_px.y(), 2) << "camera " << c << " frame " << k;
        for (const Eigen::Vector2d& p : {t.foot_px, t.head_px}) {
          EXPECT_GE(p.x(), b.x - 1);
          EXPECT_LE(p.x(), b.x + b.width + 1);
        }
        if (t.distance_m > 12) {
          ++far;
          EXPECT_NEAR(bottom, t.foot_px.y(), 2) << "camera " << c << " frame " << k;
        }
      }
    }
  }
  EXPECT_GT(checked, 100);
  EXPECT_GT(far, 20);
}

// The mask of a lone person and its box agree, with and without lens distortion, whichever way
// it faces.
TEST(Renderer, MaskAndBoxAgree) {
  for (bool distorted : {false, true}) {
    calib::Distortion d;
    if (distorted) d = {calib::DistortionModel::kOpenCv, -0.3, 0.08, 0.001, -0.001, 0};
    const CameraRenderer r = MakeRenderer(Stage(d));
    for (const Eigen::Vector3d& where : {Eigen::Vector3d(10, 5, 0), Eigen::Vector3d(4, 8, 1.2),
                                         Eigen::Vector3d(14.5, 3, 2.5), Eigen::Vector3d(7, 3, 4)}) {
      const TargetState p = Person(1, where.x(), where.y(), 1.8, where.z());
      const RenderedFrame f = r.RenderPeople({p}, {Look(1.8)}, 0, {true});
      ASSERT_EQ(f.truth.size(), 1u) << where.transpose();
      const TargetTruth& t = f.truth[0];
      EXPECT_DOUBLE_EQ(t.visibility, 1);
      ASSERT_EQ(f.mask.type(), CV_8U);
      ASSERT_EQ(f.mask.size(), f.image.size());
      const cv::Rect m = cv::boundingRect(f.mask);
      const double tol = distorted ? 2.0 : 1.5;
      EXPECT_NEAR(m.x, t.box_px.x, tol) << where.transpose() << " distorted " << distorted;
      EXPECT_NEAR(m.y, t.box_px.y, tol) << where.transpose() << " distorted " << distorted;
      EXPECT_NEAR(m.x + m.width - 1, t.box_px.x + t.box_px.width, tol) << where.transpose();
      EXPECT_NEAR(m.y + m.height - 1, t.box_px.y + t.box_px.height, tol) << where.transpose();
    }
  }
}

// A wall hides a person's legs; a nearer person hides most of a farther one; the nearer stays
// whole. The mask shows only what is seen.
TEST(Renderer, NearerThingsHideFartherOnes) {
  Scene s = Stage();
  StaticBox wall;
  wall.centre_m = {13, 2};
  wall.length_m = 4;
  wall.width_m = 0.2;
  wall.height_m = 0.9;
  s.boxes = {wall};
  const CameraRenderer r = MakeRenderer(s);
  // From (10, -5, 1.6) over the wall's top (0.9 m at y = 1.9) the sight line is 0.48 m above the
  // ground at y = 6: person 1 there, behind the wall, shows only above that.
  const TargetState behind_wall = Person(1, 12.2, 6, 1.8);
  // Person 3 stands on the line of sight through person 2, farther and taller: only its head
  // and shoulders rise above person 2.
  const TargetState near = Person(2, 6, 6, 1.5);
  const Eigen::Vector2d dir = (Eigen::Vector2d(6, 6) - Eigen::Vector2d(10, -5)).normalized();
  const Eigen::Vector2d far_at = Eigen::Vector2d(6, 6) + 3 * dir;
  const TargetState far = Person(3, far_at.x(), far_at.y(), 1.95);
  const RenderedFrame f =
      r.RenderPeople({behind_wall, near, far}, {Look(1.8), Look(1.5), Look(1.95)}, 0, {true});
  const TargetTruth* t1 = Find(f, 1);
  const TargetTruth* t2 = Find(f, 2);
  const TargetTruth* t3 = Find(f, 3);
  ASSERT_TRUE(t1 && t2 && t3);
  EXPECT_GT(t1->visibility, 0.5);
  EXPECT_LT(t1->visibility, 0.95);
  EXPECT_DOUBLE_EQ(t2->visibility, 1);
  EXPECT_GT(t3->visibility, 0.02);
  EXPECT_LT(t3->visibility, 0.5);
  // The box stays the whole projected shape, hidden parts included.
  EXPECT_NEAR(t1->box_px.y + t1->box_px.height, t1->foot_px.y(), 2.5);
  // Behind the wall, the mask stops at the wall's top.
  const int column = static_cast<int>(std::lround(t1->foot_px.x()));
  const int foot_row = static_cast<int>(std::lround(t1->foot_px.y()));
  EXPECT_EQ(f.mask.at<uchar>(foot_row - 2, column), 0);
  const int chest_row = static_cast<int>(std::lround(t1->box_px.y + 0.3 * t1->box_px.height));
  EXPECT_EQ(f.mask.at<uchar>(chest_row, column), 255);
}

// The ground where a person's shadow falls is darker by the shadow's strength, in every channel
// alike (what the detection's shadow test relies on). The sun is behind the person, so that
// its shadow falls towards the camera, below the person in the image.
TEST(Renderer, ShadowsDarkenTheGround) {
  Scene s = Stage();
  s.cameras[0].model = CameraLookingAt({320, 240}, 60, {10, -4, 6}, {10, 6, 0});
  s.lighting.sun_azimuth_deg = 90;  // towards +Y: shadows fall towards -Y
  s.lighting.sun_elevation_deg = 35;
  s.lighting.shadow_strength = 0.5;
  const CameraRenderer r = MakeRenderer(s);
  const TargetState p = Person(1, 11, 6, 1.8, 0);
  const RenderedFrame f = r.RenderPeople({p}, {Look(1.8)}, 0);
  const Eigen::Vector2d torso_shadow = ShadowOnGround({11, 6, 1.1}, s.lighting.SunDirection());
  auto pixel = r.camera().model.Project({torso_shadow.x(), torso_shadow.y(), 0});
  ASSERT_TRUE(pixel.ok());
  const cv::Point q(static_cast<int>(std::lround(pixel->x())),
                    static_cast<int>(std::lround(pixel->y())));
  ASSERT_GT(q.y, f.truth.at(0).box_px.br().y + 3) << "the shadow lies below the person";
  const cv::Vec3b lit = r.background().at<cv::Vec3b>(q);
  const cv::Vec3b dark = f.image.at<cv::Vec3b>(q);
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(dark[c], 0.5 * lit[c], 2) << c;
  // Far from the person and its shadow nothing changed.
  EXPECT_EQ(f.image.at<cv::Vec3b>(230, 10), r.background().at<cv::Vec3b>(230, 10));
}

TEST(Renderer, SkyAboveTheHorizonGroundBelow) {
  const CameraRenderer r = MakeRenderer(Stage());
  const calib::CameraModel& m = r.camera().model;
  // The horizon's row at the image centre: the ray with no vertical component.
  const Eigen::Vector3d ahead = m.rotation * Eigen::Vector3d(0, 1, 0);  // camera frame
  const double horizon_v = m.intrinsics.fy * ahead.y() / ahead.z() + m.intrinsics.cy;
  ASSERT_GT(horizon_v, 60);
  ASSERT_LT(horizon_v, 200);
  const cv::Mat& bg = r.background();
  for (int u : {5, 160, 315}) {
    const cv::Vec3b sky = bg.at<cv::Vec3b>(static_cast<int>(horizon_v) - 15, u);
    const cv::Vec3b ground = bg.at<cv::Vec3b>(static_cast<int>(horizon_v) + 60, u);
    EXPECT_GT(sky[0], sky[2]) << "sky is blue";
    EXPECT_LT(ground[0], ground[2]) << "paving is warm grey";
  }
}

TEST(Renderer, SameSeedSameFramesOtherSeedOtherFrames) {
  Scene s = DefaultScene(2, 4, 2, 10, {160, 120}, 9);
  s.cameras[1].model.distortion = {calib::DistortionModel::kOpenCv, -0.1, 0, 0, 0, 0};
  auto a = LiveScene::Create(s);
  auto b = LiveScene::Create(s);
  s.seed = 10;
  auto c = LiveScene::Create(s);
  ASSERT_TRUE(a.ok() && b.ok() && c.ok());
  for (int cam = 0; cam < 2; ++cam) {
    for (long k = 0; k < a->frame_count(); k += 4) {
      auto fa = a->Render(cam, k, {true});
      auto fb = b->Render(cam, k, {true});
      auto fc = c->Render(cam, k);
      ASSERT_TRUE(fa.ok() && fb.ok() && fc.ok());
      EXPECT_EQ(cv::norm(fa->image, fb->image, cv::NORM_INF), 0) << cam << " " << k;
      EXPECT_EQ(cv::norm(fa->mask, fb->mask, cv::NORM_INF), 0);
      ASSERT_EQ(fa->truth.size(), fb->truth.size());
      for (std::size_t i = 0; i < fa->truth.size(); ++i) {
        EXPECT_EQ(fa->truth[i].id, fb->truth[i].id);
        EXPECT_EQ(fa->truth[i].box_px, fb->truth[i].box_px);
        EXPECT_EQ(fa->truth[i].visibility, fb->truth[i].visibility);
      }
      EXPECT_GT(cv::norm(fa->image, fc->image, cv::NORM_L1), 10.0 * 160 * 120)
          << "another seed, another ground, other people, other noise";
    }
  }
}

TEST(Renderer, TheTreeSwaysTheLightChangesTheNoiseIsGaussian) {
  Scene s = Stage();
  Tree tree;
  tree.position_m = {10, 9};
  tree.sway_amplitude_m = 0.4;
  s.trees = {tree};
  {
    const CameraRenderer r = MakeRenderer(s);
    const RenderedFrame f0 = r.RenderPeople({}, {}, 0);
    const RenderedFrame f1 = r.RenderPeople({}, {}, 7);
    cv::Mat diff;
    cv::absdiff(f0.image, f1.image, diff);
    cv::cvtColor(diff, diff, cv::COLOR_BGR2GRAY);
    const int changed = cv::countNonZero(diff > 10);
    EXPECT_GT(changed, 50) << "the crown (and its shadow) moved";
    // Only around the tree: the image's left and right quarters did not change.
    EXPECT_EQ(cv::countNonZero(diff(cv::Rect(0, 0, 60, 240))), 0);
    EXPECT_EQ(cv::countNonZero(diff(cv::Rect(260, 0, 60, 240))), 0);
    EXPECT_TRUE(f0.truth.empty());
  }
  s.trees.clear();
  s.lighting.illumination_amplitude = 0.2;
  s.lighting.illumination_period_s = 4;
  {
    const CameraRenderer r = MakeRenderer(s);
    const double at0 = cv::mean(r.RenderPeople({}, {}, 0).image)[1];   // t = 0: gain 1
    const double at1 = cv::mean(r.RenderPeople({}, {}, 10).image)[1];  // t = 1 s: gain 1.2
    EXPECT_NEAR(at1 / at0, 1.2, 0.02);
  }
  s.lighting.illumination_amplitude = 0;
  s.sensor.noise_sigma = 4;
  {
    const CameraRenderer r = MakeRenderer(s);
    const RenderedFrame a = r.RenderPeople({}, {}, 3);
    const RenderedFrame b = r.RenderPeople({}, {}, 4);
    cv::Mat clean;
    r.background().copyTo(clean);
    cv::Mat da, db;
    a.image.convertTo(da, CV_32FC3);
    clean.convertTo(db, CV_32FC3);
    cv::Scalar mean, sd;
    const cv::Mat noise = da - db;
    cv::meanStdDev(noise.reshape(1), mean, sd);
    EXPECT_NEAR(mean[0], 0, 0.2);
    EXPECT_NEAR(sd[0], 4, 0.3);
    EXPECT_GT(cv::norm(a.image, b.image, cv::NORM_L1), 0) << "every frame its own noise";
  }
}

TEST(Renderer, DistortedImagesAreFilledToTheCorners) {
  const CameraRenderer r =
      MakeRenderer(Stage({calib::DistortionModel::kOpenCv, -0.3, 0.08, 0, 0, 0}));
  const RenderedFrame f = r.RenderPeople({}, {}, 0);
  ASSERT_EQ(f.image.size(), cv::Size(320, 240));
  for (const cv::Point& p :
       {cv::Point(0, 0), cv::Point(319, 0), cv::Point(0, 239), cv::Point(319, 239)}) {
    const cv::Vec3b v = f.image.at<cv::Vec3b>(p);
    EXPECT_GT(v[0] + v[1] + v[2], 100) << p;
  }
}

TEST(Renderer, PeopleBehindTheCameraAreNotSeen) {
  const CameraRenderer r = MakeRenderer(Stage());
  const RenderedFrame f = r.RenderPeople({Person(1, 10, -7, 1.7), Person(2, 10, -5.05, 1.7)},
                                         {Look(1.7), Look(1.7)}, 0, {true});
  EXPECT_TRUE(f.truth.empty());
}

TEST(Renderer, RefusesABadCameraIndex) {
  const Scene s = Stage();
  auto r = CameraRenderer::Create(s, 1, MakeGroundTexture(s));
  ASSERT_FALSE(r.ok());
  EXPECT_THAT(r.status().message(), ::testing::HasSubstr("camera 1"));
}

}  // namespace
}  // namespace campos::engine::sim
