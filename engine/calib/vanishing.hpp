// Fast calibration from vanishing points (the paper's section 4.1; Caprile and Torre 1990):
// image segments along two or three orthogonal world directions meet in vanishing points, which
// give the focal length, the principal point (three points) and the rotation; the pixel of the
// world origin and one known length (or the camera's height) give the translation.
//
// Frames and units: the world frame has X and Y on the ground (Z = 0) and Z up, metres; pixels
// have (0, 0) at the centre of the top-left pixel, so the image centre is
// ((w - 1) / 2, (h - 1) / 2). The result is a CameraModel (camera_model.hpp): X_c = R X_w + t,
// R and t camera_from_world, no distortion, no skew, fx = fy.
//
// Method (see vanishing.cpp and vanishing_fit.cpp for the formulas):
//   1. Each vanishing point by least squares in conditioned coordinates (origin at the image
//      centre, unit = the image diagonal): the smallest eigenvector of sum_i w_i l_i l_i^T over
//      |v| = 1, l_i the segment's line and w_i its squared length; then (by default) Levenberg-
//      Marquardt on the sphere minimising the perpendicular distances of the end points from the
//      line through each segment's midpoint and v (the geometric error, in pixels).
//   2. Two points: principal point c = the image centre, f^2 = -(v_x - c).(v_y - c).
//      Three points, two candidates: c = the orthocentre of the triangle (v_x, v_y, v_z) with
//      f^2 = -(v_x - c).(v_y - c); and c = the image centre with f^2 from the best usable pair,
//      then f and R refined jointly (Levenberg-Marquardt) on all end-point distances against
//      the vanishing points K R e_i (the vertical lines make this redundant: 4 parameters for 6
//      constraints). VanishingOptions::principal_point chooses; by default the orthocentre only
//      when a likelihood-ratio test says the segments reject the centre.
//   3. R's columns are K^-1 v_x, K^-1 v_y (and K^-1 v_z) normalised, signs by the rule below,
//      then the nearest rotation (SVD, det +1).
//   4. t = lambda K^-1 [u_o, v_o, 1]^T (the world origin lies on the ray of its pixel), lambda
//      from the scale reference.
//
// Sign rule: the world X axis follows the first x segment (from its first point to its second);
// Z points up, chosen so that the camera centre lies above the ground (C_z > 0) given that the
// world origin is on the ground in front of the camera; Y = Z x X (right-handed). The y segments'
// own direction is not used; a warning says when the first one points along -Y.
//
// Plain functions of their arguments: thread-safe, no state, no logging.
#pragma once

#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core/types.hpp>

#include "engine/calib/calibration.hpp"
#include "engine/calib/quality.hpp"
#include "engine/status.hpp"

namespace campos::engine::calib {

// An image line segment {u1, v1, u2, v2}, pixels: from (u1, v1) to (u2, v2).
using LineSegmentPx = std::array<double, 4>;

// The world axis a set of segments runs along.
enum class WorldAxis { kX, kY, kZ };

const char* WorldAxisName(WorldAxis axis);  // "x", "y", "z"

// How the solver finds the scale (the distance of the world origin from the camera).
enum class ScaleReferenceKind {
  kSegment,       // a segment of known length: VanishingInput::reference
  kCameraHeight,  // the camera's height above the ground: VanishingInput::camera_height_m
};

// A segment of known length along one world axis. Axis x or y: both ends on the ground. Axis z:
// the first end (u1, v1) on the ground, the second (u2, v2) straight above it (a pole, a door
// frame). For x and y the length alone fixes the scale; the axis is checked (a warning when the
// segment does not run towards that axis's vanishing point).
struct ReferenceSegment {
  WorldAxis axis = WorldAxis::kX;
  LineSegmentPx segment_px = {0, 0, 0, 0};
  double length_m = 0;  // metres, > 0
};

struct VanishingInput {
  cv::Size image_size;  // pixels, both > 0
  // Segments along the world's X and Y (on the ground, orthogonal to each other): at least 2 each.
  std::vector<LineSegmentPx> x_segments;
  std::vector<LineSegmentPx> y_segments;
  // Vertical segments (poles, building edges): none (solve from two vanishing points) or at
  // least 2 (three vanishing points: the principal point is estimated too).
  std::vector<LineSegmentPx> z_segments;
  // The pixel of the world origin, a point on the ground (Z = 0) in front of the camera.
  Eigen::Vector2d origin_px = Eigen::Vector2d::Zero();

