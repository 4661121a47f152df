// `campos simulate --out DIR`: renders a simulated camera network (engine/sim) to files, with its
// exact ground truth: site.json (the site and every camera's calibration), one video (or image
// sequence) per camera, MOT ground truth per camera, the people's world positions, optionally
// per-pixel masks; and scene.json, the scene as rendered, which --scene reads back. The scene
// JSON format is in the command's --help.
#pragma once

#include <string>
#include <vector>

namespace campos::server::cli {

int RunSimulate(const std::vector<std::string>& args);

}  // namespace campos::server::cli
