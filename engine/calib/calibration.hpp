// A camera's calibration as campos keeps it, and what every solver returns besides it.
// Plain values: copyable, thread-compatible.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "engine/calib/camera_model.hpp"

namespace campos::engine::calib {

// The largest image side campos takes, pixels: what its calibration JSON reads
// (api/calibration_json.hpp), and so what an importer may return.
inline constexpr int kMaxImageSidePx = 100000;

struct Calibration {
  CameraModel camera;
  double ground_z_m = 0;  // height (world Z, metres) of the ground the camera's targets stand on
  std::string source;     // how it was made: "tsai View_001.xml", "points", "vanishing", ...

  bool IsValid(std::string* error) const;
};

enum class Termination {
  kConvergence,    // the solver met its tolerance
  kNoConvergence,  // it stopped at its iteration limit; the result may still be usable
};

const char* TerminationName(Termination t);  // "convergence", "no_convergence"

// What a solver did. A solver that cannot produce a calibration at all returns a Status instead.
struct SolverSummary {
  Termination termination = Termination::kConvergence;
  std::string message;  // one line a person can read: the method, and how it ended
  int iterations = 0;
  double initial_rms_px = 0;  // reprojection RMS before refinement (0 when not applicable)
  double final_rms_px = 0;
  std::vector<int> rejected;          // indices of the inputs that RANSAC rejected
  std::vector<std::string> warnings;  // usable, but look here (near-degenerate input, ...)
};

// One pixel <-> world pairing (a surveyed point, a control point clicked on the image).
struct Correspondence {
  Eigen::Vector2d pixel;  // pixels
  Eigen::Vector3d world;  // metres
  std::string name;       // optional, for reports
};

// A segment of known length for the paper's check: both ends on the ground, or (vertical) a
// on the ground and b straight above it (a pole, a door frame).
struct KnownSegment {
  Eigen::Vector2d a_px;
  Eigen::Vector2d b_px;
  double length_m = 0;
  bool vertical = false;
  std::string name;
};

}  // namespace campos::engine::calib
