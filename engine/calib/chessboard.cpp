#include "engine/calib/chessboard.hpp"

#include <cmath>
#include <cstdio>
#include <string>
#include <utility>

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace campos::engine::calib {
namespace {

std::string Format(const char* format, double value) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), format, value);
  return buffer;
}

// The board's inner corners in the board frame (metres), in the order findChessboardCorners
// returns them: row by row, X along a row.
std::vector<cv::Point3f> BoardCorners(const ChessboardOptions& options) {
  std::vector<cv::Point3f> corners;
  for (int row = 0; row < options.inner_corners.height; ++row) {
    for (int col = 0; col < options.inner_corners.width; ++col) {
      corners.emplace_back(static_cast<float>(col * options.square_size_m),
                           static_cast<float>(row * options.square_size_m), 0.0f);
    }
  }
  return corners;
}

Result<cv::Mat> Grey(const cv::Mat& image, size_t index) {
  const std::string which = "image " + std::to_string(index);
  if (image.empty()) return InvalidArgument(which + " is empty");
  if (image.depth() != CV_8U) {
    return InvalidArgument(which + " is not 8-bit (grey, BGR or BGRA images only)");
  }
  cv::Mat grey;
  switch (image.channels()) {
    case 1:
      grey = image;
      break;
    case 3:
      cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
      break;
    case 4:
      cv::cvtColor(image, grey, cv::COLOR_BGRA2GRAY);
      break;
    default:
      return InvalidArgument(which + " has " + std::to_string(image.channels()) +
                             " channels (grey, BGR or BGRA images only)");
  }
  return grey;
}

// The board's corners in each image that shows it (refined to sub-pixel when asked); the others
// go to solution->images_without_board. Every image must have the first one's size.
Result<cv::Size> FindCorners(const std::vector<cv::Mat>& images, const ChessboardOptions& options,
                             std::vector<std::vector<cv::Point2f>>* image_points,
                             ChessboardSolution* solution) {
  const cv::Size board = options.inner_corners;
  cv::Size image_size;
  for (size_t i = 0; i < images.size(); ++i) {
    auto grey = Grey(images[i], i);
    if (!grey.ok()) return grey.status();
    if (i == 0) {
      image_size = grey->size();
    } else if (grey->size() != image_size) {
      return InvalidArgument("image " + std::to_string(i) + " is " + std::to_string(grey->cols) +
                             "x" + std::to_string(grey->rows) + " but image 0 is " +
                             std::to_string(image_size.width) + "x" +
                             std::to_string(image_size.height) +
                             ": every image must come from the same camera at the same size");
    }
    std::vector<cv::Point2f> corners;
    int flags = cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE;
    if (options.fast_check) flags |= cv::CALIB_CB_FAST_CHECK;
    const bool found = cv::findChessboardCorners(*grey, board, corners, flags);
    if (!found || corners.size() != static_cast<size_t>(board.area())) {
      solution->images_without_board.push_back(static_cast<int>(i));
      continue;
    }
    if (options.refine_corners) {
      const int w = options.subpix_half_window_px;
      cv::cornerSubPix(*grey, corners, cv::Size(w, w), cv::Size(-1, -1),
                       cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT,
                                        options.subpix_max_iterations, options.subpix_epsilon_px));
    }
    image_points->push_back(std::move(corners));
    ChessboardView view;
    view.image_index = static_cast<int>(i);
    solution->views.push_back(view);
  }
  return image_size;
}

