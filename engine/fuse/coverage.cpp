#include "engine/fuse/coverage.hpp"

#include <cmath>

namespace campos::engine::fuse {

bool CoverageOptions::IsValid(std::string* error) const {
  if (!(person_height_m >= 0.5 && person_height_m <= 3)) {
    *error = "person_height_m must be from 0.5 to 3 metres";
    return false;
  }
  if (!(min_person_px >= 1 && min_person_px <= 10000)) {
    *error = "min_person_px must be from 1 to 10000 pixels";
    return false;
  }
  return true;
}

CameraCoverage::CameraCoverage(const calib::Calibration& calibration, double max_range_m,
                               const CoverageOptions& options)
    : calibration_(calibration),
      under_m_(calibration.camera.Centre().head<2>()),
      max_range_m_(max_range_m),
      options_(options) {}

double CameraCoverage::GroundDistanceM(const Eigen::Vector2d& xy_m) const {
  return (xy_m - under_m_).norm();
}

double CameraCoverage::PersonHeightPx(const Eigen::Vector2d& xy_m) const {
  const double z = calibration_.ground_z_m;
  auto feet = calibration_.camera.Project({xy_m.x(), xy_m.y(), z});
  auto head = calibration_.camera.Project({xy_m.x(), xy_m.y(), z + options_.person_height_m});
  if (!feet.ok() || !head.ok()) return 0;
  return (*head - *feet).norm();
}

bool CameraCoverage::Sees(const Eigen::Vector2d& xy_m) const {
  if (max_range_m_ > 0 && GroundDistanceM(xy_m) > max_range_m_) return false;
  const double z = calibration_.ground_z_m;
  auto middle = calibration_.camera.Project({xy_m.x(), xy_m.y(), z + options_.person_height_m / 2});
  if (!middle.ok()) return false;
  const cv::Size size = calibration_.camera.image_size;
  if (!(middle->x() >= 0 && middle->y() >= 0 && middle->x() < size.width &&
        middle->y() < size.height)) {
    return false;
  }
  return PersonHeightPx(xy_m) >= options_.min_person_px;
}

int CountSeeing(const std::vector<CameraCoverage>& cameras, const Eigen::Vector2d& xy_m) {
  int n = 0;
  for (const CameraCoverage& c : cameras) n += c.Sees(xy_m);
  return n;
}

}  // namespace campos::engine::fuse