  ScaleReferenceKind scale = ScaleReferenceKind::kSegment;
  ReferenceSegment reference;  // used when scale == kSegment
  double camera_height_m = 0;  // used when scale == kCameraHeight: the camera centre's Z, metres
};

// With three vanishing points, the principal point (two vanishing points always take the image
// centre).
enum class PrincipalPointMode {
  // The image centre; f and R are then fitted jointly to all three sets of segments (the
  // vertical lines make the fit redundant: 4 parameters for 6 constraints).
  kImageCentre,
  // The orthocentre of the three vanishing points whenever it is usable: the vertical point
  // not near infinity, the triangle acute, the orthocentre within max_principal_point_offset of
  // the centre. Otherwise the image centre, with a warning.
  kOrthocentre,
  // The orthocentre (as above) only when the segments reject the image centre: a likelihood
  // ratio test, see principal_point_test_chi2. Suits cameras whose principal point is known to
  // be near the centre (most), where the orthocentre mostly adds noise.
  kOrthocentreIfSignificant,
};

const char* PrincipalPointModeName(PrincipalPointMode mode);  // "image_centre", "orthocentre",
                                                              // "orthocentre_if_significant"

struct VanishingOptions {
  // Refine each vanishing point by minimising the end points' perpendicular distances (the
  // geometric error) after the algebraic (eigenvector) estimate. Default true.
  bool refine = true;
  // Levenberg-Marquardt iterations per refinement (each vanishing point; the joint fit of f and
  // R), >= 1. Default 50.
  int max_iterations = 50;
  // Stop when an iteration lowers the cost by less than this fraction of it, > 0. Default 1e-12.
  double function_tolerance = 1e-12;
  // A segment shorter than this is an error (its direction is undefined), pixels, >= 0.
  // Default 1.
  double min_segment_length_px = 1.0;
  // Segments shorter than this get a warning, pixels, >= min_segment_length_px. Default 40.
  double short_segment_length_px = 40.0;
  // Fewer segments than this in a set get a warning (with 2 the point fits them exactly and
  // its residual says nothing), >= 2. Default 3.
  int recommended_segments = 3;
  // The standard deviation of the end points' pixel noise assumed for the confidences, the
  // uncertainties and the principal point test (a floor: larger residuals raise it), pixels,
  // > 0. Default 1.
  double pixel_noise_px = 1.0;
  // A vanishing point's RMS residual above this gets a warning (a segment that is not parallel
  // to the others, or mislabelled), pixels, > 0. Default 2.
  double max_residual_px = 2.0;
  // A vanishing point farther than this from the image centre, in image diagonals, is flagged
  // near_infinity (with a warning); a vertical one that far is not used for the principal point.
  // > 0. Default 10.
  double far_vanishing_point_diagonals = 10.0;
  // An x or y vanishing point farther than this, in image diagonals, cannot give the focal
  // length (its lines are parallel in the image): with two points an error; with three, f comes
  // from the other two. >= far_vanishing_point_diagonals. Default 50.
  double max_vanishing_point_diagonals = 50.0;
  // With three vanishing points, where the principal point comes from (see PrincipalPointMode).
  // Default kOrthocentreIfSignificant: on the synthetic benchmark (bench/calib_vanishing.cpp,
  // 1 px noise) its p95 focal error is 2.4 % against 4.3 % for kOrthocentre and its rotation
  // error 4 times smaller (principal point at the centre; 2.6 % against 3.5 % with it up to
  // 20 px off), and it still finds an off-centre principal point that the segments show clearly.
  PrincipalPointMode principal_point = PrincipalPointMode::kOrthocentreIfSignificant;
  // kOrthocentreIfSignificant: the orthocentre is taken when fixing the principal point at the
  // image centre raises the end-point cost by more than this, in units of the noise variance
  // (chi-square with 2 degrees of freedom; 9.21 is its 99th percentile). > 0. Default 9.21.
  double principal_point_test_chi2 = 9.21;
  // The orthocentre is used only within this fraction of the image's width and height from the
  // centre (0.25: the middle 50 %); farther, a warning and the image centre. In (0, 0.5]. Default
  // 0.25.
  double max_principal_point_offset = 0.25;
  // The focal length's 1-sigma relative uncertainty (from pixel_noise_px) above which a warning
  // says the configuration is weak, > 0. Default 0.05.
  double warn_focal_uncertainty = 0.05;
  // A confidence is 1 / (1 + (sigma / confidence_angle_deg)^2), sigma the RMS angular uncertainty
  // (degrees) of the vanishing direction in the camera frame; see VanishingPoint. > 0. Default 0.5.
  double confidence_angle_deg = 0.5;
  // Columns of the quality report's error grid, >= 1. Default 16.
  int quality_grid_columns = 16;

