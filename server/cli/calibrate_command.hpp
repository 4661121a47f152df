// The calibration commands: they read the inputs' files, call the engine's solvers and importers
// and write our calibration JSON (api/calibration_json.hpp). Each prints its quality report as
// JSON on standard output; an output file is written whole (through a temporary file and a
// rename) or not at all.
//   campos calibration import (--tsai FILE | --opencv-intrinsics FILE [--opencv-extrinsics FILE]
//                              | --homography FILE --image-size WxH) --out CAL.json
//   campos calibrate points | vanishing | chessboard ...
//   campos project --calibration CAL.json [--inverse]
#pragma once

#include <string>
#include <vector>

namespace campos::server::cli {

int RunCalibrationImport(const std::vector<std::string>& args);  // after "calibration"
int RunCalibrate(const std::vector<std::string>& args);
int RunProject(const std::vector<std::string>& args);

}  // namespace campos::server::cli
