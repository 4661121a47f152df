// Chessboard calibration: OpenCV's sample photos reproduce the sample's published result
// (left_intrinsics.yml), synthetic boards rendered through a known camera give that camera back,
// and the failure cases (no board, too few views, bad images, bad options) say what is wrong.
#include "engine/calib/chessboard.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "engine/calib/import.hpp"
#include "tests/support/test_paths.hpp"

namespace campos::engine::calib {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;
using ::testing::IsEmpty;

const std::string kDir = campos::testing::TestDataDir() + "/calib/chessboard/";
const int kPhotoNumbers[] = {1, 2, 3, 4, 5, 6, 7, 8, 9, 11, 12, 13, 14};  // no left10.jpg

std::vector<cv::Mat> LoadPhotos() {
  std::vector<cv::Mat> images;
  for (int n : kPhotoNumbers) {
    char name[32];
    std::snprintf(name, sizeof(name), "left%02d.jpg", n);
    cv::Mat image = cv::imread(kDir + name, cv::IMREAD_COLOR);  // as the sample reads them
    EXPECT_FALSE(image.empty()) << "cannot read " << kDir + name;
    images.push_back(image);
  }
  return images;
}

std::string ReadText(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  EXPECT_NE(f, nullptr) << path;
  std::string text;
  if (f == nullptr) return text;
  char buffer[4096];
  size_t n = 0;
  while ((n = std::fread(buffer, 1, sizeof(buffer), f)) > 0) text.append(buffer, n);
  std::fclose(f);
  return text;
}

// The 13 photos are calibrated once for every test of the suite.
class ChessboardPhotos : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    photos_ = new std::vector<cv::Mat>(LoadPhotos());
    solution_ = new Result<ChessboardSolution>(CalibrateChessboard(*photos_));
  }
  static void TearDownTestSuite() {
    delete solution_;
    delete photos_;
    solution_ = nullptr;
    photos_ = nullptr;
  }
  static std::vector<cv::Mat>* photos_;
  static Result<ChessboardSolution>* solution_;
};
std::vector<cv::Mat>* ChessboardPhotos::photos_ = nullptr;
Result<ChessboardSolution>* ChessboardPhotos::solution_ = nullptr;

TEST_F(ChessboardPhotos, ReproducesOpenCvSampleResult) {
  ASSERT_TRUE(solution_->ok()) << solution_->status().message();
  const ChessboardSolution& s = solution_->value();
  OpenCvImportOptions options;
  options.intrinsics_name = "left_intrinsics.yml";
  auto reference = ImportOpenCv(ReadText(kDir + "left_intrinsics.yml"), "", options);
  ASSERT_TRUE(reference.ok()) << reference.status().message();
  const Intrinsics& want = reference->camera.intrinsics;
  const Intrinsics& got = s.calibration.camera.intrinsics;
  const double reference_rms = 3.9259098975581364e-01;  // avg_reprojection_error

  const double fx_rel = std::abs(got.fx - want.fx) / want.fx;
  const double fy_rel = std::abs(got.fy - want.fy) / want.fy;
  const double rms_delta = std::abs(s.summary.final_rms_px - reference_rms);
  std::printf(
      "[ measure  ] chessboard fx %.6f (ref %.6f, rel %.2e), fy %.6f (rel %.2e), "
      "cx %.4f (ref %.4f), cy %.4f (ref %.4f), RMS %.6f px (ref %.6f, delta %.2e)\n",
      got.fx, want.fx, fx_rel, got.fy, fy_rel, got.cx, want.cx, got.cy, want.cy,
      s.summary.final_rms_px, reference_rms, rms_delta);
  RecordProperty("fx_relative_delta", std::to_string(fx_rel));
  RecordProperty("rms_delta_px", std::to_string(rms_delta));
  EXPECT_LT(fx_rel, 1e-3);
  EXPECT_LT(fy_rel, 1e-3);
  EXPECT_LT(rms_delta, 1e-3);
  EXPECT_DOUBLE_EQ(got.fx, got.fy);  // aspect fixed at 1
  EXPECT_NEAR(got.cx, want.cx, 0.5);
  EXPECT_NEAR(got.cy, want.cy, 0.5);
  const Distortion& d = s.calibration.camera.distortion;
  EXPECT_EQ(d.model, DistortionModel::kOpenCv);
  EXPECT_NEAR(d.k1, reference->camera.distortion.k1, 5e-3);
  EXPECT_NEAR(d.k2, reference->camera.distortion.k2, 5e-2);
  EXPECT_NEAR(d.k3, reference->camera.distortion.k3, 1e-1);

  EXPECT_EQ(s.calibration.camera.image_size, cv::Size(640, 480));
  EXPECT_EQ(s.calibration.source, "chessboard");
  EXPECT_THAT(s.images_without_board, IsEmpty());
  EXPECT_THAT(s.summary.warnings, IsEmpty());
  EXPECT_THAT(s.summary.message, HasSubstr("13 of 13"));
  EXPECT_EQ(s.summary.termination, Termination::kConvergence);
}

