// The scene file of the simulator (the format `campos simulate --help` prints): a JSON object
// whose every key may be left out, turned into an engine::sim::Scene with every fault named by
// its JSON pointer, and the scene as rendered written back in the same format. Read by
// `campos simulate --scene` and by the `sim://SCENE` camera source.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "api/problem.hpp"
#include "engine/sim/scene.hpp"
#include "engine/status.hpp"

namespace campos::api {

// The scene from its JSON, or nothing with `errors` naming every field at fault.
// `explicit_cameras` tells whether it listed its cameras; `placement` is its auto_cameras.
std::optional<engine::sim::Scene> SceneFromJson(const nlohmann::json& j,
                                                std::vector<FieldError>* errors,
                                                bool* explicit_cameras,
                                                engine::sim::CameraPlacement* placement);

// The scene as rendered, cameras listed with their calibrations: SceneFromJson gives it back.
nlohmann::ordered_json SceneToJson(const engine::sim::Scene& scene);

// A scene file, its cameras placed when it lists none (`cameras` > 0 and a non-empty
// `image_size` override its auto_cameras' count and size; with a file that lists its cameras
// they are refused), validated. InvalidArgument naming every field at fault (JSON pointers, or
// the scene's own field names), or the file's read error.
engine::Result<engine::sim::Scene> ReadSceneFile(const std::string& path, int cameras = 0,
                                                 cv::Size image_size = {});

}  // namespace campos::api
