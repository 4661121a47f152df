// The JSON forms of control points and known segments, for the REST API's calibration solve
// (the `campos calibrate` commands read the same data as CSV: server/calibrate_command.cpp).
//   correspondences: [{"u": 512.5, "v": 300, "x": 1.5, "y": 2, "z": 0, "name": "tile A"}, ...]
//                    u, v pixels; x, y, z metres (world, Z up); name optional
//   segments:        [{"a_px": [u1, v1], "b_px": [u2, v2], "length_m": 2.5,
//                      "vertical": false, "name": "kerb"}, ...]
//                    vertical: b straight above a (a pole); default false (both on the ground)
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "api/problem.hpp"
#include "engine/calib/calibration.hpp"

namespace campos::api {

// `field` is the JSON pointer of `value` in the request body ("/correspondences"); errors name
// fields under it. On failure the result is empty and `errors` names every field at fault.
// Unnamed points are named by their index ("#3").
std::optional<std::vector<engine::calib::Correspondence>> ParseCorrespondences(
    const nlohmann::json& value, const std::string& field, std::vector<FieldError>* errors);

std::optional<std::vector<engine::calib::KnownSegment>> ParseKnownSegments(
    const nlohmann::json& value, const std::string& field, std::vector<FieldError>* errors);

}  // namespace campos::api
