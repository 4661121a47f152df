// The demo site `campos serve --demo` registers in an empty database: the four cameras of the
// simulated scene sim://demo with their exact calibrations, and PETS 2009 S2L1 View_001 (the
// real video, looping at its own frame rate) with its published Tsai calibration
// (PetsView001Calibration; tests/data/calib/SOURCE.md), moved 45 m east and 15 m north so that its
// ground lies beside the simulated site in the one world frame instead of on top of it.
#pragma once

#include <string>

#include "api/calibration_repository.hpp"
#include "api/camera_repository.hpp"
#include "api/site.hpp"
#include "engine/calib/calibration.hpp"
#include "engine/status.hpp"
#include "server/log.hpp"

namespace campos::server::cli {

struct DemoSummary {
  int cameras = 0;
  bool pets = false;      // View_001 was registered
  std::string pets_note;  // why not, when not
};

// Registers the demo cameras and their calibrations, and, when `site` (may be null) has no areas
// yet, the demo's site: the simulated yard's outline and its plan (rendered by the simulator,
// engine/sim/plan.hpp), and the ground PETS View_001 usefully sees (where a person is at least
// fusion's minimum height in its image) as a second area. Does nothing (and says so) when the
// repository already has cameras: a demo never mixes into an operator's site. `pets_video` is
// the path of View_001 (vtest.avi); when it does not exist the demo has the simulated cameras
// only.
// PETS 2009 View_001's published calibration, in the PETS world frame (not moved), carried by
// the binary as our calibration JSON (demo.cpp says where the numbers come from).
engine::Result<engine::calib::Calibration> PetsView001Calibration();

engine::Result<DemoSummary> SetUpDemo(api::CameraRepository* cameras,
                                      api::CalibrationRepository* calibrations,
                                      api::SiteRepository* site, const std::string& pets_video);

}  // namespace campos::server::cli