  bool IsValid(std::string* error) const;
};

// One estimated vanishing point.
struct VanishingPoint {
  WorldAxis axis = WorldAxis::kX;
  int segments = 0;
  // Pixel homogeneous coordinates (u w, v w, w), unit norm, w >= 0; w = 0 at infinity.
  Eigen::Vector3d homogeneous = Eigen::Vector3d::Zero();
  bool finite = false;  // w != 0
  // (u, v) pixels when finite; NaN otherwise.
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();
  // Distance from the image centre in image diagonals (infinity when not finite).
  double distance_diagonals = 0;
  // Farther than VanishingOptions::far_vanishing_point_diagonals (a warning says so).
  bool near_infinity = false;
  // RMS over all end points of their perpendicular distance from the line through their
  // segment's midpoint and the vanishing point, pixels. 0 with 2 segments (they fit exactly).
  double rms_residual_px = 0;
  // RMS angular uncertainty (degrees) of the direction K^-1 v in the camera frame, given the
  // solved intrinsics and an end-point noise sigma = max(pixel_noise_px, the noise the residuals
  // show), propagated through the Gauss-Newton normal matrix of the refinement.
  double direction_sigma_deg = 0;
  // 1 / (1 + (direction_sigma_deg / confidence_angle_deg)^2): 1 for a perfectly defined
  // direction, 0.5 when its uncertainty equals confidence_angle_deg, towards 0 when undefined.
  double confidence = 0;
  int iterations = 0;  // of the refinement
};

struct VanishingSolution {
  // distortion none, skew 0, fx = fy, ground_z_m 0, source "vanishing".
  Calibration calibration;
  // message: the method ("vanishing points (x, y)" or "(x, y, z)"), f, where the principal
  // point came from, the scale reference and how the refinement ended; iterations: summed over
  // the refinements; initial_rms_px: the end points' RMS distance from the lines through their
  // midpoints and the algebraic vanishing points; final_rms_px: the same against the vanishing
  // points of the solved camera, K R e_i (not a reprojection error: no world points are known);
  // warnings: weak configurations.
  SolverSummary summary;
  std::vector<VanishingPoint> vanishing_points;  // x, y, then z when given
  // True when the principal point is the orthocentre of three vanishing points, false when it
  // is the image centre.
  bool principal_point_estimated = false;
  // 1-sigma uncertainties, first order: noise^2 (J^T J)^-1 of the camera parameters (f, R and,
  // when estimated, the principal point) fitted to the end points, noise = max(pixel_noise_px,
  // the noise the residuals show). Of the focal length, and of the principal point (0 when it is
  // the centre).
  double focal_sigma_px = 0;
  Eigen::Vector2d principal_point_sigma_px = Eigen::Vector2d::Zero();
  // Assess() of the calibration with the world origin as a correspondence ("origin") and the
  // reference segment (when there is one) as a KnownSegment ("reference"). Both fit exactly by
  // construction (the scale comes from that segment), so their errors are ~0: the report's use
  // here is its error grid; check against other known segments with Assess() itself.
  QualityReport quality;
};

// Solves the calibration. Fails with InvalidArgument, saying what to change, for invalid
// options, too few or zero-length segments, degenerate configurations (two points: an x or y
// vanishing point at infinity, or f^2 <= 0; three points: no pair of them gives a focal length)
// and a reference that cannot be measured (an end above the horizon).
Result<VanishingSolution> SolveFromVanishingPoints(const VanishingInput& input,
                                                   const VanishingOptions& options = {});

}  // namespace campos::engine::calib
