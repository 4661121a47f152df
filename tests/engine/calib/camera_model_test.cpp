// CameraModel: round trips through every distortion model (fixed seeds), the failures it
// promises (behind the camera, above the horizon, beyond Tsai's reach, a vertical ray), the
// height above a foot, the plane Jacobian against a finer finite difference, IsValid's rejections
// and the rotation helpers.
#include "engine/calib/camera_model.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/core/eigen.hpp>

#include "tests/support/matchers.hpp"

namespace campos::engine::calib {
namespace {

using ::testing::HasSubstr;

using ::campos::testing::IsNearPoint;

// A 1280x720 camera 4 m above the ground at (1, -8), looking at the world origin.
CameraModel MakeCamera(const Distortion& distortion) {
  CameraModel cam;
  cam.image_size = cv::Size(1280, 720);
  cam.intrinsics = {.fx = 1000, .fy = 1010, .cx = 640.5, .cy = 359.5, .skew = 0.5};
  cam.distortion = distortion;
  const Eigen::Vector3d centre(1, -8, 4);
  cam.rotation = LookAtRotation(centre, Eigen::Vector3d::Zero());
  cam.translation = -cam.rotation * centre;
  return cam;
}

struct DistortionCase {
  std::string name;
  Distortion distortion;
};

class RoundTrip : public ::testing::TestWithParam<DistortionCase> {};

// Pixel -> ray -> a world point at some depth -> pixel, over the whole image.
TEST_P(RoundTrip, PixelToRayToPixel) {
  const CameraModel cam = MakeCamera(GetParam().distortion);
  std::string why;
  ASSERT_TRUE(cam.IsValid(&why)) << why;
  std::mt19937 rng(12345);
  std::uniform_real_distribution<double> u(0, cam.image_size.width - 1);
  std::uniform_real_distribution<double> v(0, cam.image_size.height - 1);
  std::uniform_real_distribution<double> depth(0.5, 50);
  for (int i = 0; i < 500; ++i) {
    const Eigen::Vector2d pixel(u(rng), v(rng));
    auto ray = cam.BackProject(pixel);
    ASSERT_TRUE(ray.ok()) << ray.status().message();
    EXPECT_NEAR(ray->direction.norm(), 1.0, 1e-12);
    EXPECT_THAT(ray->origin, IsNearPoint(cam.Centre(), 1e-12));
    auto back = cam.Project(ray->origin + depth(rng) * ray->direction);
    ASSERT_TRUE(back.ok()) << back.status().message();
    EXPECT_THAT(*back, IsNearPoint(pixel, 1e-6)) << "pixel " << pixel.transpose();
  }
}

// Ground point -> pixel -> back onto the ground plane.
TEST_P(RoundTrip, GroundToPixelToGround) {
  const CameraModel cam = MakeCamera(GetParam().distortion);
  std::mt19937 rng(777);
  std::uniform_real_distribution<double> xy(-3, 3);
  for (int i = 0; i < 500; ++i) {
    const Eigen::Vector3d ground(xy(rng), xy(rng), 0.0);
    auto pixel = cam.Project(ground);
    ASSERT_TRUE(pixel.ok()) << pixel.status().message();
    auto back = cam.BackProjectToPlane(*pixel, 0.0);
    ASSERT_TRUE(back.ok()) << back.status().message();
    EXPECT_THAT(*back, IsNearPoint(ground, 1e-8));
  }
  // And on a raised plane (a table top at 0.8 m).
  const Eigen::Vector3d raised(0.5, -1, 0.8);
  auto pixel = cam.Project(raised);
  ASSERT_TRUE(pixel.ok());
  auto back = cam.BackProjectToPlane(*pixel, 0.8);
  ASSERT_TRUE(back.ok());
  EXPECT_THAT(*back, IsNearPoint(raised, 1e-8));
}

TEST_P(RoundTrip, NormalisedToPixelAndBack) {
  const CameraModel cam = MakeCamera(GetParam().distortion);
  std::mt19937 rng(99);
  std::uniform_real_distribution<double> x(-0.6, 0.6);
  std::uniform_real_distribution<double> y(-0.35, 0.35);
  for (int i = 0; i < 500; ++i) {
    const Eigen::Vector2d n(x(rng), y(rng));
    const Eigen::Vector2d pixel = cam.NormalisedToPixel(n);
    ASSERT_TRUE(pixel.allFinite());
    auto back = cam.PixelToNormalised(pixel);
    ASSERT_TRUE(back.ok()) << back.status().message();
    EXPECT_THAT(*back, IsNearPoint(n, 1e-10));
  }
}

INSTANTIATE_TEST_SUITE_P(
    CameraModel, RoundTrip,
    ::testing::Values(DistortionCase{"None", {}},
                      DistortionCase{"OpenCv",
                                     {.model = DistortionModel::kOpenCv,
                                      .k1 = -0.2,
                                      .k2 = 0.08,
                                      .p1 = 0.001,
                                      .p2 = -0.0005,
                                      .k3 = -0.01}},
                      DistortionCase{"TsaiBarrel", {.model = DistortionModel::kTsai, .k1 = 0.16}},
                      DistortionCase{"TsaiPincushion",
                                     {.model = DistortionModel::kTsai, .k1 = -0.1}}),
    [](const ::testing::TestParamInfo<DistortionCase>& param) { return param.param.name; });

TEST(CameraModel, DistortionModelNames) {
  EXPECT_STREQ(DistortionModelName(DistortionModel::kNone), "none");
  EXPECT_STREQ(DistortionModelName(DistortionModel::kOpenCv), "opencv");
  EXPECT_STREQ(DistortionModelName(DistortionModel::kTsai), "tsai");
}

// Our OpenCV model is OpenCV's: cv::projectPoints gives the same pixels.
TEST(CameraModel, OpenCvDistortionMatchesProjectPoints) {
  CameraModel cam = MakeCamera({.model = DistortionModel::kOpenCv,
                                .k1 = -0.2,
                                .k2 = 0.08,
                                .p1 = 0.001,
                                .p2 = -0.0005,
                                .k3 = -0.01});
  cam.intrinsics.skew = 0;  // cv::projectPoints ignores K's skew term
  std::vector<cv::Point3d> world;
  for (double x = -3; x <= 3; x += 1.5) {
    for (double y = -3; y <= 3; y += 1.5) world.emplace_back(x, y, 0.3);
  }
  cv::Mat k;
  cv::eigen2cv(Eigen::Matrix3d(cam.K()), k);
  cv::Mat r;
  cv::eigen2cv(Eigen::Matrix3d(cam.rotation), r);
  cv::Mat rvec;
  cv::Rodrigues(r, rvec);
  cv::Mat tvec =
      (cv::Mat_<double>(3, 1) << cam.translation.x(), cam.translation.y(), cam.translation.z());
  const cv::Mat dist = (cv::Mat_<double>(1, 5) << -0.2, 0.08, 0.001, -0.0005, -0.01);
  std::vector<cv::Point2d> expected;
  cv::projectPoints(world, rvec, tvec, k, dist, expected);
  for (size_t i = 0; i < world.size(); ++i) {
    auto p = cam.Project(Eigen::Vector3d(world[i].x, world[i].y, world[i].z));
    ASSERT_TRUE(p.ok());
    EXPECT_THAT(*p, IsNearPoint(Eigen::Vector2d(expected[i].x, expected[i].y), 1e-6));
  }
}

// Tsai's model stated from the distorted side: x = x_d (1 + k1 r_d^2).
TEST(CameraModel, TsaiDistortionFollowsItsDefinition) {
  CameraModel cam = MakeCamera({.model = DistortionModel::kTsai, .k1 = 0.16});
  cam.intrinsics.skew = 0;
  const Eigen::Vector2d distorted(0.3, -0.2);
  const Eigen::Vector2d pixel(cam.intrinsics.fx * distorted.x() + cam.intrinsics.cx,
                              cam.intrinsics.fy * distorted.y() + cam.intrinsics.cy);
  auto n = cam.PixelToNormalised(pixel);
  ASSERT_TRUE(n.ok());
  EXPECT_THAT(
      *n, IsNearPoint(Eigen::Vector2d(distorted * (1 + 0.16 * distorted.squaredNorm())), 1e-14));
}

TEST(CameraModel, TsaiPincushionBeyondReachFails) {
  // With k1 < 0, r = r_d (1 + k1 r_d^2) peaks at r_d = 1 / sqrt(-3 k1): r_max = 2/3 r_d,peak.
  const double k1 = -0.1;
  CameraModel cam = MakeCamera({.model = DistortionModel::kTsai, .k1 = k1});
  cam.rotation.setIdentity();
  cam.translation.setZero();
  const double r_max = 2.0 / 3.0 / std::sqrt(-3 * k1);
  auto inside = cam.Project(Eigen::Vector3d(0.99 * r_max, 0, 1));
  EXPECT_TRUE(inside.ok());
  auto outside = cam.Project(Eigen::Vector3d(1.01 * r_max, 0, 1));
  ASSERT_FALSE(outside.ok());
  EXPECT_EQ(outside.status().code(), StatusCode::kOutOfRange);
  EXPECT_THAT(outside.status().message(), HasSubstr("Tsai"));
  EXPECT_FALSE(cam.NormalisedToPixel(Eigen::Vector2d(1.01 * r_max, 0)).allFinite());
}

// Past the radius where Tsai's model with k1 < 0 folds back no ray reaches a pixel: back-
// projection must fail there, not return a wrong ray; everywhere else a pixel's ray projects back
// onto it. (PETS View_007, k1 = -0.85 in these units, has such corners.)
TEST(CameraModel, TsaiFoldBackPixelsAreRefused) {
  CameraModel cam;
  cam.image_size = {768, 576};
  cam.intrinsics = {800, 800, 384, 288, 0};
  cam.distortion = {DistortionModel::kTsai, -1.2, 0, 0, 0, 0};  // folds at r_d = 0.53
  int refused = 0;
  for (int v = 0; v < 576; v += 16) {
    for (int u = 0; u < 768; u += 16) {
      const Eigen::Vector2d px(u, v);
      auto n = cam.PixelToNormalised(px);
      if (!n.ok()) {
        ++refused;
        EXPECT_THAT(n.status().message(), ::testing::HasSubstr("folds back"));
        continue;
      }
      EXPECT_LT((cam.NormalisedToPixel(n.value()) - px).norm(), 1e-6) << u << "," << v;
    }
  }
  EXPECT_GT(refused, 0);  // the corners
}

TEST(CameraModel, ProjectBehindTheCameraFails) {
  const CameraModel cam = MakeCamera({});
  // The camera looks from (1, -8, 4) towards the origin: (2, -16, 8) lies straight behind it.
  auto behind = cam.Project(Eigen::Vector3d(2, -16, 8));
  ASSERT_FALSE(behind.ok());
  EXPECT_EQ(behind.status().code(), StatusCode::kOutOfRange);
  EXPECT_THAT(behind.status().message(), HasSubstr("behind"));
  // On the camera's own plane as well.
  auto on_plane = cam.Project(cam.Centre() + cam.rotation.row(0).transpose());
  EXPECT_FALSE(on_plane.ok());
}

TEST(CameraModel, BackProjectToPlaneAboveTheHorizonFails) {
  const CameraModel cam = MakeCamera({});
  // The camera looks down at about 26 degrees; fy = 1010 puts the horizon ~ 490 px above the
  // centre, outside the image: use a pixel far above it, and one just below the centre.
  auto sky = cam.BackProjectToPlane(Eigen::Vector2d(640, -800), 0.0);
  ASSERT_FALSE(sky.ok());
  EXPECT_EQ(sky.status().code(), StatusCode::kOutOfRange);
  EXPECT_THAT(sky.status().message(), HasSubstr("horizon"));
  EXPECT_TRUE(cam.BackProjectToPlane(Eigen::Vector2d(640, 400), 0.0).ok());
  // A plane above the camera is never met by a ray going down.
  auto above = cam.BackProjectToPlane(Eigen::Vector2d(640, 400), 10.0);
  EXPECT_FALSE(above.ok());
}

TEST(CameraModel, CentreAndK) {
  const CameraModel cam = MakeCamera({});
  EXPECT_THAT(cam.Centre(), IsNearPoint(Eigen::Vector3d(1, -8, 4), 1e-12));
  Eigen::Matrix3d k;
  k << 1000, 0.5, 640.5, 0, 1010, 359.5, 0, 0, 1;
  EXPECT_TRUE(cam.K().isApprox(k));
}

TEST(CameraModel, HeightAboveAFoot) {
  const CameraModel cam = MakeCamera({.model = DistortionModel::kOpenCv, .k1 = -0.1, .k2 = 0.02});
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> xy(-2, 2);
  std::uniform_real_distribution<double> height(0.3, 2.2);
  for (int i = 0; i < 100; ++i) {
    const Eigen::Vector3d foot(xy(rng), xy(rng), 0);
    const double h = height(rng);
    auto head = cam.Project(foot + Eigen::Vector3d(0, 0, h));
    ASSERT_TRUE(head.ok());
    auto measured = cam.HeightAbove(foot, *head);
    ASSERT_TRUE(measured.ok()) << measured.status().message();
    EXPECT_NEAR(*measured, h, 1e-8);
  }
  // A pixel whose ray passes beside the line still gives the nearest point's height.
  auto head = cam.Project(Eigen::Vector3d(0.05, 0, 1.7));
  ASSERT_TRUE(head.ok());
  auto near = cam.HeightAbove(Eigen::Vector3d::Zero(), *head);
  ASSERT_TRUE(near.ok());
  EXPECT_NEAR(*near, 1.7, 0.05);
}

TEST(CameraModel, HeightAboveFailsForAVerticalRay) {
  CameraModel cam = MakeCamera({});
  cam.intrinsics.skew = 0;
  // Looking straight down from 5 m: x_c = +X, y_c = -Y, z_c = -Z.
  cam.rotation << 1, 0, 0, 0, -1, 0, 0, 0, -1;
  cam.translation = -cam.rotation * Eigen::Vector3d(0, 0, 5);
  auto h = cam.HeightAbove(Eigen::Vector3d(1, 1, 0),
                           Eigen::Vector2d(cam.intrinsics.cx, cam.intrinsics.cy));
  ASSERT_FALSE(h.ok());
  EXPECT_THAT(h.status().message(), HasSubstr("vertical"));
}

TEST(CameraModel, HeightAboveFailsWhenTheRayPointsAway) {
  const CameraModel cam = MakeCamera({});
  // A vertical line behind the camera: the nearest point of the ray is behind its origin.
  auto pixel = Eigen::Vector2d(640, 300);
  auto h = cam.HeightAbove(Eigen::Vector3d(2, -20, 0), pixel);
  ASSERT_FALSE(h.ok());
  EXPECT_THAT(h.status().message(), HasSubstr("away"));
}

// PlaneJacobian (central differences of 0.5 px) against central differences of 1e-3 px.
TEST(CameraModel, PlaneJacobianMatchesAFineFiniteDifference) {
  const CameraModel cam = MakeCamera({.model = DistortionModel::kTsai, .k1 = 0.16});
  for (const Eigen::Vector2d& pixel :
       {Eigen::Vector2d(640, 360), Eigen::Vector2d(100, 650), Eigen::Vector2d(1200, 200)}) {
    auto j = cam.PlaneJacobian(pixel, 0.0);
    ASSERT_TRUE(j.ok()) << j.status().message();
    Eigen::Matrix2d fine;
    const double h = 1e-3;
    for (int axis = 0; axis < 2; ++axis) {
      Eigen::Vector2d step = Eigen::Vector2d::Zero();
      step(axis) = h;
      auto plus = cam.BackProjectToPlane(pixel + step, 0.0);
      auto minus = cam.BackProjectToPlane(pixel - step, 0.0);
      ASSERT_TRUE(plus.ok() && minus.ok());
      fine.col(axis) = (plus->head<2>() - minus->head<2>()) / (2 * h);
    }
    EXPECT_LT((*j - fine).norm(), 1e-4 * fine.norm()) << "at " << pixel.transpose() << "\n"
                                                      << *j << "\nvs\n"
                                                      << fine;
    EXPECT_GT(std::abs(j->determinant()), 0);
  }
  auto sky = cam.PlaneJacobian(Eigen::Vector2d(640, -800), 0.0);
  EXPECT_FALSE(sky.ok());
}

TEST(CameraModel, IsValidAcceptsAGoodCamera) {
  std::string why;
  EXPECT_TRUE(MakeCamera({}).IsValid(&why)) << why;
  EXPECT_TRUE(MakeCamera({.model = DistortionModel::kTsai, .k1 = 0.1}).IsValid(&why)) << why;
}

TEST(CameraModel, IsValidRejections) {
  struct Case {
    const char* what;
    void (*spoil)(CameraModel*);
    const char* message;
  };
  const Case cases[] = {
      {"zero width", [](CameraModel* c) { c->image_size.width = 0; }, "image size"},
      {"negative height", [](CameraModel* c) { c->image_size.height = -5; }, "image size"},
      {"zero fx", [](CameraModel* c) { c->intrinsics.fx = 0; }, "focal"},
      {"negative fy", [](CameraModel* c) { c->intrinsics.fy = -1000; }, "focal"},
      {"NaN fx", [](CameraModel* c) { c->intrinsics.fx = std::nan(""); }, "focal"},
      {"infinite cx", [](CameraModel* c) { c->intrinsics.cx = INFINITY; }, "principal point"},
      {"NaN skew", [](CameraModel* c) { c->intrinsics.skew = std::nan(""); }, "skew"},
      {"NaN k2",
       [](CameraModel* c) {
         c->distortion = {.model = DistortionModel::kOpenCv, .k2 = std::nan("")};
       },
       "distortion"},
      {"none with k1", [](CameraModel* c) { c->distortion.k1 = 0.1; }, "'none'"},
      {"tsai with k2",
       [](CameraModel* c) {
         c->distortion = {.model = DistortionModel::kTsai, .k1 = 0.1, .k2 = 0.01};
       },
       "'tsai'"},
      {"tsai with p1",
       [](CameraModel* c) { c->distortion = {.model = DistortionModel::kTsai, .p1 = 0.01}; },
       "'tsai'"},
      {"scaled rotation", [](CameraModel* c) { c->rotation *= 1.01; }, "orthonormal"},
      {"reflection", [](CameraModel* c) { c->rotation.row(2) *= -1; }, "determinant"},
      {"NaN rotation", [](CameraModel* c) { c->rotation(1, 1) = std::nan(""); }, "rotation"},
      {"NaN translation", [](CameraModel* c) { c->translation.y() = std::nan(""); }, "translation"},
  };
  for (const Case& c : cases) {
    CameraModel cam = MakeCamera({});
    c.spoil(&cam);
    std::string why;
    EXPECT_FALSE(cam.IsValid(&why)) << c.what;
    EXPECT_THAT(why, HasSubstr(c.message)) << c.what;
  }
}

TEST(CameraModel, PixelToNormalisedRejectsNonFinitePixels) {
  const CameraModel cam = MakeCamera({});
  EXPECT_FALSE(cam.PixelToNormalised(Eigen::Vector2d(std::nan(""), 3)).ok());
  EXPECT_FALSE(cam.BackProject(Eigen::Vector2d(1, INFINITY)).ok());
}

TEST(CameraModel, AxisRotationsAreRightHanded) {
  const double a = 0.3;
  const double c = std::cos(a);
  const double s = std::sin(a);
  Eigen::Matrix3d rx;
  rx << 1, 0, 0, 0, c, -s, 0, s, c;
  Eigen::Matrix3d ry;
  ry << c, 0, s, 0, 1, 0, -s, 0, c;
  Eigen::Matrix3d rz;
  rz << c, -s, 0, s, c, 0, 0, 0, 1;
  EXPECT_TRUE(RotationX(a).isApprox(rx, 1e-15));
  EXPECT_TRUE(RotationY(a).isApprox(ry, 1e-15));
  EXPECT_TRUE(RotationZ(a).isApprox(rz, 1e-15));
  // A quarter turn about Z takes X to Y.
  EXPECT_THAT(Eigen::Vector3d(RotationZ(M_PI / 2) * Eigen::Vector3d::UnitX()),
              IsNearPoint(Eigen::Vector3d::UnitY(), 1e-15));
}

TEST(CameraModel, RodriguesRoundTripAgreesWithOpenCv) {
  std::mt19937 rng(2024);
  std::normal_distribution<double> axis(0, 1);
  std::uniform_real_distribution<double> angle(1e-6, M_PI - 1e-3);
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d dir = Eigen::Vector3d(axis(rng), axis(rng), axis(rng)).normalized();
    const double theta = angle(rng);
    const Eigen::Vector3d rvec = theta * dir;
    const Eigen::Matrix3d r = RotationFromRodrigues(rvec);
    EXPECT_LT((r * r.transpose() - Eigen::Matrix3d::Identity()).norm(), 1e-14);
    EXPECT_NEAR(r.determinant(), 1.0, 1e-14);
    EXPECT_THAT(RodriguesFromRotation(r), IsNearPoint(rvec, 1e-9));
    EXPECT_NEAR(RotationAngleDegrees(Eigen::Matrix3d::Identity(), r), theta * 180 / M_PI, 1e-6);

    cv::Mat cv_r;
    cv::Rodrigues(cv::Mat(cv::Vec3d(rvec.x(), rvec.y(), rvec.z())), cv_r);
    Eigen::Matrix3d expected;
    cv::cv2eigen(cv_r, expected);
    EXPECT_TRUE(r.isApprox(expected, 1e-12));
  }
  EXPECT_TRUE(RotationFromRodrigues(Eigen::Vector3d::Zero()).isIdentity());
  EXPECT_LT(RodriguesFromRotation(Eigen::Matrix3d::Identity()).norm(), 1e-15);
  EXPECT_NEAR(RotationAngleDegrees(RotationZ(0.2), RotationZ(0.5)), 0.3 * 180 / M_PI, 1e-9);
}

TEST(CameraModel, LookAtRotationProperties) {
  std::mt19937 rng(31);
  std::uniform_real_distribution<double> xy(-20, 20);
  std::uniform_real_distribution<double> z(0.5, 15);
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d centre(xy(rng), xy(rng), z(rng));
    const Eigen::Vector3d target(xy(rng), xy(rng), 0.5 * z(rng));
    const Eigen::Matrix3d r = LookAtRotation(centre, target);
    EXPECT_LT((r * r.transpose() - Eigen::Matrix3d::Identity()).norm(), 1e-12);
    EXPECT_NEAR(r.determinant(), 1.0, 1e-12);
    // The optical axis (camera +z) points at the target.
    const Eigen::Vector3d view = (target - centre).normalized();
    EXPECT_THAT(Eigen::Vector3d(r.row(2).transpose()), IsNearPoint(view, 1e-12));
    // No roll: the camera's x axis is horizontal, and world up is up in the image (camera y,
    // which points down the image, has a negative world Z component).
    EXPECT_NEAR(r(0, 2), 0.0, 1e-12);
    EXPECT_LT(r(1, 2), 0.0);
    // So the target lands on the principal point, and a point above it higher in the image.
    CameraModel cam = MakeCamera({});
    cam.intrinsics.skew = 0;
    cam.rotation = r;
    cam.translation = -r * centre;
    auto p = cam.Project(target);
    ASSERT_TRUE(p.ok());
    EXPECT_THAT(*p, IsNearPoint(Eigen::Vector2d(cam.intrinsics.cx, cam.intrinsics.cy), 1e-8));
    auto up = cam.Project(target + Eigen::Vector3d(0, 0, 0.1));
    ASSERT_TRUE(up.ok());
    EXPECT_LT(up->y(), p->y());
  }
}

}  // namespace
}  // namespace campos::engine::calib
