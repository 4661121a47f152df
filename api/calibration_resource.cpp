// A camera's calibrations:
//   PUT  /api/v1/cameras/{id}/calibration                      upload one; it becomes active
//   GET  /api/v1/cameras/{id}/calibration                      the active one
//   GET  /api/v1/cameras/{id}/calibration/history              every version, newest first
//   POST /api/v1/cameras/{id}/calibration/{version}/activate   roll back (or forward)
//   POST /api/v1/cameras/{id}/calibration/solve                points or vanishing lines; with
//                                                              "apply": true it is stored, active
// A calibration that cannot be used (not a rotation, a focal length <= 0, a number that is not
// finite, an image size other than the camera's frames) and a solve that fails are answered 422
// (application/problem+json naming the field); a refused request changes nothing.
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <set>

#include <Eigen/Dense>
#include <nlohmann/json.hpp>

#include "api/api.hpp"
#include "api/calibration_json.hpp"
#include "api/calibration_repository.hpp"
#include "api/camera.hpp"
#include "api/correspondence_json.hpp"
#include "api/live_view.hpp"
#include "api/problem.hpp"
#include "api/vanishing_json.hpp"
#include "engine/calib/points_solver.hpp"
#include "engine/calib/quality.hpp"
#include "engine/calib/vanishing.hpp"

