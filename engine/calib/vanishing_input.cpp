// The vanishing-point solver's checks of its options and its input (stage 1 of
// SolveFromVanishingPoints, vanishing.cpp): every refusal that needs no fit.

#include <cmath>
#include <utility>

#include "engine/calib/vanishing.hpp"
#include "engine/calib/vanishing_internal.hpp"

namespace campos::engine::calib {

using vanishing_internal::Format;
using vanishing_internal::LengthPx;

bool VanishingOptions::IsValid(std::string* error) const {
  auto fail = [error](const char* why) {
    *error = why;
    return false;
  };
  if (max_iterations < 1) return fail("max_iterations must be at least 1");
  if (!(function_tolerance > 0) || !std::isfinite(function_tolerance)) {
    return fail("function_tolerance must be a positive number");
  }
  if (!(min_segment_length_px >= 0) || !std::isfinite(min_segment_length_px)) {
    return fail("min_segment_length_px must be a number of pixels >= 0");
  }
  if (!(short_segment_length_px >= min_segment_length_px) ||
      !std::isfinite(short_segment_length_px)) {
    return fail("short_segment_length_px must be a number of pixels >= min_segment_length_px");
  }
  if (recommended_segments < 2) return fail("recommended_segments must be at least 2");
  if (!(pixel_noise_px > 0) || !std::isfinite(pixel_noise_px)) {
    return fail("pixel_noise_px must be a positive number of pixels");
  }
  if (!(max_residual_px > 0) || !std::isfinite(max_residual_px)) {
    return fail("max_residual_px must be a positive number of pixels");
  }
  if (!(far_vanishing_point_diagonals > 0) || !std::isfinite(far_vanishing_point_diagonals)) {
    return fail("far_vanishing_point_diagonals must be a positive number");
  }
  if (!(max_vanishing_point_diagonals >= far_vanishing_point_diagonals) ||
      !std::isfinite(max_vanishing_point_diagonals)) {
    return fail("max_vanishing_point_diagonals must be a number >= far_vanishing_point_diagonals");
  }
  if (principal_point != PrincipalPointMode::kImageCentre &&
      principal_point != PrincipalPointMode::kOrthocentre &&
      principal_point != PrincipalPointMode::kOrthocentreIfSignificant) {
    return fail("principal_point must be one of the PrincipalPointMode values");
  }
  if (!(principal_point_test_chi2 > 0) || !std::isfinite(principal_point_test_chi2)) {
    return fail("principal_point_test_chi2 must be a positive number");
  }
  if (!(max_principal_point_offset > 0 && max_principal_point_offset <= 0.5)) {
    return fail("max_principal_point_offset must be in (0, 0.5]");
  }
  if (!(warn_focal_uncertainty > 0) || !std::isfinite(warn_focal_uncertainty)) {
    return fail("warn_focal_uncertainty must be a positive number");
  }
  if (!(confidence_angle_deg > 0) || !std::isfinite(confidence_angle_deg)) {
    return fail("confidence_angle_deg must be a positive number of degrees");
  }
  if (quality_grid_columns < 1) return fail("quality_grid_columns must be at least 1");
  return true;
}

namespace vanishing_internal {
namespace {

Status CheckSegments(const std::vector<LineSegmentPx>& segments, WorldAxis axis, bool optional,
                     const VanishingOptions& options) {
  const char* name = WorldAxisName(axis);
  if (optional && segments.empty()) return Status::Ok();
  if (segments.size() < 2) {
    return InvalidArgument(Format(
        "%zu %s segment%s given: a vanishing point needs at least 2 segments along the %s axis%s",
        segments.size(), name, segments.size() == 1 ? "" : "s", name,
        optional ? " (or none, to solve from the x and y vanishing points only)" : ""));
  }
  for (std::size_t i = 0; i < segments.size(); ++i) {
    const LineSegmentPx& s = segments[i];
    if (!std::isfinite(s[0]) || !std::isfinite(s[1]) || !std::isfinite(s[2]) ||
        !std::isfinite(s[3])) {
      return InvalidArgument(
          Format("%s segment %zu has a coordinate that is not a finite number", name, i));
    }
    const double length = LengthPx(s);
    if (length < options.min_segment_length_px || length == 0) {
      return InvalidArgument(Format(
          "%s segment %zu has (nearly) zero length (%.3g px, less than min_segment_length_px = "
          "%.3g): its direction is undefined; give two distinct end points",
          name, i, length, options.min_segment_length_px));
    }
  }
  return Status::Ok();
}

}  // namespace

Status CheckInput(const VanishingInput& input, const VanishingOptions& options) {
  const cv::Size size = input.image_size;
  if (size.width <= 0 || size.height <= 0) {
    return InvalidArgument("the image size must be positive");
  }
  for (auto [segments, axis] :
       {std::pair{&input.x_segments, WorldAxis::kX}, std::pair{&input.y_segments, WorldAxis::kY},
        std::pair{&input.z_segments, WorldAxis::kZ}}) {
    Status status = CheckSegments(*segments, axis, axis == WorldAxis::kZ, options);
    if (!status.ok()) return status;
  }
  if (!input.origin_px.allFinite()) {
    return InvalidArgument("the world origin's pixel is not a finite number");
  }
  const ReferenceSegment& ref = input.reference;
  if (input.scale == ScaleReferenceKind::kSegment) {
    if (!(ref.length_m > 0) || !std::isfinite(ref.length_m)) {
      return InvalidArgument("the reference segment's length must be a positive number of metres");
    }
    for (double c : ref.segment_px) {
      if (!std::isfinite(c)) {
        return InvalidArgument(
            "the reference segment has a coordinate that is not a finite number");
      }
    }
    if (LengthPx(ref.segment_px) < options.min_segment_length_px || LengthPx(ref.segment_px) == 0) {
      return InvalidArgument(
          "the reference segment has (nearly) zero length in the image: give two distinct end "
          "points");
    }
  } else if (!(input.camera_height_m > 0) || !std::isfinite(input.camera_height_m)) {
    return InvalidArgument("the camera height must be a positive number of metres");
  }
  return Status::Ok();
}

}  // namespace vanishing_internal
}  // namespace campos::engine::calib