TEST_F(ChessboardPhotos, PerViewErrorsAndPosesMatchTheSample) {
  ASSERT_TRUE(solution_->ok()) << solution_->status().message();
  const ChessboardSolution& s = solution_->value();
  // per_view_reprojection_errors and the first rows of extrinsic_parameters of the reference.
  const double reference_per_view[] = {
      0.192965463, 1.18204820,  0.173180386, 0.193417311, 0.159574091, 0.179683909, 0.230989486,
      0.241952404, 0.296267658, 0.167184874, 0.202002615, 0.381039530, 0.174401343};
  ASSERT_EQ(s.views.size(), 13u);
  double sum_sq = 0;
  double worst = 0;
  for (size_t v = 0; v < s.views.size(); ++v) {
    EXPECT_EQ(s.views[v].image_index, static_cast<int>(v));
    EXPECT_NEAR(s.views[v].rms_px, reference_per_view[v], 5e-3) << "view " << v;
    worst = std::max(worst, std::abs(s.views[v].rms_px - reference_per_view[v]));
    sum_sq += s.views[v].rms_px * s.views[v].rms_px * 54;
  }
  std::printf("[ measure  ] chessboard per-view RMS: max delta %.2e px\n", worst);
  // The total is the RMS over all corners.
  EXPECT_NEAR(std::sqrt(sum_sq / (13 * 54)), s.summary.final_rms_px, 1e-9);

  // View 0's pose (rvec, tvec in metres: square 0.025 m) is the calibration's pose.
  const Eigen::Vector3d rvec(1.6866673097722978e-01, 2.7567195383689680e-01,
                             1.3463666677617407e-02);
  const Eigen::Vector3d tvec(-7.5217911266918208e-02, -1.0895943925991841e-01,
                             3.9970206949907272e-01);
  const CameraModel& cam = s.calibration.camera;
  EXPECT_LT(RotationAngleDegrees(cam.rotation, RotationFromRodrigues(rvec)), 0.05);
  EXPECT_LT((cam.translation - tvec).norm(), 1e-3);
  EXPECT_TRUE(cam.rotation.isApprox(s.views[0].rotation));
}

TEST_F(ChessboardPhotos, ImagesWithoutABoardAreSkippedAndNamed) {
  std::vector<cv::Mat> images = *photos_;
  images.insert(images.begin() + 2, cv::Mat(480, 640, CV_8UC3, cv::Scalar(128, 128, 128)));
  cv::Mat cropped = images[5].clone();  // half the board cut away
  cropped(cv::Rect(0, 0, 640, 240)).setTo(cv::Scalar(255, 255, 255));
  cropped(cv::Rect(0, 0, 320, 480)).setTo(cv::Scalar(255, 255, 255));
  images.push_back(cropped);
  auto r = CalibrateChessboard(images);
  ASSERT_TRUE(r.ok()) << r.status().message();
  EXPECT_THAT(r->images_without_board, ElementsAre(2, 14));
  ASSERT_EQ(r->views.size(), 13u);
  EXPECT_EQ(r->views[2].image_index, 3);
  ASSERT_EQ(r->summary.warnings.size(), 2u);
  EXPECT_THAT(r->summary.warnings[0], HasSubstr("image 2"));
  EXPECT_THAT(r->summary.message, HasSubstr("13 of 15"));
  // The same 13 views: the same answer.
  ASSERT_TRUE(solution_->ok());
  EXPECT_NEAR(r->calibration.camera.intrinsics.fx,
              solution_->value().calibration.camera.intrinsics.fx, 1e-6);
}

