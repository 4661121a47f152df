// Intrinsic calibration from photos of a planar chessboard: Zhang's method as OpenCV implements it
// (cv::findChessboardCorners, cv::cornerSubPix, cv::calibrateCamera), set up as OpenCV's sample
// samples/cpp/calibration.cpp does, so that its published results (left01.jpg ... left14.jpg ->
// left_intrinsics.yml) are reproduced.
//
// A free function with no state: thread-safe (OpenCV may use its own worker threads inside).
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>
#include <opencv2/core/types.hpp>

#include "engine/calib/calibration.hpp"
#include "engine/status.hpp"

namespace campos::engine::calib {

struct ChessboardOptions {
  // Inner corners per row (width) and per column (height) of the board. Default 9 x 6. Give
  // the board's true count: a smaller one may be found on part of the board (OpenCV finds 8 x 6
  // on some photos of a 9 x 6 board), which calibrates, but on fewer corners.
  cv::Size inner_corners{9, 6};
  // Side of one square, metres. Default 0.025. Scales the board poses only, not the intrinsics.
  double square_size_m = 0.025;

  // Solve fx and fy with fx / fy fixed at `aspect_ratio` (CALIB_FIX_ASPECT_RATIO). Default true
  // with aspect 1 (square pixels), as the reference calibration was made.
  bool fix_aspect_ratio = true;
  double aspect_ratio = 1.0;  // fx / fy; used only when fix_aspect_ratio
  // Fix the tangential coefficients p1 = p2 = 0 (CALIB_ZERO_TANGENT_DIST). Default false.
  bool zero_tangential = false;
  // Fix k3 = 0 (CALIB_FIX_K3). Default false: the reference (and OpenCV's older sample) solves
  // k1 k2 p1 p2 k3; newer samples fix k3.
  bool fix_k3 = false;
  // Fix the principal point at the image centre (CALIB_FIX_PRINCIPAL_POINT). Default false.
  bool fix_principal_point = false;

  // Corner detection: cv::findChessboardCorners with CALIB_CB_ADAPTIVE_THRESH |
  // CALIB_CB_NORMALIZE_IMAGE, plus CALIB_CB_FAST_CHECK when `fast_check` (default true; a quick
  // rejection of images with no board, which the sample uses).
  bool fast_check = true;
  // Refine the corners with cv::cornerSubPix on the grey image. Default true, with the sample's
  // settings: a search window of (2 * 11 + 1) px square (winSize 11 x 11, no dead zone), stopping
  // after 30 iterations or when a corner moves less than 0.1 px.
  bool refine_corners = true;
  int subpix_half_window_px = 11;
  int subpix_max_iterations = 30;
  double subpix_epsilon_px = 0.1;

  // Fewer images with a board than this fail. Default 3 (Zhang's method needs 3 views of a plane
  // for five intrinsics; with aspect fixed, fewer might do, but not reliably).
  int min_views = 3;

  bool IsValid(std::string* error) const;
};

// One image in which the board was found.
struct ChessboardView {
  int image_index = 0;  // index into the input images
  double rms_px = 0;    // reprojection RMS over this view's corners, pixels
  // The board's pose: camera_from_board, X_c = R X_b + t. Board frame: origin at the first inner
  // corner found, X along a row of corners, Y along a column, Z = 0 on the board; metres.
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
};

struct ChessboardSolution {
  // Intrinsics and OpenCV distortion (DistortionModel::kOpenCv: k1 k2 p1 p2 k3). The pose is the
  // first usable view's board pose (views.front()), so the world frame is that board's frame
  // (ground_z_m = 0: the board plane); replace it with the camera's real pose before use.
  Calibration calibration;
  // final_rms_px: over all corners of all usable views (as calibrateCamera returns it, and the
  // sample's avg_reprojection_error); iterations is 0 (OpenCV does not report it); warnings name
  // the skipped images.
  SolverSummary summary;
  std::vector<ChessboardView> views;      // the usable images, in input order
  std::vector<int> images_without_board;  // input indices where no board was found (skipped)
};

// Calibrates from photos of the board (8-bit grey, BGR or BGRA, all the same size). An image in
// which the whole board is not found is skipped and listed. Fails (with a message) on invalid
// options, an empty or mis-sized image, fewer than min_views usable images, or when OpenCV's
// solver fails.
Result<ChessboardSolution> CalibrateChessboard(const std::vector<cv::Mat>& images,
                                               const ChessboardOptions& options = {});

}  // namespace campos::engine::calib
