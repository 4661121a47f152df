// Whether two detectors' outputs are the same, box for box: the boxes, scores and classes, in
// order, bit for bit (for determinism checks).
#pragma once

#include <vector>

#include "engine/detect/detection.hpp"

namespace campos::testing {

inline bool SameDetections(const std::vector<engine::detect::Detection>& a,
                           const std::vector<engine::detect::Detection>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (a[i].box_px != b[i].box_px || a[i].score != b[i].score || a[i].cls != b[i].cls) {
      return false;
    }
  }
  return true;
}

}  // namespace campos::testing
