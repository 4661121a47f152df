// The calibration JSON, the one format the rest of campos reads and writes (files written by the
// `campos calibrate` commands, the REST API's calibration resource). Schema version 1:
//   {"version": 1,
//    "source": "points",                                  how it was made (free text)
//    "image_size": {"width": 1280, "height": 720},       pixels
//    "intrinsics": {"fx": 1000, "fy": 1000, "cx": 639.5, "cy": 359.5, "skew": 0},   pixels
//    "distortion": {"model": "opencv", "k1": 0, "k2": 0, "p1": 0, "p2": 0, "k3": 0},
//                  model "none" | "opencv" (Brown-Conrady) | "tsai" (k1 only, normalised)
//    "camera_from_world": {"rotation": [[r00, r01, r02], [r10, ...], [...]],   X_c = R X_w + t
//                          "translation_m": [tx, ty, tz]},
//    "ground_z_m": 0,                                     the plane targets stand on
//    "camera_centre_m": [x, y, z]}                        derived; written, ignored on reading
// Outputs of a solve may add "summary" and "quality" objects; readers ignore them. Any other
// key is refused, so that a misspelt one does not pass silently.
#pragma once

#include <optional>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "api/problem.hpp"
#include "engine/calib/calibration.hpp"
#include "engine/calib/quality.hpp"

namespace campos::api {

inline constexpr int kCalibrationSchemaVersion = 1;

nlohmann::ordered_json CalibrationToJson(const engine::calib::Calibration& calibration);

// On failure the result is empty and `errors` names every field at fault (JSON pointers).
std::optional<engine::calib::Calibration> ParseCalibration(const nlohmann::json& body,
                                                           std::vector<FieldError>* errors);

// A number, or null when it is not finite (JSON has no NaN).
nlohmann::ordered_json JsonNumber(double value);

nlohmann::ordered_json SummaryToJson(const engine::calib::SolverSummary& summary);
// NaN values (a point behind the camera, a grid cell above the horizon) are written as null.
nlohmann::ordered_json QualityToJson(const engine::calib::QualityReport& quality);

}  // namespace campos::api