// Zhang's method through OpenCV's calibrateCamera, as its sample calls it. Returns the camera
// matrix; `d` gets the distortion coefficients as a row, `rvecs` and `tvecs` each view's pose.
Result<cv::Mat> CalibrateViews(const std::vector<std::vector<cv::Point3f>>& object_points,
                               const std::vector<std::vector<cv::Point2f>>& image_points,
                               cv::Size image_size, const ChessboardOptions& options, cv::Mat* d,
                               std::vector<cv::Mat>* rvecs, std::vector<cv::Mat>* tvecs) {
  const int usable = static_cast<int>(image_points.size());
  // As the sample: K starts as the identity with fx = aspect (only the ratio fx / fy is read when
  // the aspect is fixed and no intrinsic guess is used), 8 zero distortion coefficients with k4
  // and k5 fixed (k6 and the rest stay fixed without CALIB_RATIONAL_MODEL).
  cv::Mat camera_matrix = cv::Mat::eye(3, 3, CV_64F);
  int flags = cv::CALIB_FIX_K4 | cv::CALIB_FIX_K5;
  if (options.fix_aspect_ratio) {
    flags |= cv::CALIB_FIX_ASPECT_RATIO;
    camera_matrix.at<double>(0, 0) = options.aspect_ratio;
  }
  if (options.zero_tangential) flags |= cv::CALIB_ZERO_TANGENT_DIST;
  if (options.fix_k3) flags |= cv::CALIB_FIX_K3;
  if (options.fix_principal_point) flags |= cv::CALIB_FIX_PRINCIPAL_POINT;
  cv::Mat dist = cv::Mat::zeros(8, 1, CV_64F);
  const double rms = cv::calibrateCamera(object_points, image_points, image_size, camera_matrix,
                                         dist, *rvecs, *tvecs, flags);
  if (!std::isfinite(rms) || !cv::checkRange(camera_matrix) || !cv::checkRange(dist)) {
    return InvalidArgument("OpenCV's calibrateCamera returned non-finite values on " +
                           std::to_string(usable) +
                           " views; the views may be degenerate (all "
                           "fronto-parallel, or too few)");
  }
  dist.reshape(1, 1).convertTo(*d, CV_64F);
  if (d->cols < 5) return Internal("calibrateCamera returned fewer than 5 distortion coefficients");
  for (int i = 5; i < d->cols; ++i) {
    if (d->at<double>(0, i) != 0) return Internal("calibrateCamera moved a fixed coefficient");
  }
  return camera_matrix;
}

// Each view's pose and RMS through campos' own camera model (so the conversion from OpenCV's is
// checked by the same numbers), and the total as the sample computes it: sqrt(sum e^2 / n).
Result<double> ViewResiduals(const Calibration& c,
                             const std::vector<std::vector<cv::Point3f>>& object_points,
                             const std::vector<std::vector<cv::Point2f>>& image_points,
                             const std::vector<cv::Mat>& rvecs, const std::vector<cv::Mat>& tvecs,
                             std::vector<ChessboardView>* views) {
  double total_sq = 0;
  size_t total_n = 0;
  for (size_t v = 0; v < views->size(); ++v) {
    ChessboardView& view = (*views)[v];
    const cv::Vec3d r = rvecs[v];
    const cv::Vec3d t = tvecs[v];
    view.rotation = RotationFromRodrigues(Eigen::Vector3d(r[0], r[1], r[2]));
    view.translation = Eigen::Vector3d(t[0], t[1], t[2]);
    CameraModel cam = c.camera;
    cam.rotation = view.rotation;
    cam.translation = view.translation;
    double sq = 0;
    const std::vector<cv::Point3f>& obj = object_points[v];
    for (size_t j = 0; j < obj.size(); ++j) {
      auto p = cam.Project(Eigen::Vector3d(obj[j].x, obj[j].y, obj[j].z));
      if (!p.ok()) return Internal("a board corner lies behind the solved camera");
      const Eigen::Vector2d e = *p - Eigen::Vector2d(image_points[v][j].x, image_points[v][j].y);
      sq += e.squaredNorm();
    }
    view.rms_px = std::sqrt(sq / static_cast<double>(obj.size()));
    total_sq += sq;
    total_n += obj.size();
  }
  return std::sqrt(total_sq / static_cast<double>(total_n));
}