TEST_F(ChessboardPhotos, GreyImagesGiveTheSameAnswer) {
  std::vector<cv::Mat> grey;
  for (const cv::Mat& image : *photos_) {
    cv::Mat g;
    cv::cvtColor(image, g, cv::COLOR_BGR2GRAY);
    grey.push_back(g);
  }
  auto r = CalibrateChessboard(grey);
  ASSERT_TRUE(r.ok()) << r.status().message();
  ASSERT_TRUE(solution_->ok());
  EXPECT_NEAR(r->calibration.camera.intrinsics.fx,
              solution_->value().calibration.camera.intrinsics.fx, 1e-6);
}

TEST_F(ChessboardPhotos, FewerThanThreeBoardsFail) {
  const std::vector<cv::Mat> two = {(*photos_)[0], (*photos_)[1],
                                    cv::Mat(480, 640, CV_8UC1, cv::Scalar(0))};
  auto r = CalibrateChessboard(two);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  EXPECT_THAT(r.status().message(), HasSubstr("found in 2 of 3 images"));
  EXPECT_THAT(r.status().message(), HasSubstr("at least 3"));
  EXPECT_THAT(r.status().message(), HasSubstr("not found in images 2"));
  // A board size larger than the board's finds nothing. (A smaller one can be found on part
  // of the board: OpenCV finds 8x6 on two of these 9x6 photos.)
  ChessboardOptions wrong;
  wrong.inner_corners = cv::Size(10, 7);
  auto none = CalibrateChessboard({(*photos_)[0], (*photos_)[1], (*photos_)[2]}, wrong);
  ASSERT_FALSE(none.ok());
  EXPECT_THAT(none.status().message(), HasSubstr("10x7 chessboard was found in 0 of 3"));
}

TEST(Chessboard, BadImagesFail) {
  const cv::Mat good(480, 640, CV_8UC3, cv::Scalar(0, 0, 0));
  struct Case {
    std::vector<cv::Mat> images;
    std::string message;
  };
  const Case cases[] = {
      {{good, cv::Mat()}, "image 1 is empty"},
      {{good, cv::Mat(240, 320, CV_8UC3)}, "image 1 is 320x240 but image 0 is 640x480"},
      {{cv::Mat(480, 640, CV_32FC1)}, "not 8-bit"},
      {{cv::Mat(480, 640, CV_8UC2)}, "2 channels"},
      {{}, "found in 0 of 0"},
  };
  for (const Case& c : cases) {
    auto r = CalibrateChessboard(c.images);
    ASSERT_FALSE(r.ok()) << c.message;
    EXPECT_THAT(r.status().message(), HasSubstr(c.message));
  }
}

TEST(Chessboard, OptionsAreChecked) {
  std::string why;
  EXPECT_TRUE(ChessboardOptions{}.IsValid(&why)) << why;
  struct Case {
    void (*spoil)(ChessboardOptions*);
    const char* message;
  };
  const Case cases[] = {
      {[](ChessboardOptions* o) { o->inner_corners = cv::Size(1, 6); }, "inner_corners"},
      {[](ChessboardOptions* o) { o->square_size_m = 0; }, "square_size_m"},
      {[](ChessboardOptions* o) { o->square_size_m = std::nan(""); }, "square_size_m"},
      {[](ChessboardOptions* o) { o->aspect_ratio = -1; }, "aspect_ratio"},
      {[](ChessboardOptions* o) { o->subpix_half_window_px = 0; }, "subpix_half_window_px"},
      {[](ChessboardOptions* o) { o->subpix_max_iterations = 0; }, "subpix_max_iterations"},
      {[](ChessboardOptions* o) { o->subpix_epsilon_px = 0; }, "subpix_epsilon_px"},
      {[](ChessboardOptions* o) { o->min_views = 1; }, "min_views"},
  };
  for (const Case& c : cases) {
    ChessboardOptions o;
    c.spoil(&o);
    EXPECT_FALSE(o.IsValid(&why)) << c.message;
    EXPECT_THAT(why, HasSubstr(c.message));
    auto r = CalibrateChessboard({}, o);
    ASSERT_FALSE(r.ok());
    EXPECT_THAT(r.status().message(), HasSubstr(c.message));
  }
  // The aspect ratio is ignored when it is not fixed.
  ChessboardOptions free_aspect;
  free_aspect.fix_aspect_ratio = false;
  free_aspect.aspect_ratio = -1;
  EXPECT_TRUE(free_aspect.IsValid(&why));
}

