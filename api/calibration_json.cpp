#include "api/calibration_json.hpp"

#include <cmath>
#include <set>
#include <string>

#include <nlohmann/json.hpp>

namespace campos::api {
namespace {

using engine::calib::Calibration;
using engine::calib::DistortionModel;
using nlohmann::json;
using nlohmann::ordered_json;

ordered_json Vec(const Eigen::VectorXd& v) {
  ordered_json a = ordered_json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) a.push_back(JsonNumber(v(i)));
  return a;
}

// Reads helpers: each records a FieldError and returns false when the value is missing or wrong.
struct Reader {
  std::vector<FieldError>* errors;

  bool Fail(const std::string& field, const std::string& detail) const {
    errors->push_back({field, detail});
    return false;
  }

  const json* Get(const json& object, const std::string& key, const std::string& path,
                  bool required = true) const {
    auto it = object.find(key);
    if (it == object.end()) {
      if (required) Fail(path + "/" + key, key + " is required");
      return nullptr;
    }
    return &*it;
  }

  bool Num(const json& object, const std::string& key, const std::string& path, double* out,
           bool required = true) const {
    const json* v = Get(object, key, path, required);
    if (v == nullptr) return !required;
    if (!v->is_number()) return Fail(path + "/" + key, key + " must be a number");
    *out = v->get<double>();
    if (!std::isfinite(*out)) return Fail(path + "/" + key, key + " must be finite");
    return true;
  }

  bool Object(const json& object, const std::string& key, const std::string& path,
              const std::set<std::string>& allowed, const json** out) const {
    const json* v = Get(object, key, path);
    if (v == nullptr) return false;
    if (!v->is_object()) return Fail(path + "/" + key, key + " must be an object");
    bool ok = true;
    for (auto it = v->begin(); it != v->end(); ++it) {
      if (!allowed.count(it.key())) {
        ok = Fail(path + "/" + key + "/" + it.key(), "unknown field " + it.key());
      }
    }
    *out = v;
    return ok;
  }

  bool Array(const json& v, const std::string& path, std::size_t n, double* out) const {
    if (!v.is_array() || v.size() != n) {
      return Fail(path, "must be an array of " + std::to_string(n) + " numbers");
    }
    for (std::size_t i = 0; i < n; ++i) {
      if (!v[i].is_number() || !std::isfinite(v[i].get<double>())) {
        return Fail(path + "/" + std::to_string(i), "must be a finite number");
      }
      out[i] = v[i].get<double>();
    }
    return true;
  }
};

}  // namespace

ordered_json JsonNumber(double v) { return std::isfinite(v) ? ordered_json(v) : ordered_json(); }

ordered_json CalibrationToJson(const Calibration& c) {
  const auto& cam = c.camera;
  ordered_json rotation = ordered_json::array();
  for (int r = 0; r < 3; ++r) rotation.push_back(Vec(cam.rotation.row(r).transpose()));
  ordered_json out;
  out["version"] = kCalibrationSchemaVersion;
  out["source"] = c.source;
  out["image_size"] = {{"width", cam.image_size.width}, {"height", cam.image_size.height}};
  out["intrinsics"] = {{"fx", cam.intrinsics.fx},
                       {"fy", cam.intrinsics.fy},
                       {"cx", cam.intrinsics.cx},
                       {"cy", cam.intrinsics.cy},
                       {"skew", cam.intrinsics.skew}};
  out["distortion"] = {{"model", engine::calib::DistortionModelName(cam.distortion.model)},
                       {"k1", cam.distortion.k1},
                       {"k2", cam.distortion.k2},
                       {"p1", cam.distortion.p1},
                       {"p2", cam.distortion.p2},
                       {"k3", cam.distortion.k3}};
  out["camera_from_world"] = {{"rotation", rotation}, {"translation_m", Vec(cam.translation)}};
  out["ground_z_m"] = c.ground_z_m;
  out["camera_centre_m"] = Vec(cam.Centre());
  return out;
}

