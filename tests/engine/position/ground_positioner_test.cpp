// Ground positioning: foot pixel to world, its covariance, height and width, and refusals.
#include "engine/position/ground_positioner.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <Eigen/Eigenvalues>

#include <random>

namespace campos::engine::position {
namespace {

using ::testing::HasSubstr;

calib::Calibration Camera(double ground_z = 0) {
  calib::Calibration c;
  c.camera.image_size = {1280, 720};
  c.camera.intrinsics = {1000, 1000, 639.5, 359.5, 0};
  c.camera.distortion = {calib::DistortionModel::kOpenCv, -0.15, 0.03, 0, 0, 0};
  const Eigen::Vector3d centre(0, -10, 6 + ground_z);
  c.camera.rotation = calib::LookAtRotation(centre, Eigen::Vector3d(0, 10, ground_z));
  c.camera.translation = -c.camera.rotation * centre;
  c.ground_z_m = ground_z;
  return c;
}

TEST(GroundPositioner, FootHeadAndWidthOfAPerson) {
  for (double ground_z : {0.0, 2.5}) {
    auto p = GroundPositioner::Create(Camera(ground_z), {});
    ASSERT_TRUE(p.ok()) << p.status().ToString();
    const calib::CameraModel& cam = p->calibration().camera;
    const Eigen::Vector3d foot(1.5, 6, ground_z);
    const Eigen::Vector2d foot_px = cam.Project(foot).value();
    const Eigen::Vector2d head_px = cam.Project(foot + Eigen::Vector3d(0, 0, 1.75)).value();
    // A 0.5 m wide target at the foot's depth.
    const double depth = (cam.rotation * foot + cam.translation).z();
    auto m = p->Measure(foot_px, head_px, 0.5 * cam.intrinsics.fx / depth);
    ASSERT_TRUE(m.ok()) << m.status().ToString();
    EXPECT_NEAR(m->ground.xy_m.x(), 1.5, 1e-6);
    EXPECT_NEAR(m->ground.xy_m.y(), 6, 1e-6);
    EXPECT_NEAR(m->height_m, 1.75, 1e-6);
    EXPECT_NEAR(m->width_m, 0.5, 1e-9);
    EXPECT_NEAR(m->ground.range_m, (foot - cam.Centre()).norm(), 1e-6);
  }
}

// The covariance is that of the ground point when the foot pixel has 1 px Gaussian noise.
TEST(GroundPositioner, CovarianceMatchesMonteCarlo) {
  auto p = GroundPositioner::Create(Camera(), {});
  ASSERT_TRUE(p.ok());
  const Eigen::Vector2d foot_px = p->calibration().camera.Project({-2, 12, 0}).value();
  auto g = p->Locate(foot_px);
  ASSERT_TRUE(g.ok());
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0, 1.0);
  Eigen::Matrix2d sample = Eigen::Matrix2d::Zero();
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    auto q = p->Locate(foot_px + Eigen::Vector2d(noise(rng), noise(rng)));
    ASSERT_TRUE(q.ok());
    Eigen::Vector2d d = q->xy_m - g->xy_m;
    sample += d * d.transpose();
  }
  sample /= n;
  EXPECT_NEAR(sample(0, 0), g->covariance_m2(0, 0), 0.05 * g->covariance_m2(0, 0));
  EXPECT_NEAR(sample(1, 1), g->covariance_m2(1, 1), 0.05 * g->covariance_m2(1, 1));
  EXPECT_NEAR(sample(0, 1), g->covariance_m2(0, 1),
              0.05 * std::sqrt(g->covariance_m2(0, 0) * g->covariance_m2(1, 1)));
  // Farther away, one pixel spans more ground.
  auto far = p->Locate(p->calibration().camera.Project({-2, 40, 0}).value());
  ASSERT_TRUE(far.ok());
  EXPECT_GT(far->covariance_m2.trace(), 4 * g->covariance_m2.trace());
}

TEST(GroundPositioner, PixelsAboveTheHorizonOrTooFarAreRefusedWithTheReason) {
  auto p = GroundPositioner::Create(Camera(), {});
  ASSERT_TRUE(p.ok());
  auto sky = p->Locate({640, 5});
  ASSERT_FALSE(sky.ok());
  EXPECT_THAT(sky.status().message(), HasSubstr("horizon"));
  PositionOptions near;
  near.max_range_m = 20;
  auto q = GroundPositioner::Create(Camera(), near);
  ASSERT_TRUE(q.ok());
  auto far = q->Locate(q->calibration().camera.Project({0, 40, 0}).value());
  ASSERT_FALSE(far.ok());
  EXPECT_THAT(far.status().message(), HasSubstr("max_range_m"));
}

