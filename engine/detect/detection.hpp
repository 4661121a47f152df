// What the detection stage hands to tracking: one moving target in one frame, in pixels.
#pragma once

#include <opencv2/core/types.hpp>

#include "engine/object_class.hpp"

namespace campos::engine::detect {

struct Detection {
  cv::Rect2f box_px;        // left, top, width, height of the target's mask
  cv::Point2f centroid_px;  // centre of mass of the mask
  // Where the target touches the ground: the mean column of the mask's lowest rows, at the
  // lowest row (not the box's bottom centre: a stride or a carried bag moves that). Positioning
  // back-projects this point onto the ground plane.
  cv::Point2f foot_px;
  cv::Point2f head_px;  // the mean column of the mask's top rows, at the top row
  float area_px = 0;    // mask pixels
  // [0, 1]: how much of the box the mask fills (motion), or the class's confidence (a CNN)
  float score = 0;
  ObjectClass cls = ObjectClass::kUnknown;  // the motion detector's are all unknown
};

}  // namespace campos::engine::detect
