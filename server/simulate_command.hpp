// `campos simulate --out DIR`: renders a simulated camera network (engine/sim) to files, with its
// exact ground truth: site.json (the site and every camera's calibration), one video (or image
// sequence) per camera, MOT ground truth per camera, the people's world positions, optionally
// per-pixel masks; and scene.json, the scene as rendered, which --scene reads back. The scene
// JSON format is in the command's --help.
#pragma once

#include <string>
#include <vector>

#include "engine/sim/scene.hpp"
#include "engine/status.hpp"

namespace campos::server {

int RunSimulate(const std::vector<std::string>& args);

// A scene file (the format in `campos simulate --help`), its cameras placed when it lists none
// (`cameras` > 0 and a non-empty `image_size` override its auto_cameras' count and size; with
// a file that lists its cameras they are refused), validated: what `campos simulate --scene`
// and a future `sim://SCENE` camera source read. InvalidArgument naming every field at fault
// (JSON pointers, or the scene's own field names), or the file's read error.
engine::Result<engine::sim::Scene> ReadSceneFile(const std::string& path, int cameras = 0,
                                                 cv::Size image_size = {});

}  // namespace campos::server
