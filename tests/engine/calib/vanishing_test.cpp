// Fast calibration from vanishing points: synthetic views of a grid of ground lines and vertical
// poles seen by a known camera, solved back, exactly and with pixel noise (fixed seeds).
#include "engine/calib/vanishing.hpp"

#include <cmath>
#include <ostream>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <Eigen/LU>
#include <Eigen/SVD>

#include "tests/support/matchers.hpp"

namespace campos::engine::calib {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;

constexpr int kWidth = 1280;
constexpr int kHeight = 720;
const Eigen::Vector2d kImageCentre((kWidth - 1) / 2.0, (kHeight - 1) / 2.0);

using ::campos::testing::IsNearPoint;

// The angle of the rotation between two rotations, degrees, accurate near zero:
// atan2(|vee(D - D^T)| / 2, (trace(D) - 1) / 2) with D = b a^T. (RotationAngleDegrees takes the
// acos of the second term, whose rounding near 1 alone is ~1.2e-6 degrees, too coarse for
// checking exact data to 1e-6 degrees.)
double AngleBetweenDegrees(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  const Eigen::Matrix3d d = b * a.transpose();
  const Eigen::Vector3d vee(d(2, 1) - d(1, 2), d(0, 2) - d(2, 0), d(1, 0) - d(0, 1));
  return std::atan2(vee.norm() / 2, (d.trace() - 1) / 2) * 180 / M_PI;
}

MATCHER_P2(IsNearRotation, expected, degrees,
           "is within " + ::testing::PrintToString(degrees) + " degrees of the expected rotation") {
  const double angle = AngleBetweenDegrees(arg, expected);
  *result_listener << "at " << angle << " degrees (RotationAngleDegrees "
                   << RotationAngleDegrees(arg, expected) << ")";
  return angle <= degrees;
}

bool HasWarning(const VanishingSolution& solution, const std::string& part) {
  for (const std::string& w : solution.summary.warnings) {
    if (w.find(part) != std::string::npos) return true;
  }
  return false;
}

CameraModel MakeCamera(const Eigen::Vector3d& centre, const Eigen::Vector3d& target, double focal,
                       const Eigen::Vector2d& principal_point = kImageCentre) {
  CameraModel camera;
  camera.image_size = cv::Size(kWidth, kHeight);
  camera.intrinsics.fx = focal;
  camera.intrinsics.fy = focal;
  camera.intrinsics.cx = principal_point.x();
  camera.intrinsics.cy = principal_point.y();
  camera.rotation = LookAtRotation(centre, target);
  camera.translation = -camera.rotation * centre;
  return camera;
}

// The usual test camera: 8 m up, looking down (about 22 degrees) at the grid, obliquely to both
// ground axes.
CameraModel DefaultCamera(const Eigen::Vector2d& principal_point = kImageCentre) {
  return MakeCamera({-14, -10, 8}, {2, 1.5, 0}, 1000, principal_point);
}

Eigen::Vector2d Pixel(const CameraModel& camera, const Eigen::Vector3d& world) {
  auto p = camera.Project(world);
  EXPECT_TRUE(p.ok()) << p.status().ToString();
  return p.ok() ? p.value() : Eigen::Vector2d::Zero();
}

LineSegmentPx Project(const CameraModel& camera, const Eigen::Vector3d& a,
                      const Eigen::Vector3d& b) {
  const Eigen::Vector2d pa = Pixel(camera, a);
  const Eigen::Vector2d pb = Pixel(camera, b);
  return {pa.x(), pa.y(), pb.x(), pb.y()};
}

struct ViewSpec {
  bool vertical = false;  // add vertical poles (three vanishing points)
  ScaleReferenceKind scale = ScaleReferenceKind::kSegment;
  WorldAxis reference_axis = WorldAxis::kX;
  double noise_px = 0;  // Gaussian noise on the x, y, z segments' end points, pixels
  unsigned seed = 1;
};

// Ground lines along X at y = -4, 1, 6, 11 (x from -4 to 14), along Y at x = -4, 2, 8, 14 (y
// from -4 to 14), spread over the image of the default camera, and poles of 3 m at the grid's
// corners. The reference: the x segment (0,0,0)-(4,0,0), the y segment (0,0,0)-(0,5,0) or the
// pole (6,6,0)-(6,6,3); or the camera height.
VanishingInput MakeView(const CameraModel& camera, const ViewSpec& spec) {
  VanishingInput in;
  in.image_size = camera.image_size;
  for (double y : {-4.0, 1.0, 6.0, 11.0}) {
    in.x_segments.push_back(Project(camera, {-4, y, 0}, {14, y, 0}));
  }
  for (double x : {-4.0, 2.0, 8.0, 14.0}) {
    in.y_segments.push_back(Project(camera, {x, -4, 0}, {x, 14, 0}));
  }
  if (spec.vertical) {
    for (auto [x, y] : {std::pair{-4.0, -4.0}, std::pair{14.0, -4.0}, std::pair{14.0, 14.0},
                        std::pair{-4.0, 14.0}}) {
      in.z_segments.push_back(Project(camera, {x, y, 0}, {x, y, 3}));
    }
  }
  in.origin_px = Pixel(camera, Eigen::Vector3d::Zero());
  in.scale = spec.scale;
  in.camera_height_m = camera.Centre().z();
  in.reference.axis = spec.reference_axis;
  switch (spec.reference_axis) {
    case WorldAxis::kX:
      in.reference.segment_px = Project(camera, {0, 0, 0}, {4, 0, 0});
      in.reference.length_m = 4;
      break;
    case WorldAxis::kY:
      in.reference.segment_px = Project(camera, {0, 0, 0}, {0, 5, 0});
      in.reference.length_m = 5;
      break;
    case WorldAxis::kZ:
      in.reference.segment_px = Project(camera, {6, 6, 0}, {6, 6, 3});
      in.reference.length_m = 3;
      break;
  }
  if (spec.noise_px > 0) {
    std::mt19937 rng(spec.seed);
    std::normal_distribution<double> noise(0, spec.noise_px);
    for (auto* set : {&in.x_segments, &in.y_segments, &in.z_segments}) {
      for (LineSegmentPx& s : *set) {
        for (double& c : s) c += noise(rng);
      }
    }
  }
  return in;
}

void ExpectRecovers(const CameraModel& truth, const VanishingSolution& solution, double focal_rel,
                    double degrees, double metres) {
  const CameraModel& got = solution.calibration.camera;
  EXPECT_NEAR(got.intrinsics.fx / truth.intrinsics.fx, 1.0, focal_rel);
  EXPECT_EQ(got.intrinsics.fx, got.intrinsics.fy);
  EXPECT_THAT(got.rotation, IsNearRotation(truth.rotation, degrees));
  EXPECT_THAT(got.Centre(), IsNearPoint(truth.Centre(), metres));
}

// The paper's method for three points: the principal point is the orthocentre whenever usable.
VanishingOptions Orthocentre() {
  VanishingOptions options;
  options.principal_point = PrincipalPointMode::kOrthocentre;
  return options;
}

Result<VanishingSolution> Solve(const VanishingInput& input, const VanishingOptions& options = {}) {
  return SolveFromVanishingPoints(input, options);
}

// --- Exact data.

TEST(VanishingTwoPoints, ExactDataRecoversTheCamera) {
  const CameraModel truth = DefaultCamera();
  auto r = Solve(MakeView(truth, {}));
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ExpectRecovers(truth, *r, 1e-6, 1e-6, 1e-6);
  const Calibration& c = r->calibration;
  EXPECT_EQ(c.source, "vanishing");
  EXPECT_EQ(c.camera.distortion.model, DistortionModel::kNone);
  EXPECT_EQ(c.camera.intrinsics.skew, 0);
  EXPECT_EQ(c.ground_z_m, 0);
  EXPECT_EQ(c.camera.image_size, cv::Size(kWidth, kHeight));
  EXPECT_EQ(Eigen::Vector2d(c.camera.intrinsics.cx, c.camera.intrinsics.cy), kImageCentre);
  EXPECT_FALSE(r->principal_point_estimated);
  EXPECT_EQ(r->summary.termination, Termination::kConvergence);
  EXPECT_THAT(r->summary.message, HasSubstr("vanishing points (x, y)"));
  EXPECT_LT(r->summary.final_rms_px, 1e-6);
  ASSERT_EQ(r->vanishing_points.size(), 2u);
}

TEST(VanishingThreePoints, ExactDataRecoversAnOffCentrePrincipalPoint) {
  const Eigen::Vector2d principal_point = kImageCentre + Eigen::Vector2d(45, -30);
  const CameraModel truth = DefaultCamera(principal_point);
  auto r = Solve(MakeView(truth, {.vertical = true}), Orthocentre());
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ExpectRecovers(truth, *r, 1e-6, 1e-6, 1e-6);
  const Intrinsics& k = r->calibration.camera.intrinsics;
  EXPECT_THAT(Eigen::Vector2d(k.cx, k.cy), IsNearPoint(principal_point, 1e-6));
  EXPECT_TRUE(r->principal_point_estimated);
  EXPECT_GT(r->principal_point_sigma_px.x(), 0);
  EXPECT_THAT(r->summary.message, HasSubstr("vanishing points (x, y, z)"));
  EXPECT_THAT(r->summary.message, HasSubstr("orthocentre"));
  EXPECT_EQ(r->vanishing_points.size(), 3u);
}

// The rotation the paper reports for a real camera (section 4.1; orthonormal to 3 decimals, made
// exactly so here) and its focal length, 3998.35 px; the image size and the camera's place are
// ours (the paper's translation has lost its scale): 20 m from the origin along the view.
TEST(VanishingPaper, RecoversThePapersCamera) {
  Eigen::Matrix3d paper;
  paper << 0.642, -0.766, 0.024, -0.222, -0.216, -0.951, 0.734, 0.605, -0.309;
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(paper, Eigen::ComputeFullU | Eigen::ComputeFullV);
  CameraModel truth;
  truth.image_size = cv::Size(2592, 1944);
  truth.intrinsics = {3998.3535, 3998.3535, (2592 - 1) / 2.0, (1944 - 1) / 2.0, 0};
  truth.rotation = svd.matrixU() * svd.matrixV().transpose();
  ASSERT_NEAR(truth.rotation.determinant(), 1.0, 1e-12);
  const Eigen::Vector3d centre = -20.0 * truth.rotation.row(2).transpose();
  truth.translation = -truth.rotation * centre;
  for (bool vertical : {false, true}) {
    SCOPED_TRACE(vertical);
    auto r =
        Solve(MakeView(truth, {.vertical = vertical, .scale = ScaleReferenceKind::kCameraHeight}));
    ASSERT_TRUE(r.ok()) << r.status().ToString();
    ExpectRecovers(truth, *r, 1e-6, 1e-6, 1e-6);
    EXPECT_NEAR(r->calibration.camera.Centre().z(), centre.z(), 1e-9);
  }
}

TEST(VanishingPoints, AreTheImagesOfTheWorldAxes) {
  const CameraModel truth = DefaultCamera(kImageCentre + Eigen::Vector2d(20, 10));
  auto r = Solve(MakeView(truth, {.vertical = true}));
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_EQ(r->vanishing_points.size(), 3u);
  for (int i = 0; i < 3; ++i) {
    const VanishingPoint& vp = r->vanishing_points[static_cast<std::size_t>(i)];
    EXPECT_EQ(vp.axis, static_cast<WorldAxis>(i));
    // The image of the direction e_i: K R e_i, homogeneous.
    const Eigen::Vector3d image = truth.K() * truth.rotation.col(i);
    ASSERT_TRUE(vp.finite);
    EXPECT_THAT(vp.pixel, IsNearPoint(Eigen::Vector2d(image.head<2>() / image.z()), 1e-6));
    EXPECT_NEAR(vp.homogeneous.norm(), 1.0, 1e-12);
    EXPECT_GE(vp.homogeneous.z(), 0);
    EXPECT_FALSE(vp.near_infinity);
    EXPECT_LT(vp.rms_residual_px, 1e-6);
    EXPECT_GT(vp.confidence, 0);
    EXPECT_LE(vp.confidence, 1);
    EXPECT_GT(vp.direction_sigma_deg, 0);
    EXPECT_NEAR(vp.confidence, 1 / (1 + std::pow(vp.direction_sigma_deg / 0.5, 2)), 1e-12);
  }
  EXPECT_EQ(r->vanishing_points[0].segments, 4);
  EXPECT_EQ(r->vanishing_points[1].segments, 4);
  EXPECT_EQ(r->vanishing_points[2].segments, 4);
}

// --- Noise.

TEST(VanishingNoise, TwoPointsWithOnePixelNoiseStayClose) {
  const CameraModel truth = DefaultCamera();
  for (unsigned seed : {1u, 2u, 3u}) {
    SCOPED_TRACE(seed);
    auto r = Solve(MakeView(truth, {.noise_px = 1.0, .seed = seed}));
    ASSERT_TRUE(r.ok()) << r.status().ToString();
    ExpectRecovers(truth, *r, 0.03, 1.0, 0.5);
    EXPECT_LT(std::abs(r->calibration.camera.intrinsics.fx - truth.intrinsics.fx),
              4 * r->focal_sigma_px);
    EXPECT_LE(r->summary.final_rms_px, r->summary.initial_rms_px + 1e-12);
    EXPECT_GT(r->summary.final_rms_px, 0.1);
    EXPECT_LT(r->summary.final_rms_px, 2.0);
    EXPECT_GT(r->focal_sigma_px, 0);
    for (const VanishingPoint& vp : r->vanishing_points) {
      EXPECT_GT(vp.confidence, 0);
      EXPECT_LT(vp.confidence, 1);
    }
  }
}

TEST(VanishingNoise, ThreePointsWithOnePixelNoiseStayClose) {
  const CameraModel truth = DefaultCamera(kImageCentre + Eigen::Vector2d(30, -20));
  for (unsigned seed : {4u, 5u, 6u}) {
    SCOPED_TRACE(seed);
    auto r =
        Solve(MakeView(truth, {.vertical = true, .noise_px = 1.0, .seed = seed}), Orthocentre());
    ASSERT_TRUE(r.ok()) << r.status().ToString();
    ASSERT_TRUE(r->principal_point_estimated);
    ExpectRecovers(truth, *r, 0.04, 3.0, 0.5);
    // The errors agree with the uncertainty the solver reports.
    const Intrinsics& k = r->calibration.camera.intrinsics;
    EXPECT_LT(std::abs(k.fx - truth.intrinsics.fx), 4 * r->focal_sigma_px);
    EXPECT_LT(std::abs(k.cx - truth.intrinsics.cx), 4 * r->principal_point_sigma_px.x());
    EXPECT_LT(std::abs(k.cy - truth.intrinsics.cy), 4 * r->principal_point_sigma_px.y());
  }
}

TEST(VanishingNoise, RefinementLowersTheEndPointResidual) {
  const CameraModel truth = DefaultCamera();
  // The same model with and without refinement: the orthocentre (independent points), and the
  // image centre (the joint fit of f and R).
  for (PrincipalPointMode mode :
       {PrincipalPointMode::kOrthocentre, PrincipalPointMode::kImageCentre}) {
    SCOPED_TRACE(PrincipalPointModeName(mode));
    const VanishingInput in = MakeView(truth, {.vertical = true, .noise_px = 2.0, .seed = 9});
    VanishingOptions options;
    options.principal_point = mode;
    VanishingOptions algebraic = options;
    algebraic.refine = false;
    auto plain = Solve(in, algebraic);
    auto refined = Solve(in, options);
    ASSERT_TRUE(plain.ok()) << plain.status().ToString();
    ASSERT_TRUE(refined.ok()) << refined.status().ToString();
    EXPECT_EQ(plain->principal_point_estimated, refined->principal_point_estimated);
    EXPECT_EQ(plain->summary.iterations, 0);
    EXPECT_GT(refined->summary.iterations, 0);
    EXPECT_THAT(plain->summary.message, HasSubstr("refinement off"));
    EXPECT_LT(refined->summary.final_rms_px, plain->summary.final_rms_px);
    ExpectRecovers(truth, *refined, 0.05, 3.0, 1.0);
  }
}

TEST(VanishingNoise, MoreNoiseLowersTheConfidence) {
  const CameraModel truth = DefaultCamera();
  auto low = Solve(MakeView(truth, {.noise_px = 0.5, .seed = 11}));
  auto high = Solve(MakeView(truth, {.noise_px = 4.0, .seed = 11}));
  ASSERT_TRUE(low.ok()) << low.status().ToString();
  ASSERT_TRUE(high.ok()) << high.status().ToString();
  for (std::size_t i = 0; i < 2; ++i) {
    EXPECT_GT(low->vanishing_points[i].confidence, high->vanishing_points[i].confidence);
  }
  EXPECT_LT(low->focal_sigma_px, high->focal_sigma_px);
}

// --- Signs.

TEST(VanishingSigns, XFollowsTheFirstXSegment) {
  const CameraModel truth = DefaultCamera();
  for (bool vertical : {false, true}) {
    SCOPED_TRACE(vertical);
    VanishingInput in = MakeView(truth, {.vertical = vertical});
    LineSegmentPx& first = in.x_segments.front();
    first = {first[2], first[3], first[0], first[1]};
    auto r = Solve(in);
    ASSERT_TRUE(r.ok()) << r.status().ToString();
    const CameraModel& got = r->calibration.camera;
    // World X and Y flip (a half turn about Z); Z still points up, the camera stays above the
    // ground, at (-x, -y, z).
    EXPECT_THAT(Eigen::Vector3d(got.rotation.col(0)), IsNearPoint(-truth.rotation.col(0), 1e-9));
    EXPECT_THAT(Eigen::Vector3d(got.rotation.col(1)), IsNearPoint(-truth.rotation.col(1), 1e-9));
    EXPECT_THAT(Eigen::Vector3d(got.rotation.col(2)), IsNearPoint(truth.rotation.col(2), 1e-9));
    const Eigen::Vector3d c = truth.Centre();
    EXPECT_THAT(got.Centre(), IsNearPoint(Eigen::Vector3d(-c.x(), -c.y(), c.z()), 1e-6));
    EXPECT_GT(got.Centre().z(), 0);
    // The first y segment now points along -Y.
    EXPECT_TRUE(HasWarning(*r, "first y segment points along -Y"));
  }
}

TEST(VanishingSigns, YSegmentsAgainstYAreOnlyAWarning) {
  const CameraModel truth = DefaultCamera();
  VanishingInput in = MakeView(truth, {});
  for (LineSegmentPx& s : in.y_segments) s = {s[2], s[3], s[0], s[1]};
  auto r = Solve(in);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ExpectRecovers(truth, *r, 1e-6, 1e-6, 1e-6);
  EXPECT_TRUE(HasWarning(*r, "first y segment points along -Y"));
  auto plain = Solve(MakeView(truth, {}));
  ASSERT_TRUE(plain.ok());
  EXPECT_FALSE(HasWarning(*plain, "points along -Y"));
}

TEST(VanishingSigns, ZPointsUpWhicheverWayTheVerticalSegmentsRun) {
  const CameraModel truth = DefaultCamera();
  VanishingInput in = MakeView(truth, {.vertical = true});
  for (LineSegmentPx& s : in.z_segments) s = {s[2], s[3], s[0], s[1]};
  auto r = Solve(in);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ExpectRecovers(truth, *r, 1e-6, 1e-6, 1e-6);
  EXPECT_GT(r->calibration.camera.Centre().z(), 0);
}

// --- Scale references.

struct ScaleCase {
  const char* name;
  ScaleReferenceKind scale;
  WorldAxis axis;
  bool vertical;
};

void PrintTo(const ScaleCase& c, std::ostream* os) { *os << c.name; }

class VanishingScale : public ::testing::TestWithParam<ScaleCase> {};

TEST_P(VanishingScale, RecoversTheCameraCentre) {
  const ScaleCase& c = GetParam();
  const Eigen::Vector2d principal_point =
      c.vertical ? Eigen::Vector2d(kImageCentre + Eigen::Vector2d(-25, 15)) : kImageCentre;
  const CameraModel truth = DefaultCamera(principal_point);
  // (-25, 15) px off the centre is within the noise the default centre test allows for, so
  // the paper's orthocentre is asked for.
  auto r =
      Solve(MakeView(truth, {.vertical = c.vertical, .scale = c.scale, .reference_axis = c.axis}),
            Orthocentre());
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ExpectRecovers(truth, *r, 1e-6, 1e-6, 1e-6);
  EXPECT_FALSE(HasWarning(*r, "reference segment does not run"));
  EXPECT_THAT(r->summary.message,
              HasSubstr(c.scale == ScaleReferenceKind::kSegment ? "segment" : "camera height"));
}

INSTANTIATE_TEST_SUITE_P(
    VanishingReferences, VanishingScale,
    ::testing::Values(ScaleCase{"GroundX2", ScaleReferenceKind::kSegment, WorldAxis::kX, false},
                      ScaleCase{"GroundY2", ScaleReferenceKind::kSegment, WorldAxis::kY, false},
                      ScaleCase{"Vertical2", ScaleReferenceKind::kSegment, WorldAxis::kZ, false},
                      ScaleCase{"Height2", ScaleReferenceKind::kCameraHeight, WorldAxis::kX, false},
                      ScaleCase{"GroundX3", ScaleReferenceKind::kSegment, WorldAxis::kX, true},
                      ScaleCase{"GroundY3", ScaleReferenceKind::kSegment, WorldAxis::kY, true},
                      ScaleCase{"Vertical3", ScaleReferenceKind::kSegment, WorldAxis::kZ, true},
                      ScaleCase{"Height3", ScaleReferenceKind::kCameraHeight, WorldAxis::kX, true}),
    [](const ::testing::TestParamInfo<ScaleCase>& param_info) {
      return std::string(param_info.param.name);
    });

TEST(VanishingScaleCheck, AReferenceOffItsAxisIsAWarning) {
  const CameraModel truth = DefaultCamera();
  VanishingInput in = MakeView(truth, {});
  in.reference.axis = WorldAxis::kY;  // the segment runs along X
  auto r = Solve(in);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ExpectRecovers(truth, *r, 1e-6, 1e-6, 1e-6);  // the length alone fixes the scale
  EXPECT_TRUE(HasWarning(*r, "reference segment does not run towards the y vanishing point"));
}

// --- Quality report.

TEST(VanishingQuality, MeasuresTheReferenceExactly) {
  const CameraModel truth = DefaultCamera();
  auto r = Solve(MakeView(truth, {.vertical = true, .reference_axis = WorldAxis::kZ}));
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  const QualityReport& q = r->quality;
  ASSERT_EQ(q.segments.size(), 1u);
  EXPECT_EQ(q.segments[0].name, "reference");
  EXPECT_NEAR(q.segments[0].measured_m, 3.0, 1e-9);
  EXPECT_NEAR(q.segments[0].error_m, 0.0, 1e-9);
  ASSERT_EQ(q.points.size(), 1u);
  EXPECT_EQ(q.points[0].name, "origin");
  EXPECT_NEAR(q.points[0].reprojection_px, 0.0, 1e-9);
  EXPECT_EQ(q.grid.columns, 16);
  EXPECT_FALSE(q.grid.metres.empty());
  // A segment the solver did not use, measured through the solution.
  auto other = MeasureSegment(
      r->calibration, {Pixel(truth, {-2, -3, 0}), Pixel(truth, {6, 6, 0}), 0, false, "diagonal"});
  ASSERT_TRUE(other.ok()) << other.status().ToString();
  EXPECT_NEAR(other.value(), std::hypot(8.0, 9.0), 1e-6);
}

TEST(VanishingQuality, CameraHeightHasNoKnownSegment) {
  auto r = Solve(MakeView(DefaultCamera(), {.scale = ScaleReferenceKind::kCameraHeight}));
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_TRUE(r->quality.segments.empty());
  EXPECT_EQ(r->quality.points.size(), 1u);
}

// --- Fallbacks and warnings.

TEST(VanishingThreePoints, HorizontalCameraFallsBackToTheImageCentre) {
  // Looking horizontally: the poles are parallel in the image.
  const CameraModel truth = MakeCamera({-14, -10, 1.5}, {2, 1.5, 1.5}, 900);
  VanishingInput in;
  in.image_size = truth.image_size;
  // The camera at 1.5 m looks level, so the ground lies in the lower half of the image.
  for (double y : {-2.0, 1.0, 4.0}) in.x_segments.push_back(Project(truth, {-2, y, 0}, {6, y, 0}));
  for (double x : {-2.0, 2.0, 6.0}) in.y_segments.push_back(Project(truth, {x, -3, 0}, {x, 6, 0}));
  for (double x : {-2.0, 3.0, 6.0}) in.z_segments.push_back(Project(truth, {x, 5, 0}, {x, 5, 3}));
  in.origin_px = Pixel(truth, Eigen::Vector3d::Zero());
  in.scale = ScaleReferenceKind::kCameraHeight;
  in.camera_height_m = 1.5;
  auto r = Solve(in);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ExpectRecovers(truth, *r, 1e-6, 1e-6, 1e-6);
  EXPECT_FALSE(r->principal_point_estimated);
  EXPECT_TRUE(r->vanishing_points[2].near_infinity);
  EXPECT_TRUE(HasWarning(*r, "the image centre is used"));
  EXPECT_TRUE(HasWarning(*r, "z vanishing point is near infinity"));
}

TEST(VanishingThreePoints, ParallelXLinesAreSolvedWithTheVerticalPoint) {
  // As in VanishingErrors.ParallelXLinesPutTheirPointAtInfinity, with poles: f comes from the
  // y and z points, and the x lines still fix R's first column.
  const CameraModel truth = MakeCamera({1, -12, 7}, {1, 3, 0}, 1000);
  auto r = Solve(MakeView(truth, {.vertical = true}));
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ExpectRecovers(truth, *r, 1e-6, 1e-6, 1e-6);
  EXPECT_TRUE(r->vanishing_points[0].near_infinity);
  EXPECT_FALSE(r->principal_point_estimated);
  EXPECT_TRUE(HasWarning(*r, "x vanishing point is near infinity"));
}

TEST(VanishingThreePoints, FarOrthocentreFallsBackToTheImageCentre) {
  const CameraModel truth = DefaultCamera(kImageCentre + Eigen::Vector2d(400, 0));
  auto r = Solve(MakeView(truth, {.vertical = true}));
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_FALSE(r->principal_point_estimated);
  EXPECT_TRUE(HasWarning(*r, "orthocentre of the vanishing points lies far from the image centre"));
  const Intrinsics& k = r->calibration.camera.intrinsics;
  EXPECT_EQ(Eigen::Vector2d(k.cx, k.cy), kImageCentre);
}

TEST(VanishingThreePoints, TheImageCentreModeKeepsTheCentre) {
  const CameraModel truth = DefaultCamera();
  VanishingOptions options;
  options.principal_point = PrincipalPointMode::kImageCentre;
  auto r = Solve(MakeView(truth, {.vertical = true}), options);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ExpectRecovers(truth, *r, 1e-6, 1e-6, 1e-6);
  EXPECT_FALSE(r->principal_point_estimated);
  EXPECT_EQ(r->principal_point_sigma_px, Eigen::Vector2d::Zero());
}

TEST(VanishingThreePoints, TheCentreTestKeepsAnOffCentrePrincipalPoint) {
  const Eigen::Vector2d principal_point = kImageCentre + Eigen::Vector2d(45, -30);
  const CameraModel truth = DefaultCamera(principal_point);
  VanishingOptions options;
  options.principal_point = PrincipalPointMode::kOrthocentreIfSignificant;
  auto r = Solve(MakeView(truth, {.vertical = true}), options);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ExpectRecovers(truth, *r, 1e-6, 1e-6, 1e-6);
  EXPECT_TRUE(r->principal_point_estimated);
  EXPECT_THAT(r->summary.message, HasSubstr("centre test"));
}

TEST(VanishingThreePoints, TheCentreTestKeepsTheCentreWhenTheNoiseExplainsTheDifference) {
  const CameraModel truth = DefaultCamera();
  VanishingOptions options;
  options.principal_point = PrincipalPointMode::kOrthocentreIfSignificant;
  int centred = 0;
  for (unsigned seed = 1; seed <= 10; ++seed) {
    auto r = Solve(MakeView(truth, {.vertical = true, .noise_px = 1.0, .seed = seed}), options);
    ASSERT_TRUE(r.ok()) << r.status().ToString();
    if (!r->principal_point_estimated) {
      ++centred;
      // The joint fit over all three sets, principal point fixed.
      ExpectRecovers(truth, *r, 0.03, 1.0, 0.5);
    }
  }
  EXPECT_GE(centred, 8);  // 99 % of the time in expectation
}

TEST(VanishingWarnings, FewAndShortSegments) {
  const CameraModel truth = DefaultCamera();
  VanishingInput in = MakeView(truth, {});
  in.y_segments.resize(2);
  in.x_segments.push_back(Project(truth, {1, 1, 0}, {1.3, 1, 0}));  // about 20 px
  auto r = Solve(in);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_TRUE(HasWarning(*r, "only 2 y segments"));
  EXPECT_TRUE(HasWarning(*r, "x segment 4 is short"));
}

TEST(VanishingWarnings, AStraySegmentShowsInTheResidual) {
  const CameraModel truth = DefaultCamera();
  VanishingInput in = MakeView(truth, {});
  in.x_segments.push_back(Project(truth, {0, -2, 0}, {5, 1, 0}));  // not along X
  auto r = Solve(in);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_GT(r->vanishing_points[0].rms_residual_px, 2.0);
  EXPECT_TRUE(HasWarning(*r, "the x segments do not meet well in one point"));
}

// --- Errors.

TEST(VanishingErrors, ParallelXLinesPutTheirPointAtInfinity) {
  // The view direction lies in the Y-Z plane: lines along X are parallel in the image.
  const CameraModel truth = MakeCamera({1, -12, 7}, {1, 3, 0}, 1000);
  auto r = Solve(MakeView(truth, {}));
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  EXPECT_THAT(r.status().message(), AllOf(HasSubstr("the x lines are nearly parallel in the image"),
                                          HasSubstr("vanishing point is at infinity"),
                                          HasSubstr("the focal length cannot be found")));
}

TEST(VanishingErrors, NonOrthogonalDirectionsGiveNoFocalLength) {
  // "x" and "y" lines 22 degrees apart, both to the camera's right: f^2 < 0.
  const CameraModel truth = MakeCamera({-15, 0, 8}, {0, 0, 0}, 1000);
  VanishingInput in;
  in.image_size = truth.image_size;
  const Eigen::Vector3d dx(1, 0.4, 0);
  const Eigen::Vector3d dy(1, 0.8, 0);
  for (double o : {-3.0, 0.0, 3.0}) {
    const Eigen::Vector3d start(-2, o, 0);
    in.x_segments.push_back(Project(truth, start, start + 5 * dx));
    in.y_segments.push_back(Project(truth, start, start + 5 * dy));
  }
  in.origin_px = Pixel(truth, Eigen::Vector3d::Zero());
  in.scale = ScaleReferenceKind::kCameraHeight;
  in.camera_height_m = 8;
  auto r = Solve(in);
  ASSERT_FALSE(r.ok());
  EXPECT_THAT(r.status().message(),
              AllOf(HasSubstr("f^2"), HasSubstr("<= 0"), HasSubstr("not orthogonal")));
}

TEST(VanishingErrors, FewerThanTwoSegmentsNameTheAxis) {
  const CameraModel truth = DefaultCamera();
  {
    VanishingInput in = MakeView(truth, {});
    in.x_segments.resize(1);
    auto r = Solve(in);
    ASSERT_FALSE(r.ok());
    EXPECT_THAT(r.status().message(), AllOf(HasSubstr("1 x segment"), HasSubstr("at least 2")));
  }
  {
    VanishingInput in = MakeView(truth, {});
    in.y_segments.clear();
    auto r = Solve(in);
    ASSERT_FALSE(r.ok());
    EXPECT_THAT(r.status().message(), AllOf(HasSubstr("0 y segments"), HasSubstr("at least 2")));
  }
  {
    VanishingInput in = MakeView(truth, {.vertical = true});
    in.z_segments.resize(1);
    auto r = Solve(in);
    ASSERT_FALSE(r.ok());
    EXPECT_THAT(r.status().message(), AllOf(HasSubstr("1 z segment"), HasSubstr("or none")));
  }
}

TEST(VanishingErrors, ZeroLengthSegment) {
  VanishingInput in = MakeView(DefaultCamera(), {});
  in.y_segments[1] = {500, 400, 500, 400};
  auto r = Solve(in);
  ASSERT_FALSE(r.ok());
  EXPECT_THAT(r.status().message(), AllOf(HasSubstr("y segment 1"), HasSubstr("zero length")));
}

TEST(VanishingErrors, NonFiniteCoordinates) {
  VanishingInput in = MakeView(DefaultCamera(), {});
  in.x_segments[0][2] = std::nan("");
  auto r = Solve(in);
  ASSERT_FALSE(r.ok());
  EXPECT_THAT(r.status().message(), HasSubstr("not a finite number"));
}

TEST(VanishingErrors, CollinearSegments) {
  const CameraModel truth = DefaultCamera();
  VanishingInput in = MakeView(truth, {});
  in.x_segments = {Project(truth, {-2, 0, 0}, {1, 0, 0}), Project(truth, {2, 0, 0}, {6, 0, 0})};
  auto r = Solve(in);
  ASSERT_FALSE(r.ok());
  EXPECT_THAT(r.status().message(), HasSubstr("x segments all lie on one image line"));
}

TEST(VanishingErrors, ReferenceAboveTheHorizon) {
  const CameraModel truth = DefaultCamera();
  VanishingInput in = MakeView(truth, {});
  // A point on the horizon: far along the view direction, level with the ground.
  const Eigen::Vector3d forward = truth.rotation.row(2).transpose();
  const Eigen::Vector2d horizon =
      Pixel(truth, truth.Centre() + 1e6 * Eigen::Vector3d(forward.x(), forward.y(), 0));
  in.reference.segment_px = {horizon.x() - 100, horizon.y() - 50, horizon.x() + 100,
                             horizon.y() - 60};
  auto r = Solve(in);
  ASSERT_FALSE(r.ok());
  EXPECT_THAT(r.status().message(),
              AllOf(HasSubstr("reference segment's first end"), HasSubstr("above the horizon")));

  // A vertical reference whose foot is above the horizon.
  in.reference.axis = WorldAxis::kZ;
  auto v = Solve(in);
  ASSERT_FALSE(v.ok());
  EXPECT_THAT(v.status().message(), HasSubstr("above the horizon"));
}

TEST(VanishingErrors, VerticalReferenceMustGoUp) {
  const CameraModel truth = DefaultCamera();
  VanishingInput in = MakeView(truth, {.reference_axis = WorldAxis::kZ});
  LineSegmentPx& s = in.reference.segment_px;
  // Second end below the first in the image: not above it in the world.
  s = {s[0], s[1], s[0], s[1] + 50};
  auto r = Solve(in);
  ASSERT_FALSE(r.ok());
  EXPECT_THAT(r.status().message(), HasSubstr("is not above its first end"));
}

TEST(VanishingErrors, InvalidScale) {
  VanishingInput in = MakeView(DefaultCamera(), {});
  in.reference.length_m = 0;
  auto r = Solve(in);
  ASSERT_FALSE(r.ok());
  EXPECT_THAT(r.status().message(), HasSubstr("reference segment's length"));
  in.scale = ScaleReferenceKind::kCameraHeight;
  in.camera_height_m = -3;
  auto h = Solve(in);
  ASSERT_FALSE(h.ok());
  EXPECT_THAT(h.status().message(), HasSubstr("camera height must be a positive"));
}

TEST(VanishingErrors, InvalidImageSize) {
  VanishingInput in = MakeView(DefaultCamera(), {});
  in.image_size = cv::Size(0, 720);
  auto r = Solve(in);
  ASSERT_FALSE(r.ok());
  EXPECT_THAT(r.status().message(), HasSubstr("image size"));
}

TEST(VanishingErrors, InvalidOptions) {
  const VanishingInput in = MakeView(DefaultCamera(), {});
  VanishingOptions options;
  options.max_iterations = 0;
  auto r = Solve(in, options);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  EXPECT_THAT(r.status().message(),
              AllOf(HasSubstr("invalid vanishing options"), HasSubstr("max_iterations")));
}

// --- Options.

TEST(VanishingOptionsTest, DefaultsAreValid) {
  std::string error;
  EXPECT_TRUE(VanishingOptions().IsValid(&error)) << error;
}

TEST(VanishingOptionsTest, EachInvalidFieldIsNamed) {
  struct Case {
    const char* field;
    void (*spoil)(VanishingOptions*);
  };
  const Case cases[] = {
      {"max_iterations", [](VanishingOptions* o) { o->max_iterations = 0; }},
      {"function_tolerance", [](VanishingOptions* o) { o->function_tolerance = 0; }},
      {"min_segment_length_px", [](VanishingOptions* o) { o->min_segment_length_px = -1; }},
      {"short_segment_length_px", [](VanishingOptions* o) { o->short_segment_length_px = 0.5; }},
      {"recommended_segments", [](VanishingOptions* o) { o->recommended_segments = 1; }},
      {"pixel_noise_px", [](VanishingOptions* o) { o->pixel_noise_px = 0; }},
      {"max_residual_px", [](VanishingOptions* o) { o->max_residual_px = std::nan(""); }},
      {"far_vanishing_point_diagonals",
       [](VanishingOptions* o) { o->far_vanishing_point_diagonals = 0; }},
      {"max_vanishing_point_diagonals",
       [](VanishingOptions* o) { o->max_vanishing_point_diagonals = 5; }},
      {"principal_point_test_chi2", [](VanishingOptions* o) { o->principal_point_test_chi2 = 0; }},
      {"max_principal_point_offset",
       [](VanishingOptions* o) { o->max_principal_point_offset = 0.6; }},
      {"warn_focal_uncertainty", [](VanishingOptions* o) { o->warn_focal_uncertainty = -1; }},
      {"confidence_angle_deg", [](VanishingOptions* o) { o->confidence_angle_deg = 0; }},
      {"quality_grid_columns", [](VanishingOptions* o) { o->quality_grid_columns = 0; }},
  };
  for (const Case& c : cases) {
    VanishingOptions options;
    c.spoil(&options);
    std::string error;
    EXPECT_FALSE(options.IsValid(&error)) << c.field;
    EXPECT_THAT(error, HasSubstr(c.field));
  }
}

TEST(VanishingNames, AxesAndModes) {
  EXPECT_STREQ(WorldAxisName(WorldAxis::kX), "x");
  EXPECT_STREQ(WorldAxisName(WorldAxis::kY), "y");
  EXPECT_STREQ(WorldAxisName(WorldAxis::kZ), "z");
  EXPECT_STREQ(PrincipalPointModeName(PrincipalPointMode::kImageCentre), "image_centre");
  EXPECT_STREQ(PrincipalPointModeName(PrincipalPointMode::kOrthocentre), "orthocentre");
  EXPECT_STREQ(PrincipalPointModeName(PrincipalPointMode::kOrthocentreIfSignificant),
               "orthocentre_if_significant");
}

TEST(VanishingTestSupport, AngleMatchesRotationAngleDegreesAwayFromZero) {
  const Eigen::Matrix3d a = RotationX(0.2) * RotationZ(-0.7);
  for (double angle : {1e-3, 0.05, 0.5, 2.0, 3.0}) {
    const Eigen::Matrix3d b =
        RotationFromRodrigues(Eigen::Vector3d(1, -2, 0.5).normalized() * angle) * a;
    EXPECT_NEAR(AngleBetweenDegrees(a, b), angle * 180 / M_PI, 1e-9);
    EXPECT_NEAR(AngleBetweenDegrees(a, b), RotationAngleDegrees(a, b), 1e-6);
  }
}

}  // namespace
}  // namespace campos::engine::calib
