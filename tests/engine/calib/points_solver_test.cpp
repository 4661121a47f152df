// Control-point calibration: each solver recovers a known camera from its own projections, with
// noise and with outliers, and refuses degenerate input with a reason.
#include "engine/calib/points_solver.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <random>

#include <Eigen/LU>

namespace campos::engine::calib {
namespace {

using ::testing::HasSubstr;

CameraModel TrueCamera(double f = 1000, double cx = 639.5, double cy = 359.5) {
  CameraModel cam;
  cam.image_size = {1280, 720};
  cam.intrinsics = {f, f, cx, cy, 0};
  const Eigen::Vector3d centre(2, -14, 7.5);
  cam.rotation = LookAtRotation(centre, Eigen::Vector3d(-1, 8, 0));
  cam.translation = -cam.rotation * centre;
  return cam;
}

// World points on a grid over the ground in view (Z = z), and, with `poles`, points up to 2.5 m
// above it; projected through `cam` with Gaussian noise of `noise_px`.
std::vector<Correspondence> Points(const CameraModel& cam, bool poles, double noise_px,
                                   double z = 0, unsigned seed = 7) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0, noise_px);
  std::vector<Correspondence> out;
  for (int i = 0; i < 6; ++i) {
    for (int j = 0; j < 5; ++j) {
      Eigen::Vector3d w(-8 + 3.2 * i, 0 + 4.0 * j, z);
      if (poles && (i + j) % 2 == 1) w.z() += 0.8 + 0.4 * ((i * 3 + j) % 5);
      auto p = cam.Project(w);
      if (!p.ok()) continue;
      Eigen::Vector2d px = p.value() + Eigen::Vector2d(noise(rng), noise(rng));
      if (px.x() < 0 || px.y() < 0 || px.x() > 1279 || px.y() > 719) continue;
      out.push_back({px, w, "p" + std::to_string(out.size() + 1)});
    }
  }
  return out;
}

void ExpectNear(const CameraModel& got, const CameraModel& want, double centre_m, double deg,
                double focal_rel) {
  EXPECT_LT((got.Centre() - want.Centre()).norm(), centre_m);
  EXPECT_LT(RotationAngleDegrees(got.rotation, want.rotation), deg);
  EXPECT_LT(std::abs(got.intrinsics.fx / want.intrinsics.fx - 1), focal_rel);
  EXPECT_LT(std::abs(got.intrinsics.fy / want.intrinsics.fy - 1), focal_rel);
}

TEST(PointsSolver, PoseFromExactGroundPointsWithKnownIntrinsics) {
  const CameraModel truth = TrueCamera();
  auto points = Points(truth, false, 0);
  ASSERT_GE(points.size(), 20u);
  auto s = SolvePose(truth, points, {});
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  ExpectNear(s->calibration.camera, truth, 1e-6, 1e-6, 1e-12);
  EXPECT_LT(s->summary.final_rms_px, 1e-6);
  EXPECT_EQ(s->summary.termination, Termination::kConvergence);
  EXPECT_LT(s->quality.rms_ground_m, 1e-6);
  EXPECT_EQ(s->quality.points.size(), points.size());
}

TEST(PointsSolver, PoseWithDistortionUsesTheFullModel) {
  CameraModel truth = TrueCamera();
  truth.distortion = {DistortionModel::kOpenCv, -0.2, 0.05, 0.001, -0.0005, 0};
  auto points = Points(truth, true, 0);
  auto s = SolvePose(truth, points, {});
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  ExpectNear(s->calibration.camera, truth, 1e-6, 1e-6, 1e-12);
  EXPECT_LT(s->summary.final_rms_px, 1e-6);
}

TEST(PointsSolver, PoseWithNoiseIsClose) {
  const CameraModel truth = TrueCamera();
  auto s = SolvePose(truth, Points(truth, false, 1.0), {});
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  ExpectNear(s->calibration.camera, truth, 0.15, 0.3, 1e-12);
  EXPECT_GT(s->summary.final_rms_px, 0.3);
  EXPECT_LT(s->summary.final_rms_px, 2.0);
}

