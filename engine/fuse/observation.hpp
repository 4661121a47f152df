// The message between a camera's pipeline and fusion: one positioned target of one camera at one
// capture time. A plain value with no pointers into either side, so that it can cross a process
// (a broker topic per site) as it is: every field is a number (the class an enumeration).
#pragma once

#include <cstdint>
#include <limits>

#include <Eigen/Core>

#include "engine/object_class.hpp"

namespace campos::engine::fuse {

struct WorldObservation {
  double time_s = 0;           // capture time, seconds, on one clock shared by the site's cameras
  std::int64_t camera_id = 0;  // the camera's id: the site's, or an offline tool's index
  long local_track_id = 0;     // the id its camera's tracker gave the target
  Eigen::Vector2d xy_m = Eigen::Vector2d::Zero();  // ground position, world frame, metres
  Eigen::Matrix2d covariance_m2 = Eigen::Matrix2d::Identity() * 0.01;  // of xy_m
  double height_m = std::numeric_limits<double>::quiet_NaN();          // NaN: unknown
  double width_m = std::numeric_limits<double>::quiet_NaN();
  ObjectClass cls = ObjectClass::kUnknown;  // its image track's class
};

}  // namespace campos::engine::fuse