TEST(GroundPositioner, NoHeadOrWidthGivesNaN) {
  auto p = GroundPositioner::Create(Camera(), {});
  ASSERT_TRUE(p.ok());
  const Eigen::Vector2d foot_px = p->calibration().camera.Project({0, 8, 0}).value();
  auto m = p->Measure(foot_px, Eigen::Vector2d(std::nan(""), std::nan("")), 0);
  ASSERT_TRUE(m.ok());
  EXPECT_TRUE(std::isnan(m->height_m));
  EXPECT_TRUE(std::isnan(m->width_m));
}

TEST(GroundPositioner, InvalidCalibrationOrOptionsAreRefused) {
  calib::Calibration bad = Camera();
  bad.camera.intrinsics.fx = -1;
  auto p = GroundPositioner::Create(bad, {});
  ASSERT_FALSE(p.ok());
  EXPECT_THAT(p.status().message(), HasSubstr("focal"));
  PositionOptions o;
  o.pixel_sigma_px = 0;
  auto q = GroundPositioner::Create(Camera(), o);
  ASSERT_FALSE(q.ok());
  EXPECT_THAT(q.status().message(), HasSubstr("pixel_sigma_px"));
}

}  // namespace
}  // namespace campos::engine::position

namespace campos::engine::position {
namespace {

// Foot and head of an upright person of the assumed height: the combined point is the truth, and
// steadier than the foot alone.
// The foot and head pixels of a person 1.7 m tall standing at `foot` in Camera()'s view.
struct Upright {
  explicit Upright(const calib::CameraModel& cam, Eigen::Vector3d at = {-1, 15, 0})
      : foot(at),
        foot_px(cam.Project(at).value()),
        head_px(cam.Project(at + Eigen::Vector3d(0, 0, 1.7)).value()) {}
  Eigen::Vector3d foot;
  Eigen::Vector2d foot_px;
  Eigen::Vector2d head_px;
};

TEST(GroundPositioner, UprightTargetsUseTheHeadToo) {
  auto p = GroundPositioner::Create(Camera(), {});
  ASSERT_TRUE(p.ok());
  const calib::CameraModel& cam = p->calibration().camera;
  const auto [foot, foot_px, head_px] = Upright(cam);
  auto alone = p->Locate(foot_px);
  auto both = p->LocateUpright(foot_px, head_px, 1.7, 0.1);
  ASSERT_TRUE(alone.ok());
  ASSERT_TRUE(both.ok());
  EXPECT_LT((both->xy_m - foot.head<2>()).norm(), 1e-6);
  EXPECT_LT(both->covariance_m2.trace(), alone->covariance_m2.trace());
  // A wrong height prior moves the point a little, not by the head plane's whole offset.
  auto tall = p->LocateUpright(foot_px, head_px, 1.9, 0.1);
  ASSERT_TRUE(tall.ok());
  EXPECT_LT((tall->xy_m - foot.head<2>()).norm(), 0.5);
  // A larger pixel noise widens the covariance by its square.
  auto noisy = p->LocateUpright(foot_px, head_px, 1.7, 0.1, 3.0);
  ASSERT_TRUE(noisy.ok());
  EXPECT_GT(noisy->covariance_m2.trace(), 2 * both->covariance_m2.trace());
}

// Pixel noise per image axis: equal axes are the scalar form; a box's rows erring more than its
// columns stretch the covariance along the camera's line of sight on the ground.
TEST(GroundPositioner, UprightNoisePerAxisStretchesAlongTheLineOfSight) {
  auto p = GroundPositioner::Create(Camera(), {});
  ASSERT_TRUE(p.ok());
  const calib::CameraModel& cam = p->calibration().camera;
  const auto [foot, foot_px, head_px] = Upright(cam);
  auto scalar = p->LocateUpright(foot_px, head_px, 1.7, 0.1, 2.0);
  auto equal = p->LocateUpright(foot_px, head_px, 1.7, 0.1, Eigen::Vector2d(2.0, 2.0));
  ASSERT_TRUE(scalar.ok() && equal.ok());
  EXPECT_LT((scalar->covariance_m2 - equal->covariance_m2).norm(), 1e-12);
  EXPECT_LT((scalar->xy_m - equal->xy_m).norm(), 1e-12);
  auto rows = p->LocateUpright(foot_px, head_px, 1.7, 0.1, Eigen::Vector2d(0.5, 4.0));
  ASSERT_TRUE(rows.ok());
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(rows->covariance_m2);
  const Eigen::Vector2d major = eig.eigenvectors().col(1);
  const Eigen::Vector2d sight = (foot.head<2>() - cam.Centre().head<2>()).normalized();
  EXPECT_GT(std::abs(major.dot(sight)), 0.95);
  EXPECT_GT(eig.eigenvalues()(1), 10 * eig.eigenvalues()(0));
  EXPECT_FALSE(p->LocateUpright(foot_px, head_px, 1.7, 0.1, Eigen::Vector2d(0, 1)).ok());
}

}  // namespace
}  // namespace campos::engine::position