std::optional<Calibration> ParseCalibration(const json& body, std::vector<FieldError>* errors) {
  const std::size_t before = errors->size();
  Reader rd{errors};
  if (!body.is_object()) {
    rd.Fail("", "a calibration must be a JSON object");
    return std::nullopt;
  }
  static const std::set<std::string> kTop = {
      "version",    "source",     "image_size",        "intrinsics",
      "distortion", "ground_z_m", "camera_from_world", "camera_centre_m",
      "summary",    "quality"};
  for (auto it = body.begin(); it != body.end(); ++it) {
    if (!kTop.count(it.key())) rd.Fail("/" + it.key(), "unknown field " + it.key());
  }
  Calibration c;
  if (const json* v = rd.Get(body, "version", "")) {
    if (!v->is_number_integer() || v->get<long long>() != kCalibrationSchemaVersion) {
      rd.Fail("/version", "version must be " + std::to_string(kCalibrationSchemaVersion));
    }
  }
  if (const json* v = rd.Get(body, "source", "", false)) {
    if (v->is_string()) {
      c.source = v->get<std::string>();
    } else {
      rd.Fail("/source", "source must be a string");
    }
  }
  const json* size = nullptr;
  if (rd.Object(body, "image_size", "", {"width", "height"}, &size)) {
    for (const char* key : {"width", "height"}) {
      const json* v = rd.Get(*size, key, "/image_size");
      if (v == nullptr) continue;
      if (!v->is_number_integer() || v->get<long long>() < 1 ||
          v->get<long long>() > engine::calib::kMaxImageSidePx) {
        rd.Fail(
            std::string("/image_size/") + key,
            std::string(key) + " must be 1 to " + std::to_string(engine::calib::kMaxImageSidePx));
        continue;
      }
      (std::string(key) == "width" ? c.camera.image_size.width : c.camera.image_size.height) =
          v->get<int>();
    }
  }
  const json* in = nullptr;
  if (rd.Object(body, "intrinsics", "", {"fx", "fy", "cx", "cy", "skew"}, &in)) {
    auto& k = c.camera.intrinsics;
    rd.Num(*in, "fx", "/intrinsics", &k.fx);
    rd.Num(*in, "fy", "/intrinsics", &k.fy);
    rd.Num(*in, "cx", "/intrinsics", &k.cx);
    rd.Num(*in, "cy", "/intrinsics", &k.cy);
    rd.Num(*in, "skew", "/intrinsics", &k.skew, false);
    if (!(k.fx > 0)) rd.Fail("/intrinsics/fx", "fx must be positive");
    if (!(k.fy > 0)) rd.Fail("/intrinsics/fy", "fy must be positive");
  }
  const json* dist = nullptr;
  if (rd.Object(body, "distortion", "", {"model", "k1", "k2", "p1", "p2", "k3"}, &dist)) {
    auto& d = c.camera.distortion;
    if (const json* m = rd.Get(*dist, "model", "/distortion")) {
      const std::string name = m->is_string() ? m->get<std::string>() : "";
      if (name == "none") {
        d.model = DistortionModel::kNone;
      } else if (name == "opencv") {
        d.model = DistortionModel::kOpenCv;
      } else if (name == "tsai") {
        d.model = DistortionModel::kTsai;
      } else {
        rd.Fail("/distortion/model", "model must be \"none\", \"opencv\" or \"tsai\"");
      }
    }
    rd.Num(*dist, "k1", "/distortion", &d.k1, false);
    rd.Num(*dist, "k2", "/distortion", &d.k2, false);
    rd.Num(*dist, "p1", "/distortion", &d.p1, false);
    rd.Num(*dist, "p2", "/distortion", &d.p2, false);
    rd.Num(*dist, "k3", "/distortion", &d.k3, false);
  }
  const json* pose = nullptr;
  if (rd.Object(body, "camera_from_world", "", {"rotation", "translation_m"}, &pose)) {
    if (const json* r = rd.Get(*pose, "rotation", "/camera_from_world")) {
      if (!r->is_array() || r->size() != 3) {
        rd.Fail("/camera_from_world/rotation", "rotation must be 3 rows of 3 numbers");
      } else {
        for (std::size_t i = 0; i < 3; ++i) {
          double row[3] = {0, 0, 0};
          if (rd.Array((*r)[i], "/camera_from_world/rotation/" + std::to_string(i), 3, row)) {
            for (int j = 0; j < 3; ++j) c.camera.rotation(static_cast<int>(i), j) = row[j];
          }
        }
      }
    }
    if (const json* t = rd.Get(*pose, "translation_m", "/camera_from_world")) {
      double v[3] = {0, 0, 0};
      if (rd.Array(*t, "/camera_from_world/translation_m", 3, v)) {
        c.camera.translation = Eigen::Vector3d(v[0], v[1], v[2]);
      }
    }
  }
  rd.Num(body, "ground_z_m", "", &c.ground_z_m, false);
  if (errors->size() == before) {
    std::string why;
    if (!c.IsValid(&why)) rd.Fail("", why);
  }
  if (errors->size() != before) return std::nullopt;
  return c;
}

ordered_json SummaryToJson(const engine::calib::SolverSummary& s) {
  ordered_json out;
  out["termination"] = engine::calib::TerminationName(s.termination);
  out["message"] = s.message;
  out["iterations"] = s.iterations;
  out["initial_rms_px"] = JsonNumber(s.initial_rms_px);
  out["final_rms_px"] = JsonNumber(s.final_rms_px);
  out["rejected"] = s.rejected;
  out["warnings"] = s.warnings;
  return out;
}

ordered_json QualityToJson(const engine::calib::QualityReport& q) {
  ordered_json points = ordered_json::array();
  for (const auto& p : q.points) {
    points.push_back({{"name", p.name},
                      {"pixel", Vec(p.pixel)},
                      {"world_m", Vec(p.world)},
                      {"projected_px", Vec(p.projected_px)},
                      {"reprojection_px", JsonNumber(p.reprojection_px)},
                      {"ground_error_m", JsonNumber(p.ground_error_m)},
                      {"inlier", p.inlier}});
  }
  ordered_json segments = ordered_json::array();
  for (const auto& s : q.segments) {
    segments.push_back({{"name", s.name},
                        {"length_m", JsonNumber(s.length_m)},
                        {"measured_m", JsonNumber(s.measured_m)},
                        {"error_m", JsonNumber(s.error_m)}});
  }
  ordered_json grid_values = ordered_json::array();
  for (double v : q.grid.metres) grid_values.push_back(JsonNumber(v));
  ordered_json out;
  out["rms_px"] = JsonNumber(q.rms_px);
  out["max_px"] = JsonNumber(q.max_px);
  out["rms_ground_m"] = JsonNumber(q.rms_ground_m);
  out["points"] = points;
  out["segments"] = segments;
  out["error_grid"] = {{"columns", q.grid.columns},
                       {"rows", q.grid.rows},
                       {"cell_px", q.grid.cell_px},
                       {"metres_per_px", grid_values}};
  return out;
}

}  // namespace campos::api
