#include "engine/calib/calibration.hpp"

#include <cmath>

namespace campos::engine::calib {

bool Calibration::IsValid(std::string* error) const {
  if (!camera.IsValid(error)) return false;
  if (!std::isfinite(ground_z_m)) {
    *error = "ground_z_m must be a finite number of metres";
    return false;
  }
  return true;
}

const char* TerminationName(Termination t) {
  return t == Termination::kConvergence ? "convergence" : "no_convergence";
}

}  // namespace campos::engine::calib
