// Where each camera can see a person: the coverage model behind fusion's reporting policy
// (reporting.hpp), where a track seen by fewer cameras than can see its place is suspect.
//
// A camera sees a ground point when a person standing there (person_height_m tall) is in front of
// it, their middle is inside its image, and they are at least min_person_px tall in it, feet to
// head. The last test gives every camera a useful range from its own calibration: a camera whose
// image reaches far along its ground, to just under its horizon, sees there only people too small
// to detect, and must not veto the tracks that a nearer camera alone reports there. A camera may
// also set a range of its own (max_range_m: a wall, a fence, a view that is not the site's).
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "engine/calib/calibration.hpp"

namespace campos::engine::fuse {

struct CoverageOptions {
  double person_height_m = 1.7;
  // The smallest person, feet to head in pixels, a camera is counted on to detect. 30 px: the
  // bound of the far scale in Dollar et al.'s pedestrian detection evaluation (PAMI 2012), under
  // which detectors miss most people. Measured (docs/benchmarks.md, fusion): against no pixel
  // test, 30 px changes nothing on WILDTRACK or the simulator; 40 px cost our detector on the
  // simulator 0.006 MODA (0.700 -> 0.694: far cameras no longer veto people 30-40 px tall in
  // them, whom our detector does find).
  double min_person_px = 30;

  bool IsValid(std::string* error) const;
};

class CameraCoverage {
 public:
  // max_range_m: the largest ground distance from the point under the camera at which it sees
  // anyone (0: no limit of its own).
  CameraCoverage(const calib::Calibration& calibration, double max_range_m,
                 const CoverageOptions& options);

  bool Sees(const Eigen::Vector2d& xy_m) const;

  // How tall a person standing at xy_m is in the image, feet to head in pixels (0 when either
  // is behind the camera or cannot be projected).
  double PersonHeightPx(const Eigen::Vector2d& xy_m) const;

  // The ground distance from the point under the camera to xy_m.
  double GroundDistanceM(const Eigen::Vector2d& xy_m) const;

 private:
  calib::Calibration calibration_;
  Eigen::Vector2d under_m_;  // the ground point under the camera's centre
  double max_range_m_;
  CoverageOptions options_;
};

// How many of `cameras` see the ground point.
int CountSeeing(const std::vector<CameraCoverage>& cameras, const Eigen::Vector2d& xy_m);

}  // namespace campos::engine::fuse
