// OpenCV's MOG2 Gaussian-mixture background model (Zivkovic 2004/2006, after Stauffer and
// Grimson), the GMM the paper compares with, behind our BackgroundModel interface: the baseline.
#pragma once

#include <memory>
#include <string>

#include "engine/detect/background_model.hpp"

namespace campos::engine::detect {

struct Mog2Options {
  int history = 500;            // frames that shape the model (OpenCV's default)
  double var_threshold = 16.0;  // squared Mahalanobis distance to a component (OpenCV's default)
  bool detect_shadows = true;   // MOG2's own shadow marking; shadow pixels count as background
  bool grey = false;            // run on grey instead of BGR
  double learning_rate = -1.0;  // -1: automatic (1/min(frames, history))

  bool IsValid(std::string* error) const;
};

Result<std::unique_ptr<BackgroundModel>> CreateMog2(const Mog2Options& options);

}  // namespace campos::engine::detect