TEST(PointsSolver, RansacNamesTheOutliersAndIgnoresThem) {
  const CameraModel truth = TrueCamera();
  auto points = Points(truth, false, 0.5);
  points[3].pixel += Eigen::Vector2d(60, -25);
  points[11].pixel += Eigen::Vector2d(-40, 80);
  PointsOptions o;
  o.ransac = true;
  auto s = SolvePose(truth, points, o);
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_THAT(s->summary.rejected, ::testing::ElementsAre(3, 11));
  EXPECT_FALSE(s->quality.points[3].inlier);
  EXPECT_GT(s->quality.points[3].reprojection_px, 30);
  ExpectNear(s->calibration.camera, truth, 0.1, 0.2, 1e-12);
  EXPECT_LT(s->quality.rms_px, 1.5);  // over inliers only
  // Without RANSAC the outliers drag the fit.
  auto plain = SolvePose(truth, points, {});
  ASSERT_TRUE(plain.ok());
  EXPECT_GT(plain->summary.final_rms_px, 5);
}

TEST(PointsSolver, DltRecoversIntrinsicsAndPoseFromNonCoplanarPoints) {
  const CameraModel truth = TrueCamera(1100, 660, 340);
  auto points = Points(truth, true, 0);
  auto s = SolveDlt(truth.image_size, points, {});
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  ExpectNear(s->calibration.camera, truth, 1e-5, 1e-5, 1e-7);
  EXPECT_NEAR(s->calibration.camera.intrinsics.cx, 660, 1e-4);
  EXPECT_NEAR(s->calibration.camera.intrinsics.cy, 340, 1e-4);
  auto noisy = SolveDlt(truth.image_size, Points(truth, true, 0.5), {});
  ASSERT_TRUE(noisy.ok());
  ExpectNear(noisy->calibration.camera, truth, 1.0, 1.0, 0.05);
}

TEST(PointsSolver, DltRefusesCoplanarPoints) {
  const CameraModel truth = TrueCamera();
  auto s = SolveDlt(truth.image_size, Points(truth, false, 0), {});
  ASSERT_FALSE(s.ok());
  EXPECT_THAT(s.status().message(), HasSubstr("one plane"));
}

TEST(PointsSolver, GroundPointsGiveTheFocalLengthAndPose) {
  const CameraModel truth = TrueCamera(1250);
  auto s = SolveGroundFocal(truth.image_size, Points(truth, false, 0, 0.4), {});
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  ExpectNear(s->calibration.camera, truth, 1e-5, 1e-5, 1e-8);
  auto noisy = SolveGroundFocal(truth.image_size, Points(truth, false, 1.0), {});
  ASSERT_TRUE(noisy.ok());
  ExpectNear(noisy->calibration.camera, truth, 0.6, 0.6, 0.05);
}

TEST(PointsSolver, GroundFocalRefusesACameraLookingStraightDown) {
  CameraModel down;
  down.image_size = {1280, 720};
  down.intrinsics = {1000, 1000, 639.5, 359.5, 0};
  down.rotation << 1, 0, 0, 0, -1, 0, 0, 0, -1;  // optical axis along -Z
  down.translation = -down.rotation * Eigen::Vector3d(0, 0, 10);
  std::vector<Correspondence> points;
  for (double x : {-3.0, 0.0, 3.0}) {
    for (double y : {-2.0, 0.0, 2.0}) {
      Eigen::Vector3d w(x, y, 0);
      points.push_back({down.Project(w).value(), w, ""});
    }
  }
  auto s = SolveGroundFocal(down.image_size, points, {});
  ASSERT_FALSE(s.ok());
  EXPECT_THAT(s.status().message(), HasSubstr("straight at the ground"));
}

TEST(PointsSolver, SolvePointsPicksTheMethod) {
  const CameraModel truth = TrueCamera();
  auto flat = SolvePoints(truth.image_size, Points(truth, false, 0), nullptr, {});
  ASSERT_TRUE(flat.ok());
  EXPECT_THAT(flat->summary.message, HasSubstr("focal length"));
  auto solid = SolvePoints(truth.image_size, Points(truth, true, 0), nullptr, {});
  ASSERT_TRUE(solid.ok());
  EXPECT_THAT(solid->summary.message, HasSubstr("DLT"));
  auto known = SolvePoints(truth.image_size, Points(truth, true, 0), &truth, {});
  ASSERT_TRUE(known.ok());
  EXPECT_THAT(known->summary.message, HasSubstr("SQPnP"));
  auto wrong_size = SolvePoints({640, 480}, Points(truth, true, 0), &truth, {});
  ASSERT_FALSE(wrong_size.ok());
  EXPECT_THAT(wrong_size.status().message(), HasSubstr("1280x720"));
}