namespace campos::api {
namespace {

using engine::calib::Calibration;
using nlohmann::json;
using nlohmann::ordered_json;

// The engine's own tolerance (CameraModel::IsValid): a stored calibration must be one the
// engine takes.
constexpr double kRotationTolerance = 1e-6;

Response NoSuchCamera(std::string_view id) {
  return Problem(ProblemKind::kNotFound, "no camera with id " + std::string(id.substr(0, 32)));
}

// 422 Unprocessable Content: the body is JSON, but not a calibration (or solve request) campos
// can use. Built on the invalid-field problem with its own status, type and title.
Response Unprocessable(std::vector<FieldError> errors) {
  std::string detail = errors.front().detail;
  if (!errors.front().field.empty()) detail = errors.front().field + ": " + detail;
  if (errors.size() > 1) detail += " (and " + std::to_string(errors.size() - 1) + " more)";
  Response r = Problem(ProblemKind::kInvalidField, std::move(detail), std::move(errors));
  json body = json::parse(r.body);
  body["type"] = "urn:campos:problem:unprocessable";
  body["title"] = "Unprocessable content";
  body["status"] = 422;
  r.status = 422;
  r.body = body.dump(-1, ' ', false, json::error_handler_t::replace);
  return r;
}

Response Unprocessable(std::string field, std::string detail) {
  return Unprocessable(std::vector<FieldError>{{std::move(field), std::move(detail)}});
}

// JSON has no NaN or infinity. A number literal beyond double's range (1e999) stands for one; the
// JSON parser refuses the whole body for it, so before parsing it becomes null, and the checks
// below then name its field.
std::string NullOverflowingNumbers(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  bool in_string = false;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (in_string) {
      out += c;
      if (c == '\\' && i + 1 < text.size()) {
        out += text[++i];
      } else if (c == '"') {
        in_string = false;
      }
    } else if (c == '"') {
      in_string = true;
      out += c;
    } else if (c == '-' || (c >= '0' && c <= '9')) {
      std::size_t end = i + 1;
      while (end < text.size() && std::strchr("0123456789+-.eE", text[end]) != nullptr) ++end;
      const std::string token = text.substr(i, end - i);
      out += std::isfinite(std::strtod(token.c_str(), nullptr)) ? token : "null";
      i = end - 1;
    } else {
      out += c;
    }
  }
  return out;
}

std::optional<json> ParseBody(const Request& request, Response* error) {
  Request copy = request;
  copy.body = NullOverflowingNumbers(request.body);
  return ParseJsonBody(copy, error);
}

// The camera exists: asked of the camera repository when there is one, else of the history.
engine::Status CameraExists(const ApiServices& services, std::int64_t id) {
  if (services.cameras != nullptr) return services.cameras->Get(id).status();
  return services.calibrations->History(id).status();
}

ordered_json StoredToJson(const StoredCalibration& c) {
  ordered_json out;
  out["camera_id"] = c.camera_id;
  out["version"] = c.version;
  out["active"] = c.active;
  out["method"] = c.method;
  out["created_at"] = FormatTimestamp(c.created_at_ms);
  out["calibration"] = CalibrationToJson(c.calibration);
  if (!c.quality_json.empty()) {
    ordered_json stored = ordered_json::parse(c.quality_json, nullptr, false);
    if (stored.is_object()) {
      for (const char* key : {"summary", "quality", "vanishing", "inputs"}) {
        if (stored.contains(key)) out[key] = stored[key];
      }
    }
  }
  return out;
}

// The checks ParseCalibration leaves to Calibration::IsValid (one message for the whole body),
// made again on the JSON so that the answer names the field: the rotation, and the distortion
// coefficients a model does not take. Only when the values are well-formed numbers (else
// ParseCalibration says so).
void CheckRotation(const json& body, std::vector<FieldError>* errors) {
  if (!body.is_object()) return;
  auto pose = body.find("camera_from_world");
  if (pose == body.end() || !pose->is_object()) return;
  auto rows = pose->find("rotation");
  if (rows == pose->end() || !rows->is_array() || rows->size() != 3) return;
  Eigen::Matrix3d r;
  for (int i = 0; i < 3; ++i) {
    const json& row = (*rows)[static_cast<std::size_t>(i)];
    if (!row.is_array() || row.size() != 3) return;
    for (int j = 0; j < 3; ++j) {
      const json& v = row[static_cast<std::size_t>(j)];
      if (!v.is_number() || !std::isfinite(v.get<double>())) return;
      r(i, j) = v.get<double>();
    }
  }
  const double off = (r * r.transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  char text[200];
  if (off > kRotationTolerance) {
    std::snprintf(text, sizeof text,
                  "rotation is not a rotation: R R^T differs from the identity by up to %.3g "
                  "(tolerance %g); give an orthonormal matrix",
                  off, kRotationTolerance);
    errors->push_back({"/camera_from_world/rotation", text});
  } else if (r.determinant() < 0) {
    errors->push_back({"/camera_from_world/rotation",
                       "rotation has determinant -1: a reflection, not a rotation (negate one "
                       "row to fix a flipped axis)"});
  }
}

// Merges ParseCalibration's errors with CheckRotation's: its whole-body message from IsValid
// about the rotation is replaced by the one that names the field; one about the distortion is
// given the distortion's field.
std::vector<FieldError> MergeErrors(std::vector<FieldError> parsed, std::vector<FieldError> own) {
  std::vector<FieldError> out = std::move(own);
  const bool rotation_named = !out.empty();
  for (FieldError& e : parsed) {
    if (e.field.empty() && e.detail.find("rotation") != std::string::npos && rotation_named) {
      continue;
    }
    if (e.field.empty() && e.detail.find("distortion") != std::string::npos) {
      e.field = "/distortion";
    }
    out.push_back(std::move(e));
  }
  return out;
}

// Parses and validates a calibration; `prefix` is its JSON pointer in the body.
std::optional<Calibration> ParseValidCalibration(const json& value, const std::string& prefix,
                                                 std::vector<FieldError>* errors) {
  std::vector<FieldError> parsed;
  std::optional<Calibration> c = ParseCalibration(value, &parsed);
  std::vector<FieldError> own;
  CheckRotation(value, &own);
  if (c && own.empty()) return c;
  for (FieldError& e : MergeErrors(std::move(parsed), std::move(own))) {
    // A null where a number belongs is a NaN or an infinity that JSON cannot carry.
    bool is_null = false;
    try {
      const json::json_pointer pointer(e.field);
      is_null = !e.field.empty() && value.contains(pointer) && value.at(pointer).is_null();
    } catch (const json::exception&) {
    }
    if (is_null) {
      e.detail = e.field.substr(e.field.rfind('/') + 1) +
                 " is not a finite number (JSON has no NaN or infinity: null, or a number beyond "
                 "the range of a double, stands for one)";
    }
    errors->push_back({prefix + e.field, std::move(e.detail)});
  }
  return std::nullopt;
}

// A calibration for another image size than the camera delivers would position every target
// wrongly: refused when the running camera's frame size is known.
void CheckFrameSize(const ApiServices& services, std::int64_t id, cv::Size size,
                    const std::string& field, std::vector<FieldError>* errors) {
  if (services.live == nullptr) return;
  std::optional<std::pair<int, int>> frames = services.live->FrameSize(id);
  if (!frames || (frames->first == size.width && frames->second == size.height)) return;
  errors->push_back(
      {field, "the image size " + std::to_string(size.width) + "x" + std::to_string(size.height) +
                  " is not the camera's: its frames are " + std::to_string(frames->first) + "x" +
                  std::to_string(frames->second)});
}

std::optional<cv::Size> ParseImageSize(const json& body, std::vector<FieldError>* errors) {
  auto it = body.find("image_size");
  if (it == body.end()) {
    errors->push_back({"/image_size", "image_size is required: {\"width\": W, \"height\": H}"});
    return std::nullopt;
  }
  int wh[2] = {0, 0};
  bool ok = it->is_object();
  if (!ok) errors->push_back({"/image_size", "image_size must be {\"width\": W, \"height\": H}"});
  for (int k = 0; ok && k < 2; ++k) {
    const char* key = k == 0 ? "width" : "height";
    auto v = it->find(key);
    if (v == it->end() || !v->is_number_integer() || v->get<long long>() < 1 ||
        v->get<long long>() > 100000) {
      errors->push_back({std::string("/image_size/") + key,
                         std::string(key) + " must be a whole number of pixels, 1 to 100000"});
      ok = false;
    } else {
      wh[k] = v->get<int>();
    }
  }
  if (ok && it->size() != 2) {
    errors->push_back({"/image_size", "image_size has only width and height"});
    ok = false;
  }
  if (!ok) return std::nullopt;
  return cv::Size(wh[0], wh[1]);
}

// A solver's failure: the request was understood but its data cannot give a calibration.
Response SolverFailed(const engine::Status& s, const std::string& field) {
  using engine::StatusCode;
  if (s.code() == StatusCode::kInvalidArgument || s.code() == StatusCode::kOutOfRange ||
      s.code() == StatusCode::kFailedPrecondition) {
    return Unprocessable(field, "the solver failed: " + s.message());
  }
  return ProblemFromStatus(s);
}

// What a solve produced, whichever the method.
struct Solved {
  Calibration calibration;
  engine::calib::SolverSummary summary;
  engine::calib::QualityReport quality;
  ordered_json vanishing;  // null unless method vanishing
};

std::optional<bool> ReadBool(const json& body, const char* key, bool fallback,
                             std::vector<FieldError>* errors) {
  auto it = body.find(key);
  if (it == body.end()) return fallback;
  if (!it->is_boolean()) {
    errors->push_back({std::string("/") + key, std::string(key) + " must be true or false"});
    return std::nullopt;
  }
  return it->get<bool>();
}

std::optional<double> ReadNumber(const json& body, const char* key, double fallback,
                                 std::vector<FieldError>* errors) {
  auto it = body.find(key);
  if (it == body.end()) return fallback;
  if (!it->is_number() || !std::isfinite(it->get<double>())) {
    errors->push_back({std::string("/") + key, std::string(key) + " must be a finite number"});
    return std::nullopt;
  }
  return it->get<double>();
}

Response Solve(const ApiServices& services, std::int64_t id, const json& body) {
  std::vector<FieldError> errors;
  if (!body.is_object()) return Unprocessable("", "the body must be a JSON object");
  static const std::set<std::string> kPointsKeys = {
      "method",       "image_size", "correspondences", "intrinsics", "ransac",
      "threshold_px", "ground_z_m", "apply",           "check",      "segments"};
  static const std::set<std::string> kVanishingKeys = {"method", "image_size", "lines",
                                                       "apply",  "check",      "segments"};
  auto method_it = body.find("method");
  std::string method;
  if (method_it == body.end()) {
    errors.push_back({"/method", "method is required: \"points\" or \"vanishing\""});
  } else if (!method_it->is_string() || (*method_it != "points" && *method_it != "vanishing")) {
    errors.push_back({"/method", "method must be \"points\" or \"vanishing\""});
  } else {
    method = method_it->get<std::string>();
  }
  if (!method.empty()) {
    const auto& allowed = method == "points" ? kPointsKeys : kVanishingKeys;
    for (auto it = body.begin(); it != body.end(); ++it) {
      if (allowed.count(it.key())) continue;
      const bool other = kPointsKeys.count(it.key()) || kVanishingKeys.count(it.key());
      errors.push_back({"/" + it.key(), other ? it.key() + " is not an input of method " + method
                                              : "unknown field " + it.key()});
    }
  }
  std::optional<cv::Size> size = ParseImageSize(body, &errors);
  if (size) CheckFrameSize(services, id, *size, "/image_size", &errors);
  std::optional<bool> apply = ReadBool(body, "apply", false, &errors);
  std::vector<engine::calib::Correspondence> check;
  if (auto it = body.find("check"); it != body.end()) {
    if (auto c = ParseCorrespondences(*it, "/check", &errors)) check = std::move(*c);
  }
  std::vector<engine::calib::KnownSegment> segments;
  if (auto it = body.find("segments"); it != body.end()) {
    if (auto s = ParseKnownSegments(*it, "/segments", &errors)) segments = std::move(*s);
  }
  if (!errors.empty() || method.empty()) return Unprocessable(std::move(errors));

  Solved solved;
  if (method == "points") {
    std::vector<engine::calib::Correspondence> points;
    if (auto it = body.find("correspondences"); it == body.end()) {
      errors.push_back({"/correspondences", "correspondences is required for method points"});
    } else if (auto c = ParseCorrespondences(*it, "/correspondences", &errors)) {
      points = std::move(*c);
    }
    std::optional<Calibration> intrinsics;
    if (auto it = body.find("intrinsics"); it != body.end()) {
      intrinsics = ParseValidCalibration(*it, "/intrinsics", &errors);
    }
    engine::calib::PointsOptions options;
    std::optional<bool> ransac = ReadBool(body, "ransac", options.ransac, &errors);
    std::optional<double> threshold =
        ReadNumber(body, "threshold_px", options.ransac_threshold_px, &errors);
    std::optional<double> ground = ReadNumber(body, "ground_z_m", options.ground_z_m, &errors);
    if (!errors.empty()) return Unprocessable(std::move(errors));
    options.ransac = *ransac;
    options.ransac_threshold_px = *threshold;
    options.ground_z_m = *ground;
    std::string why;
    if (!options.IsValid(&why)) return Unprocessable("", why);
    auto result = engine::calib::SolvePoints(*size, points,
                                             intrinsics ? &intrinsics->camera : nullptr, options);
    if (!result.ok()) return SolverFailed(result.status(), "/correspondences");
    solved.calibration = std::move(result->calibration);
    solved.summary = std::move(result->summary);
    solved.quality = std::move(result->quality);
  } else {
    std::optional<engine::calib::VanishingInput> input;
    if (auto it = body.find("lines"); it == body.end()) {
      errors.push_back({"/lines", "lines is required for method vanishing"});
    } else {
      std::vector<FieldError> line_errors;
      input = ParseVanishingLines(*it, *size, &line_errors);
      for (FieldError& e : line_errors) errors.push_back({"/lines" + e.field, e.detail});
    }
    if (!errors.empty()) return Unprocessable(std::move(errors));
    auto result = engine::calib::SolveFromVanishingPoints(*input);
    if (!result.ok()) return SolverFailed(result.status(), "/lines");
    solved.vanishing = VanishingReportToJson(*result);
    solved.calibration = std::move(result->calibration);
    solved.summary = std::move(result->summary);
    solved.quality = std::move(result->quality);
  }
  // Independent check points replace the report over the solve's own inputs (as `campos
  // calibration import --check` does); known segments are measured and added.
  if (!check.empty()) solved.quality = engine::calib::Assess(solved.calibration, check, {});
  if (!segments.empty()) {
    auto measured = engine::calib::Assess(solved.calibration, {}, segments);
    for (auto& s : measured.segments) solved.quality.segments.push_back(std::move(s));
  }

  ordered_json report;
  report["summary"] = SummaryToJson(solved.summary);
  report["quality"] = QualityToJson(solved.quality);
  if (!solved.vanishing.is_null()) report["vanishing"] = solved.vanishing;

  ordered_json answer;
  answer["calibration"] = CalibrationToJson(solved.calibration);
  for (auto it = report.begin(); it != report.end(); ++it) answer[it.key()] = it.value();
  answer["applied"] = *apply;
  if (*apply) {
    // The inputs go with the version, so that re-editing it starts from them.
    ordered_json stored_report = report;
    json inputs = body;
    inputs.erase("apply");
    stored_report["inputs"] = inputs;
    engine::Result<StoredCalibration> stored =
        services.calibrations->Add(id, solved.calibration, method, stored_report.dump(), true);
    if (!stored.ok()) return ProblemFromStatus(stored.status());
    answer["version"] = stored->version;
  }
  return JsonResponse(200, answer);
}

}  // namespace

void AddCalibrationRoutes(Router* router, const ApiServices& services) {
  if (services.calibrations == nullptr) return;
  CalibrationRepository* calibrations = services.calibrations;
  const std::string item = std::string(kApiPrefix) + "/cameras/{id}/calibration";

  router->Add(
      "PUT", item, [services, calibrations](const Request& request, const PathParams& params) {
        std::optional<std::int64_t> id = ParseId(params.Get("id"));
        if (!id) return NoSuchCamera(params.Get("id"));
        if (engine::Status s = CameraExists(services, *id); !s.ok()) return ProblemFromStatus(s);
        Response error;
        std::optional<json> body = ParseBody(request, &error);
        if (!body) return error;
        std::vector<FieldError> errors;
        std::optional<Calibration> c = ParseValidCalibration(*body, "", &errors);
        if (c) CheckFrameSize(services, *id, c->camera.image_size, "/image_size", &errors);
        if (!errors.empty()) return Unprocessable(std::move(errors));
        engine::Result<StoredCalibration> stored = calibrations->Add(*id, *c, "upload", "", true);
        if (!stored.ok()) return ProblemFromStatus(stored.status());
        Response response = JsonResponse(201, StoredToJson(*stored));
        response.headers.emplace_back("Location", std::string(kApiPrefix) + "/cameras/" +
                                                      std::to_string(*id) + "/calibration");
        return response;
      });

  router->Add("GET", item, [services, calibrations](const Request&, const PathParams& params) {
    std::optional<std::int64_t> id = ParseId(params.Get("id"));
    if (!id) return NoSuchCamera(params.Get("id"));
    if (engine::Status s = CameraExists(services, *id); !s.ok()) return ProblemFromStatus(s);
    engine::Result<StoredCalibration> active = calibrations->Active(*id);
    if (active.status().code() == engine::StatusCode::kNotFound) {
      const std::string base = std::string(kApiPrefix) + "/cameras/" + std::to_string(*id);
      return Problem(ProblemKind::kNotFound,
                     "camera " + std::to_string(*id) +
                         " has no active calibration: upload one with PUT " + base +
                         "/calibration, solve one with POST " + base +
                         "/calibration/solve and \"apply\": true, or activate a stored version");
    }
    if (!active.ok()) return ProblemFromStatus(active.status());
    return JsonResponse(200, StoredToJson(*active));
  });

  router->Add("GET", item + "/history", [calibrations](const Request&, const PathParams& params) {
    std::optional<std::int64_t> id = ParseId(params.Get("id"));
    if (!id) return NoSuchCamera(params.Get("id"));
    engine::Result<std::vector<StoredCalibration>> history = calibrations->History(*id);
    if (!history.ok()) return ProblemFromStatus(history.status());
    ordered_json items = ordered_json::array();
    ordered_json active_version;  // null when none is active
    for (const StoredCalibration& c : *history) {
      if (c.active) active_version = c.version;
      items.push_back(StoredToJson(c));
    }
    return JsonResponse(200, {{"camera_id", *id},
                              {"active_version", active_version},
                              {"calibrations", std::move(items)}});
  });

  router->Add("POST", item + "/{version}/activate",
              [calibrations](const Request&, const PathParams& params) {
                std::optional<std::int64_t> id = ParseId(params.Get("id"));
                if (!id) return NoSuchCamera(params.Get("id"));
                std::optional<std::int64_t> version = ParseId(params.Get("version"));
                if (!version || *version > std::numeric_limits<int>::max()) {
                  return Problem(ProblemKind::kNotFound,
                                 "no calibration version " +
                                     std::string(params.Get("version").substr(0, 32)) +
                                     ": versions are whole numbers from 1");
                }
                engine::Result<StoredCalibration> active =
                    calibrations->Activate(*id, static_cast<int>(*version));
                if (!active.ok()) return ProblemFromStatus(active.status());
                return JsonResponse(200, StoredToJson(*active));
              });

  router->Add("POST", item + "/solve",
              [services](const Request& request, const PathParams& params) {
                std::optional<std::int64_t> id = ParseId(params.Get("id"));
                if (!id) return NoSuchCamera(params.Get("id"));
                if (engine::Status s = CameraExists(services, *id); !s.ok()) {
                  return ProblemFromStatus(s);
                }
                Response error;
                std::optional<json> body = ParseBody(request, &error);
                if (!body) return error;
                return Solve(services, *id, *body);
              });
}

}  // namespace campos::api
