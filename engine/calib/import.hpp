// Importers of calibrations made elsewhere: Tsai's model as the PETS 2009 XML files hold it, and
// OpenCV FileStorage intrinsics (camera_matrix, distortion_coefficients) with an optional pose
// (rvec, tvec), as OpenCV's calibration tools and datasets such as WILDTRACK write them.
//
// The engine reads no files: every importer takes the file's text and a name used in messages and
// in Calibration::source; the caller (the CLI, the server) reads the file. Free functions with no
// state: thread-safe.
#pragma once

#include <string>

#include <opencv2/core/types.hpp>

#include "engine/calib/calibration.hpp"
#include "engine/status.hpp"

namespace campos::engine::calib {

// Tsai's parameters exactly as a PETS/Tsai XML file gives them (lengths in mm, angles in radians):
//   <Geometry width height ncx nfx dx dy dpx dpy/>
//   <Intrinsic focal kappa1 cx cy sx/>
//   <Extrinsic tx ty tz rx ry rz/>
// Tsai's model: X_c = R X_w + T, R = Rz(rz) Ry(ry) Rx(rx) (world and T in mm);
//   x_u = focal X_c / Z_c, y_u = focal Y_c / Z_c                     sensor plane, mm
//   x_u = x_d (1 + kappa1 r_d^2), y_u = y_d (1 + kappa1 r_d^2)      r_d^2 = x_d^2 + y_d^2, mm^2
//   u = sx x_d / dpx + cx,  v = y_d / dpy + cy                      pixels
struct TsaiParameters {
  int width = 0;  // image size, pixels
  int height = 0;
  double ncx = 0;  // sensor elements along x, and pixels sampled along x (informative only)
  double nfx = 0;
  double dx = 0;  // sensor element size, mm (informative only)
  double dy = 0;
  double dpx = 0;  // effective pixel size, mm: dpx = dx ncx / nfx
  double dpy = 0;
  double focal = 0;   // mm
  double kappa1 = 0;  // 1/mm^2
  double cx = 0;      // pixels
  double cy = 0;
  double sx = 1;  // horizontal scale factor (dimensionless)
  double tx = 0;  // mm, camera_from_world
  double ty = 0;
  double tz = 0;
  double rx = 0;  // radians
  double ry = 0;
  double rz = 0;
};

// Reads the three elements' attributes. Every field above is required except ncx, nfx, dx and dy
// (when dpx is absent it is derived from them: dpx = dx ncx / nfx). Fails naming the element and
// attribute that is missing, repeated or not a number.
Result<TsaiParameters> ParseTsaiXml(const std::string& xml_text, const std::string& name);

// The exact Tsai model as a CameraModel (DistortionModel::kTsai), world in metres, ground Z = 0:
//   fx = sx focal / dpx,  fy = focal / dpy,  (cx, cy) as given, skew 0     pixels
//   k1 = kappa1 focal^2                                   dimensionless, normalised coordinates
//   R = Rz(rz) Ry(ry) Rx(rx),  t = T / 1000               camera_from_world, metres
// Source "tsai <name>". Fails when the parameters do not make a valid camera (a non-positive
// focal length or pixel size, ...).
Result<Calibration> CalibrationFromTsai(const TsaiParameters& tsai, const std::string& name);

// ParseTsaiXml then CalibrationFromTsai.
Result<Calibration> ImportTsaiXml(const std::string& xml_text, const std::string& name);

struct OpenCvImportOptions {
  // Metres per unit of the extrinsics' tvec (and so of the world frame): 1 for metres, 0.01 for
  // centimetres (WILDTRACK), 0.001 for millimetres. Default 1. Must be positive.
  double translation_unit_m = 1.0;
  // The image size in pixels, each side at most kMaxImageSidePx (calibration.hpp). Default 0 x 0:
  // take image_width and image_height from the intrinsics (an error when they are absent). When
  // set it overrides the file's values.
  cv::Size image_size{0, 0};
  // Names of the two texts for messages and for Calibration::source. Defaults "intrinsics" and
  // "extrinsics".
  std::string intrinsics_name = "intrinsics";
  std::string extrinsics_name = "extrinsics";

  bool IsValid(std::string* error) const;
};

// A calibration from OpenCV FileStorage texts (XML or YAML, as cv::FileStorage writes them; a YAML
// text may omit the "%YAML:1.0" line).
//
// Intrinsics, top-level nodes:
//   camera_matrix (also cameraMatrix, K): 3x3 [fx skew cx; 0 fy cy; 0 0 1], pixels
//   distortion_coefficients (also distCoeffs, dist_coeffs, D): OpenCV's order k1 k2 p1 p2 [k3];
//     4 coefficients mean k3 = 0; absent means no distortion. More than 5 (the rational, thin
//     prism and tilted models) are accepted only when every coefficient after the fifth is zero,
//     else the import fails as unsupported.
//   image_width, image_height: optional (see OpenCvImportOptions::image_size).
// Extrinsics, top-level nodes (text may be empty: identity pose, camera frame = world frame):
//   rvec: Rodrigues vector (radians), tvec: translation in translation_unit_m units; both
//   camera_from_world, X_c = R(rvec) X_w + tvec; each a 3-element matrix or sequence.
// Every value of the result is in metres; ground Z = 0. Source "opencv <intrinsics_name>" or
// "opencv <intrinsics_name> + <extrinsics_name>".
Result<Calibration> ImportOpenCv(const std::string& intrinsics_text,
                                 const std::string& extrinsics_text,
                                 const OpenCvImportOptions& options = {});

}  // namespace campos::engine::calib
