#include "api/vanishing_json.hpp"

#include "api/calibration_json.hpp"

#include <cmath>
#include <set>
#include <string>

#include <nlohmann/json.hpp>

namespace campos::api {
namespace {

using engine::calib::LineSegmentPx;
using engine::calib::WorldAxis;
using nlohmann::json;
using nlohmann::ordered_json;

bool FiniteNumber(const json& v) { return v.is_number() && std::isfinite(v.get<double>()); }

// [u1, v1, u2, v2] or [[u1, v1], [u2, v2]].
bool ReadSegment(const json& v, const std::string& field, LineSegmentPx* out,
                 std::vector<FieldError>* errors) {
  if (v.is_array() && v.size() == 4) {
    for (std::size_t i = 0; i < 4; ++i) {
      if (!FiniteNumber(v[i])) break;
      (*out)[i] = v[i].get<double>();
      if (i == 3) return true;
    }
  } else if (v.is_array() && v.size() == 2 && v[0].is_array() && v[1].is_array() &&
             v[0].size() == 2 && v[1].size() == 2 && FiniteNumber(v[0][0]) &&
             FiniteNumber(v[0][1]) && FiniteNumber(v[1][0]) && FiniteNumber(v[1][1])) {
    *out = {v[0][0].get<double>(), v[0][1].get<double>(), v[1][0].get<double>(),
            v[1][1].get<double>()};
    return true;
  }
  errors->push_back({field, "a segment is [u1, v1, u2, v2] (pixels, finite numbers)"});
  return false;
}

void ReadSet(const json& body, const char* key, bool required, std::vector<LineSegmentPx>* out,
             std::vector<FieldError>* errors) {
  auto it = body.find(key);
  if (it == body.end()) {
    if (required) errors->push_back({std::string("/") + key, std::string(key) + " is required"});
    return;
  }
  if (!it->is_array()) {
    errors->push_back({std::string("/") + key, std::string(key) + " must be a list of segments"});
    return;
  }
  for (std::size_t i = 0; i < it->size(); ++i) {
    LineSegmentPx s{};
    if (ReadSegment((*it)[i], std::string("/") + key + "/" + std::to_string(i), &s, errors)) {
      out->push_back(s);
    }
  }
}

}  // namespace

std::optional<engine::calib::VanishingInput> ParseVanishingLines(const json& body,
                                                                 cv::Size image_size,
                                                                 std::vector<FieldError>* errors) {
  const std::size_t before = errors->size();
  if (!body.is_object()) {
    errors->push_back({"", "the vanishing lines must be a JSON object"});
    return std::nullopt;
  }
  static const std::set<std::string> kKeys = {"x", "y", "z", "origin_px", "reference"};
  for (auto it = body.begin(); it != body.end(); ++it) {
    if (!kKeys.count(it.key())) errors->push_back({"/" + it.key(), "unknown field " + it.key()});
  }
  engine::calib::VanishingInput in;
  in.image_size = image_size;
  ReadSet(body, "x", true, &in.x_segments, errors);
  ReadSet(body, "y", true, &in.y_segments, errors);
  ReadSet(body, "z", false, &in.z_segments, errors);
  auto origin = body.find("origin_px");
  if (origin == body.end()) {
    errors->push_back({"/origin_px", "origin_px is required: the pixel of the world origin"});
  } else if (!origin->is_array() || origin->size() != 2 || !FiniteNumber((*origin)[0]) ||
             !FiniteNumber((*origin)[1])) {
    errors->push_back({"/origin_px", "origin_px must be [u, v] (pixels)"});
  } else {
    in.origin_px = {(*origin)[0].get<double>(), (*origin)[1].get<double>()};
  }
  auto ref = body.find("reference");
  if (ref == body.end()) {
    errors->push_back({"/reference",
                       "reference is required: a segment of known length or "
                       "the camera's height"});
  } else if (!ref->is_object()) {
    errors->push_back({"/reference", "reference must be an object"});
  } else if (ref->contains("camera_height_m")) {
    for (auto it = ref->begin(); it != ref->end(); ++it) {
      if (it.key() != "camera_height_m") {
        errors->push_back({"/reference/" + it.key(),
                           "unknown field " + it.key() + " (with camera_height_m, nothing else)"});
      }
    }
    const json& h = (*ref)["camera_height_m"];
    if (!FiniteNumber(h) || !(h.get<double>() > 0)) {
      errors->push_back({"/reference/camera_height_m", "camera_height_m must be positive"});
    } else {
      in.scale = engine::calib::ScaleReferenceKind::kCameraHeight;
      in.camera_height_m = h.get<double>();
    }
  } else {
    in.scale = engine::calib::ScaleReferenceKind::kSegment;
    for (auto it = ref->begin(); it != ref->end(); ++it) {
      if (it.key() != "axis" && it.key() != "segment_px" && it.key() != "length_m") {
        errors->push_back({"/reference/" + it.key(), "unknown field " + it.key()});
      }
    }
    auto axis = ref->find("axis");
    const std::string a = axis != ref->end() && axis->is_string() ? axis->get<std::string>() : "";
    if (a == "x") {
      in.reference.axis = WorldAxis::kX;
    } else if (a == "y") {
      in.reference.axis = WorldAxis::kY;
    } else if (a == "z") {
      in.reference.axis = WorldAxis::kZ;
    } else {
      errors->push_back({"/reference/axis", "axis must be \"x\", \"y\" or \"z\""});
    }
    auto seg = ref->find("segment_px");
    if (seg == ref->end()) {
      errors->push_back({"/reference/segment_px", "segment_px is required"});
    } else {
      ReadSegment(*seg, "/reference/segment_px", &in.reference.segment_px, errors);
    }
    auto len = ref->find("length_m");
    if (len == ref->end() || !FiniteNumber(*len) || !(len->get<double>() > 0)) {
      errors->push_back({"/reference/length_m", "length_m must be a positive number of metres"});
    } else {
      in.reference.length_m = len->get<double>();
    }
  }
  if (errors->size() != before) return std::nullopt;
  return in;
}

ordered_json VanishingReportToJson(const engine::calib::VanishingSolution& s) {
  ordered_json points = ordered_json::array();
  for (const auto& v : s.vanishing_points) {
    ordered_json p;
    p["axis"] = engine::calib::WorldAxisName(v.axis);
    p["segments"] = v.segments;
    p["finite"] = v.finite;
    p["pixel"] = v.finite ? ordered_json::array({JsonNumber(v.pixel.x()), JsonNumber(v.pixel.y())})
                          : ordered_json();
    p["distance_diagonals"] = JsonNumber(v.distance_diagonals);
    p["near_infinity"] = v.near_infinity;
    p["rms_residual_px"] = JsonNumber(v.rms_residual_px);
    p["direction_sigma_deg"] = JsonNumber(v.direction_sigma_deg);
    p["confidence"] = JsonNumber(v.confidence);
    points.push_back(p);
  }
  ordered_json out;
  out["vanishing_points"] = points;
  out["principal_point_estimated"] = s.principal_point_estimated;
  out["focal_sigma_px"] = JsonNumber(s.focal_sigma_px);
  out["principal_point_sigma_px"] = {JsonNumber(s.principal_point_sigma_px.x()),
                                     JsonNumber(s.principal_point_sigma_px.y())};
  return out;
}

}  // namespace campos::api