Result<ChessboardSolution> Calibrate(const std::vector<cv::Mat>& images,
                                     const ChessboardOptions& options) {
  ChessboardSolution solution;
  const cv::Size board = options.inner_corners;
  std::vector<std::vector<cv::Point2f>> image_points;
  auto found = FindCorners(images, options, &image_points, &solution);
  if (!found.ok()) return found.status();
  const cv::Size image_size = found.value();
  const int usable = static_cast<int>(image_points.size());
  const std::string size_text = std::to_string(board.width) + "x" + std::to_string(board.height);
  if (usable < options.min_views) {
    std::string missing;
    for (int idx : solution.images_without_board) {
      missing += (missing.empty() ? "" : ", ") + std::to_string(idx);
    }
    return InvalidArgument(
        "the " + size_text + " chessboard was found in " + std::to_string(usable) + " of " +
        std::to_string(images.size()) + " images; at least " + std::to_string(options.min_views) +
        " are needed" + (missing.empty() ? "" : " (not found in images " + missing + ")") +
        ". Check the board's inner corner count and that the whole board is "
        "in view");
  }

  const std::vector<std::vector<cv::Point3f>> object_points(image_points.size(),
                                                            BoardCorners(options));
  cv::Mat d;
  std::vector<cv::Mat> rvecs;
  std::vector<cv::Mat> tvecs;
  auto camera_matrix =
      CalibrateViews(object_points, image_points, image_size, options, &d, &rvecs, &tvecs);
  if (!camera_matrix.ok()) return camera_matrix.status();

  Calibration& c = solution.calibration;
  c.camera.image_size = image_size;
  const cv::Matx33d k = camera_matrix.value();
  c.camera.intrinsics = {
      .fx = k(0, 0), .fy = k(1, 1), .cx = k(0, 2), .cy = k(1, 2), .skew = k(0, 1)};
  c.camera.distortion = {.model = DistortionModel::kOpenCv,
                         .k1 = d.at<double>(0, 0),
                         .k2 = d.at<double>(0, 1),
                         .p1 = d.at<double>(0, 2),
                         .p2 = d.at<double>(0, 3),
                         .k3 = d.at<double>(0, 4)};
  c.ground_z_m = 0;
  c.source = "chessboard";

  auto rms = ViewResiduals(c, object_points, image_points, rvecs, tvecs, &solution.views);
  if (!rms.ok()) return rms.status();
  c.camera.rotation = solution.views.front().rotation;
  c.camera.translation = solution.views.front().translation;
  std::string why;
  if (!c.IsValid(&why)) return Internal("the solved calibration is not valid: " + why);

  SolverSummary& s = solution.summary;
  s.termination = Termination::kConvergence;
  s.iterations = 0;
  s.initial_rms_px = 0;
  s.final_rms_px = rms.value();
  s.message = "Zhang's method (OpenCV calibrateCamera) on " + std::to_string(usable) + " of " +
              std::to_string(images.size()) + " images of the " + size_text +
              " chessboard: reprojection RMS " + Format("%.4f", s.final_rms_px) + " px";
  for (int idx : solution.images_without_board) {
    s.warnings.push_back("image " + std::to_string(idx) + ": the " + size_text +
                         " chessboard was not found; the image was skipped");
  }
  return solution;
}

}  // namespace

bool ChessboardOptions::IsValid(std::string* error) const {
  auto fail = [error](const std::string& why) {
    *error = why;
    return false;
  };
  if (inner_corners.width < 2 || inner_corners.height < 2) {
    return fail("inner_corners must be at least 2 x 2 (inner corners, not squares)");
  }
  if (!std::isfinite(square_size_m) || !(square_size_m > 0)) {
    return fail("square_size_m must be a positive number of metres");
  }
  if (fix_aspect_ratio && (!std::isfinite(aspect_ratio) || !(aspect_ratio > 0))) {
    return fail("aspect_ratio (fx / fy) must be a positive number");
  }
  if (subpix_half_window_px < 1) return fail("subpix_half_window_px must be at least 1");
  if (subpix_max_iterations < 1) return fail("subpix_max_iterations must be at least 1");
  if (!std::isfinite(subpix_epsilon_px) || !(subpix_epsilon_px > 0)) {
    return fail("subpix_epsilon_px must be a positive number of pixels");
  }
  if (min_views < 2) return fail("min_views must be at least 2");
  return true;
}

Result<ChessboardSolution> CalibrateChessboard(const std::vector<cv::Mat>& images,
                                               const ChessboardOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidArgument("chessboard options: " + why);
  try {
    return Calibrate(images, options);
  } catch (const cv::Exception& e) {
    return InvalidArgument(
        "OpenCV failed during the chessboard calibration (are the views "
        "degenerate, e.g. all parallel to the image?): " +
        e.msg);
  }
}

}  // namespace campos::engine::calib
