// Calibration from control points: pixel <-> world correspondences (surveyed marks, corners of
// tiles, a clicked point with its map position).
//
//   SolvePose         known intrinsics, >= 4 points (coplanar or not): SQPnP on undistorted
//                     normalised coordinates, then Levenberg-Marquardt on the pixel reprojection
//                     error through the full model (its distortion included).
//   SolveDlt          unknown intrinsics, >= 6 points not all on one plane: the normalised DLT of
//                     Abdel-Aziz and Karara, decomposed into K [R | t], then LM on fx, fy, cx, cy
//                     and the pose (skew 0, no distortion).
//   SolveGroundFocal  unknown focal length, >= 4 points all on one horizontal plane: the plane's
//                     homography, the focal length from the orthogonality of its first two
//                     columns (principal point at the image centre, square pixels), the pose from
//                     the homography, then LM on f and the pose.
//   SolvePoints       picks one of the three from what it is given.
//   FromHomography    a 3x3 image-to-ground homography (pixels to metres on Z = ground_z): the
//                     same focal and pose estimate, fitted to the homography's own mapping.
//
// Each returns the calibration, a SolverSummary (method, termination, RMS before and after the
// refinement, the points RANSAC rejected) and the quality report over the given points.
// Stateless functions; thread-safe.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core/types.hpp>

#include "engine/calib/calibration.hpp"
#include "engine/calib/quality.hpp"
#include "engine/status.hpp"

namespace campos::engine::calib {

struct PointsOptions {
  // RANSAC before the refinement: points whose reprojection error exceeds the threshold under
  // the best minimal-set model are rejected, named in the summary and left out of the fit.
  bool ransac = false;
  double ransac_threshold_px = 4.0;
  int ransac_iterations = 2000;
  std::uint32_t seed = 1;    // RANSAC's sampling, for reproducible results
  int max_iterations = 100;  // Levenberg-Marquardt iterations
  double ground_z_m = 0;     // the height of the ground plane in the resulting calibration
  std::vector<KnownSegment> segments;  // checked in the quality report

  bool IsValid(std::string* error) const;
};

struct PointsSolution {
  Calibration calibration;
  SolverSummary summary;
  QualityReport quality;
};

// `intrinsics` supplies the image size, intrinsics and distortion; its pose is ignored.
Result<PointsSolution> SolvePose(const CameraModel& intrinsics,
                                 const std::vector<Correspondence>& points,
                                 const PointsOptions& options);

Result<PointsSolution> SolveDlt(cv::Size image_size, const std::vector<Correspondence>& points,
                                const PointsOptions& options);

Result<PointsSolution> SolveGroundFocal(cv::Size image_size,
                                        const std::vector<Correspondence>& points,
                                        const PointsOptions& options);

// With intrinsics: SolvePose. Without: SolveGroundFocal when every point has the same Z (to
// 1 mm), else SolveDlt.
Result<PointsSolution> SolvePoints(cv::Size image_size, const std::vector<Correspondence>& points,
                                   const CameraModel* intrinsics, const PointsOptions& options);

// image_to_ground maps homogeneous pixels (u, v, 1) to homogeneous ground points (X, Y, 1) in
// metres on Z = options.ground_z_m.
Result<PointsSolution> FromHomography(cv::Size image_size, const Eigen::Matrix3d& image_to_ground,
                                      const PointsOptions& options);

}  // namespace campos::engine::calib
