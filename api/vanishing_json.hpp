// The vanishing-line input of the fast calibration, as JSON (the `campos calibrate vanishing`
// file and the REST API's body), and its solution's report.
//   {"x": [[u1, v1, u2, v2], ...], "y": [...], "z": [...],          pixels; "z" optional
//    "origin_px": [u, v],                                            the world origin, on the
//    ground "reference": {"axis": "x", "segment_px": [[u1, v1], [u2, v2]], "length_m": L}
//             or {"camera_height_m": H}}
// The first x segment's direction (first point to second) is the world's +X.
#pragma once

#include <optional>
#include <vector>

#include <nlohmann/json_fwd.hpp>
#include <opencv2/core/types.hpp>

#include "api/problem.hpp"
#include "engine/calib/vanishing.hpp"

namespace campos::api {

// On failure the result is empty and `errors` names every field at fault.
std::optional<engine::calib::VanishingInput> ParseVanishingLines(const nlohmann::json& body,
                                                                 cv::Size image_size,
                                                                 std::vector<FieldError>* errors);

// The vanishing points (pixel or at infinity, residual, confidence) and the uncertainties.
nlohmann::ordered_json VanishingReportToJson(const engine::calib::VanishingSolution& solution);

}  // namespace campos::api