TEST(PointsSolver, TooFewOrNonFinitePointsAreRefused) {
  const CameraModel truth = TrueCamera();
  auto points = Points(truth, false, 0);
  points.resize(3);
  auto few = SolvePose(truth, points, {});
  ASSERT_FALSE(few.ok());
  EXPECT_THAT(few.status().message(), HasSubstr("at least 4"));
  auto more = Points(truth, true, 0);
  more[2].world.x() = std::nan("");
  auto bad = SolveDlt(truth.image_size, more, {});
  ASSERT_FALSE(bad.ok());
  EXPECT_THAT(bad.status().message(), HasSubstr("correspondence 3"));
  PointsOptions o;
  o.ransac_threshold_px = 0;
  std::string why;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_THAT(why, HasSubstr("ransac_threshold_px"));
}

// Found by tests/fuzz/fuzz_rest_api: 8 points at two heights, one pixel far off (u 7376), led
// the DLT's refinement to a negative focal length, which the solver reported as an internal error
// (the REST API's 500); it is the data's fault, said as such.
std::vector<Correspondence> OutlierLedPoints() {
  const double rows[8][5] = {{384.683, 481.884, 0, 0, 0}, {774.891, 365.561, 0, 0, 2},
                             {602.246, 417.87, 0, 4, 0},  {600.974, 316.384, 0, 4, 2},
                             {900.276, 417.87, 4, 0, 0},  {909.18, 316.384, 4, 0, 2},
                             {7376.04, 369.727, 4, 4, 0}, {740.323, 279.762, 4, 4, 2}};
  std::vector<Correspondence> points;
  for (const auto& r : rows) points.push_back({{r[0], r[1]}, {r[2], r[3], r[4]}, ""});
  return points;
}

TEST(PointsSolver, ARefinementEndingInAnInvalidCameraIsTheDatasFault) {
  auto solved = SolvePoints({1280, 720}, OutlierLedPoints(), nullptr, {});
  ASSERT_FALSE(solved.ok());
  EXPECT_EQ(solved.status().code(), StatusCode::kInvalidArgument);
  EXPECT_THAT(solved.status().message(), HasSubstr("no valid camera fits the points"));
  EXPECT_THAT(solved.status().message(), HasSubstr("focal lengths"));
}

TEST(PointsSolver, HomographyImportRecoversTheCamera) {
  const CameraModel truth = TrueCamera(900);
  // The exact image-to-ground homography of the true camera: H_gi = K [r1 r2 t]; invert.
  Eigen::Matrix3d g;
  g << truth.rotation.col(0), truth.rotation.col(1), truth.translation;
  Eigen::Matrix3d image_to_ground = (truth.K() * g).inverse();
  auto s = FromHomography(truth.image_size, image_to_ground, {});
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  ExpectNear(s->calibration.camera, truth, 1e-5, 1e-5, 1e-8);
  EXPECT_EQ(s->calibration.source, "homography");
  auto singular = FromHomography(truth.image_size, Eigen::Matrix3d::Zero(), {});
  ASSERT_FALSE(singular.ok());
  EXPECT_THAT(singular.status().message(), HasSubstr("singular"));
}

TEST(PointsSolver, KnownSegmentsAreCheckedInTheReport) {
  const CameraModel truth = TrueCamera();
  PointsOptions o;
  KnownSegment ground;
  ground.a_px = truth.Project({0, 5, 0}).value();
  ground.b_px = truth.Project({3, 5, 0}).value();
  ground.length_m = 3;
  ground.name = "kerb";
  KnownSegment pole;
  pole.a_px = truth.Project({1, 10, 0}).value();
  pole.b_px = truth.Project({1, 10, 2.5}).value();
  pole.length_m = 2.5;
  pole.vertical = true;
  o.segments = {ground, pole};
  auto s = SolvePose(truth, Points(truth, false, 0), o);
  ASSERT_TRUE(s.ok());
  ASSERT_EQ(s->quality.segments.size(), 2u);
  EXPECT_NEAR(s->quality.segments[0].measured_m, 3, 1e-6);
  EXPECT_NEAR(s->quality.segments[1].measured_m, 2.5, 1e-6);
  EXPECT_EQ(s->quality.segments[0].name, "kerb");
}

}  // namespace
}  // namespace campos::engine::calib