// A 9x6-inner-corner board (square 25 mm) seen by a known pinhole camera: each view rendered by
// warping a flat board image through H = K [r1 r2 t] (board metres -> pixels).
cv::Mat RenderBoard(const cv::Matx33d& k, const cv::Matx33d& r, const cv::Vec3d& t,
                    cv::Size image_size) {
  const int square_px = 40;
  const int margin_px = square_px;  // white border of one square around the 10 x 7 squares
  cv::Mat board(7 * square_px + 2 * margin_px, 10 * square_px + 2 * margin_px, CV_8UC1,
                cv::Scalar(255));
  for (int row = 0; row < 7; ++row) {
    for (int col = 0; col < 10; ++col) {
      if ((row + col) % 2 == 0) {
        board(cv::Rect(margin_px + col * square_px, margin_px + row * square_px, square_px,
                       square_px))
            .setTo(cv::Scalar(0));
      }
    }
  }
  // Board metres -> board image pixels: the first inner corner is at (margin + square) px.
  const double px_per_m = square_px / 0.025;
  const cv::Matx33d a(px_per_m, 0, margin_px + square_px, 0, px_per_m, margin_px + square_px, 0, 0,
                      1);
  const cv::Matx33d h =
      k * cv::Matx33d(r(0, 0), r(0, 1), t[0], r(1, 0), r(1, 1), t[1], r(2, 0), r(2, 1), t[2]);
  cv::Mat image;
  cv::warpPerspective(board, image, cv::Mat(h * a.inv()), image_size, cv::INTER_LINEAR,
                      cv::BORDER_CONSTANT, cv::Scalar(255));
  return image;
}

TEST(Chessboard, RecoversASyntheticCamera) {
  const cv::Size size(640, 480);
  const double f = 600;
  const cv::Matx33d k(f, 0, 318.5, 0, f, 243.25, 0, 0, 1);
  const cv::Vec3d board_centre(0.1, 0.0625, 0);  // metres, board frame
  std::vector<cv::Mat> images;
  const double tilts[][3] = {{0.35, 0, 0},    {-0.35, 0, 0.1}, {0, 0.4, 0},    {0, -0.4, -0.1},
                             {0.3, 0.3, 0.2}, {-0.3, 0.25, 0}, {0.2, -0.35, 0}};
  for (const auto& tilt : tilts) {
    const Eigen::Matrix3d re = RotationZ(tilt[2]) * RotationY(tilt[1]) * RotationX(tilt[0]);
    cv::Matx33d r;
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) r(i, j) = re(i, j);
    }
    // The board's centre 0.45 m in front of the camera, on the optical axis.
    const cv::Vec3d t = cv::Vec3d(0, 0, 0.45) - r * board_centre;
    images.push_back(RenderBoard(k, r, t, size));
  }
  images.push_back(cv::Mat(size, CV_8UC1, cv::Scalar(255)));  // a blank wall
  auto s = CalibrateChessboard(images);
  ASSERT_TRUE(s.ok()) << s.status().message();
  EXPECT_THAT(s->images_without_board, ElementsAre(7));
  const Intrinsics& got = s->calibration.camera.intrinsics;
  std::printf(
      "[ measure  ] synthetic board: fx %.3f fy %.3f cx %.3f cy %.3f (true %.1f, %.1f, "
      "%.2f, %.2f), RMS %.4f px\n",
      got.fx, got.fy, got.cx, got.cy, f, f, k(0, 2), k(1, 2), s->summary.final_rms_px);
  EXPECT_NEAR(got.fx, f, 0.005 * f);
  EXPECT_NEAR(got.fy, f, 0.005 * f);
  EXPECT_NEAR(got.cx, k(0, 2), 2.0);
  EXPECT_NEAR(got.cy, k(1, 2), 2.0);
  EXPECT_LT(s->summary.final_rms_px, 0.1);
  const Distortion& d = s->calibration.camera.distortion;
  EXPECT_NEAR(d.k1, 0, 0.02);
  EXPECT_NEAR(d.p1, 0, 1e-3);
  EXPECT_NEAR(d.p2, 0, 1e-3);
  // The first view's board pose puts the board's centre 0.45 m straight ahead. (The board
  // frame's origin may be any of the four outer inner corners; the centre of the corner grid,
  // (0.1, 0.0625) m, is the same from each.)
  const CameraModel& cam = s->calibration.camera;
  const Eigen::Vector3d centre_c = cam.rotation * Eigen::Vector3d(0.1, 0.0625, 0) + cam.translation;
  EXPECT_LT((centre_c - Eigen::Vector3d(0, 0, 0.45)).norm(), 0.005);
}

}  // namespace
}  // namespace campos::engine::calib
