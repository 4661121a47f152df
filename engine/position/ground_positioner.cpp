#include "engine/position/ground_positioner.hpp"

#include <cmath>
#include <limits>

#include <Eigen/LU>

namespace campos::engine::position {

bool PositionOptions::IsValid(std::string* error) const {
  if (!(pixel_sigma_px > 0 && pixel_sigma_px < 1000)) {
    *error = "pixel_sigma_px must be above 0 and below 1000";
    return false;
  }
  if (!(max_range_m > 0 && std::isfinite(max_range_m))) {
    *error = "max_range_m must be a positive number of metres";
    return false;
  }
  return true;
}

Result<GroundPositioner> GroundPositioner::Create(const calib::Calibration& calibration,
                                                  const PositionOptions& options) {
  std::string why;
  if (!calibration.IsValid(&why)) return InvalidArgument("the calibration is not valid: " + why);
  if (!options.IsValid(&why)) return InvalidArgument(why);
  return GroundPositioner(calibration, options);
}

Result<GroundPoint> GroundPositioner::Locate(const Eigen::Vector2d& foot_px) const {
  const calib::CameraModel& cam = calibration_.camera;
  auto ground = cam.BackProjectToPlane(foot_px, calibration_.ground_z_m);
  if (!ground.ok()) return ground.status();
  GroundPoint out;
  out.xy_m = ground->head<2>();
  out.range_m = (ground.value() - cam.Centre()).norm();
  if (out.range_m > options_.max_range_m) {
    return OutOfRange("the foot pixel meets the ground " + std::to_string(out.range_m) +
                      " m from the camera, beyond max_range_m (near the horizon a pixel spans "
                      "too much ground)");
  }
  auto j = cam.PlaneJacobian(foot_px, calibration_.ground_z_m);
  if (!j.ok()) return j.status();
  const double s2 = options_.pixel_sigma_px * options_.pixel_sigma_px;
  out.covariance_m2 = s2 * j.value() * j->transpose();
  return out;
}

Result<GroundPoint> GroundPositioner::LocateUpright(const Eigen::Vector2d& foot_px,
                                                    const Eigen::Vector2d& head_px,
                                                    double assumed_height_m, double height_sigma_m,
                                                    double pixel_sigma_px) const {
  const double sigma = pixel_sigma_px > 0 ? pixel_sigma_px : options_.pixel_sigma_px;
  return LocateUpright(foot_px, head_px, assumed_height_m, height_sigma_m,
                       Eigen::Vector2d(sigma, sigma));
}

Result<GroundPoint> GroundPositioner::LocateUpright(const Eigen::Vector2d& foot_px,
                                                    const Eigen::Vector2d& head_px,
                                                    double assumed_height_m, double height_sigma_m,
                                                    const Eigen::Vector2d& pixel_sigma_uv) const {
  if (!(pixel_sigma_uv.minCoeff() > 0) || !pixel_sigma_uv.allFinite()) {
    return InvalidArgument("the pixel noise must be positive on both axes");
  }
  auto foot = Locate(foot_px);
  if (!foot.ok()) return foot;
  const Eigen::Matrix2d s2 = pixel_sigma_uv.cwiseProduct(pixel_sigma_uv).asDiagonal();
  const calib::CameraModel& cam = calibration_.camera;
  auto jf = cam.PlaneJacobian(foot_px, calibration_.ground_z_m);
  if (!jf.ok()) return jf.status();
  foot->covariance_m2 = jf.value() * s2 * jf->transpose();
  const double plane = calibration_.ground_z_m + assumed_height_m;
  auto head = cam.BackProjectToPlane(head_px, plane);
  auto j = cam.PlaneJacobian(head_px, plane);
  auto up = cam.BackProjectToPlane(head_px, plane + 0.05);
  auto down = cam.BackProjectToPlane(head_px, plane - 0.05);
  if (!head.ok() || !j.ok() || !up.ok() || !down.ok()) return foot;
  const Eigen::Vector2d dh = (up->head<2>() - down->head<2>()) / 0.1;  // d(X, Y)/d(height)
  const Eigen::Matrix2d head_cov =
      j.value() * s2 * j->transpose() + height_sigma_m * height_sigma_m * dh * dh.transpose();
  const Eigen::Matrix2d fi = foot->covariance_m2.inverse();
  const Eigen::Matrix2d hi = head_cov.inverse();
  if (!fi.allFinite() || !hi.allFinite()) return foot;
  GroundPoint out = foot.value();
  out.covariance_m2 = (fi + hi).inverse();
  out.xy_m = out.covariance_m2 * (fi * foot->xy_m + hi * head->head<2>());
  out.range_m =
      (Eigen::Vector3d(out.xy_m.x(), out.xy_m.y(), calibration_.ground_z_m) - cam.Centre()).norm();
  return out;
}

Result<TargetMeasure> GroundPositioner::Measure(const Eigen::Vector2d& foot_px,
                                                const Eigen::Vector2d& head_px,
                                                double width_px) const {
  auto ground = Locate(foot_px);
  if (!ground.ok()) return ground.status();
  const calib::CameraModel& cam = calibration_.camera;
  TargetMeasure out;
  out.ground = ground.value();
  const Eigen::Vector3d foot(out.ground.xy_m.x(), out.ground.xy_m.y(), calibration_.ground_z_m);
  out.height_m = std::numeric_limits<double>::quiet_NaN();
  if (head_px.allFinite()) {
    auto h = cam.HeightAbove(foot, head_px);
    if (h.ok()) out.height_m = h.value();
  }
  out.width_m = std::numeric_limits<double>::quiet_NaN();
  if (width_px > 0) {
    // Pinhole: an object of width W at depth Zc spans W fx / Zc pixels.
    const double depth = (cam.rotation * foot + cam.translation).z();
    out.width_m = width_px * depth / cam.intrinsics.fx;
  }
  return out;
}

}  // namespace campos::engine::position
