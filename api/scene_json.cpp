#include "api/scene_json.hpp"

#include <fstream>
#include <set>
#include <sstream>

#include "api/calibration_json.hpp"

namespace campos::api {
namespace {

namespace sim = engine::sim;
using engine::Result;
using nlohmann::json;
using nlohmann::ordered_json;

// --- the scene JSON ----------------------------------------------------------------------------

// Reads optional fields into values that already hold their defaults; every fault is recorded
// with its JSON pointer.
class SceneReader {
 public:
  std::vector<FieldError> errors;

  void Fail(const std::string& field, const std::string& detail) {
    errors.push_back({field, detail});
  }

  // An object whose keys are all in `allowed`.
  bool Object(const json& v, const std::string& path, const std::set<std::string>& allowed) {
    if (!v.is_object()) {
      Fail(path, "must be an object");
      return false;
    }
    for (auto it = v.begin(); it != v.end(); ++it) {
      if (!allowed.count(it.key())) Fail(path + "/" + it.key(), "unknown field " + it.key());
    }
    return true;
  }

  const json* Find(const json& object, const char* key) {
    auto it = object.find(key);
    return it == object.end() ? nullptr : &*it;
  }

  void Number(const json& object, const char* key, const std::string& path, double* out) {
    const json* v = Find(object, key);
    if (v == nullptr) return;
    if (!v->is_number() || !std::isfinite(v->get<double>())) {
      Fail(path + "/" + key, std::string(key) + " must be a finite number");
      return;
    }
    *out = v->get<double>();
  }

  template <typename Int>
  void Integer(const json& object, const char* key, const std::string& path, Int* out) {
    const json* v = Find(object, key);
    if (v == nullptr) return;
    if (!v->is_number_integer()) {
      Fail(path + "/" + key, std::string(key) + " must be an integer");
      return;
    }
    const long long n = v->get<long long>();
    if (n < static_cast<long long>(std::numeric_limits<Int>::min()) ||
        n > static_cast<long long>(std::numeric_limits<Int>::max())) {
      Fail(path + "/" + key, std::string(key) + " is out of range");
      return;
    }
    *out = static_cast<Int>(n);
  }

  void String(const json& object, const char* key, const std::string& path, std::string* out) {
    const json* v = Find(object, key);
    if (v == nullptr) return;
    if (!v->is_string()) {
      Fail(path + "/" + key, std::string(key) + " must be a string");
      return;
    }
    *out = v->get<std::string>();
  }

  bool Numbers(const json& v, const std::string& path, std::size_t n, double* out) {
    if (!v.is_array() || v.size() != n) {
      Fail(path, "must be an array of " + std::to_string(n) + " numbers");
      return false;
    }
    for (std::size_t i = 0; i < n; ++i) {
      if (!v[i].is_number() || !std::isfinite(v[i].get<double>())) {
        Fail(path + "/" + std::to_string(i), "must be a finite number");
        return false;
      }
      out[i] = v[i].get<double>();
    }
    return true;
  }

  void Vector2(const json& object, const char* key, const std::string& path, Eigen::Vector2d* out) {
    const json* v = Find(object, key);
    double a[2];
    if (v != nullptr && Numbers(*v, path + "/" + key, 2, a)) *out = {a[0], a[1]};
  }

  void Vector3(const json& object, const char* key, const std::string& path, Eigen::Vector3d* out) {
    const json* v = Find(object, key);
    double a[3];
    if (v != nullptr && Numbers(*v, path + "/" + key, 3, a)) *out = {a[0], a[1], a[2]};
  }

  void Colour(const json& v, const std::string& path, cv::Scalar* out) {
    double a[3];
    if (!Numbers(v, path, 3, a)) return;
    for (double c : a) {
      if (c < 0 || c > 255) {
        Fail(path, "colour channels must be in [0, 255]");
        return;
      }
    }
    *out = {a[0], a[1], a[2]};
  }

  void Colour(const json& object, const char* key, const std::string& path, cv::Scalar* out) {
    if (const json* v = Find(object, key)) Colour(*v, path + "/" + key, out);
  }

  void ImageSize(const json& object, const char* key, const std::string& path, cv::Size* out) {
    const json* v = Find(object, key);
    if (v == nullptr) return;
    const std::string at = path + "/" + key;
    if (!Object(*v, at, {"width", "height"})) return;
    cv::Size s = *out;
    Integer(*v, "width", at, &s.width);
    Integer(*v, "height", at, &s.height);
    *out = s;
  }

  void Distortion(const json& object, const char* key, const std::string& path,
                  engine::calib::Distortion* out) {
    const json* v = Find(object, key);
    if (v == nullptr) return;
    const std::string at = path + "/" + key;
    if (!Object(*v, at, {"model", "k1", "k2", "p1", "p2", "k3"})) return;
    std::string model = engine::calib::DistortionModelName(out->model);
    String(*v, "model", at, &model);
    if (model == "none") {
      out->model = engine::calib::DistortionModel::kNone;
    } else if (model == "opencv") {
      out->model = engine::calib::DistortionModel::kOpenCv;
    } else if (model == "tsai") {
      out->model = engine::calib::DistortionModel::kTsai;
    } else {
      Fail(at + "/model", "model must be none, opencv or tsai");
    }
    Number(*v, "k1", at, &out->k1);
    Number(*v, "k2", at, &out->k2);
    Number(*v, "p1", at, &out->p1);
    Number(*v, "p2", at, &out->p2);
    Number(*v, "k3", at, &out->k3);
  }
};

void ReadCamera(SceneReader& rd, const json& v, const std::string& at, sim::SimCamera* camera) {
  if (!rd.Object(v, at,
                 {"name", "calibration", "image_size", "horizontal_fov_deg", "position_m",
                  "look_at_m", "distortion"})) {
    return;
  }
  rd.String(v, "name", at, &camera->name);
  if (camera->name.empty()) rd.Fail(at + "/name", "name is required");
  if (const json* c = rd.Find(v, "calibration")) {
    for (const char* other :
         {"image_size", "horizontal_fov_deg", "position_m", "look_at_m", "distortion"}) {
      if (v.contains(other)) {
        rd.Fail(at + "/" + other, std::string(other) + " goes with a camera placed by " +
                                      "position_m and look_at_m, not with a calibration");
      }
    }
    std::vector<FieldError> errors;
    auto calibration = api::ParseCalibration(*c, &errors);
    for (const FieldError& e : errors) rd.Fail(at + "/calibration" + e.field, e.detail);
    if (calibration) {
      if (calibration->ground_z_m != 0) {
        rd.Fail(at + "/calibration/ground_z_m", "the simulated ground is at Z = 0");
      }
      camera->model = calibration->camera;
    }
    return;
  }
  cv::Size size(640, 480);
  double fov = 70;
  Eigen::Vector3d position(0, 0, 0), look_at(0, 0, 0);
  engine::calib::Distortion distortion;
  rd.ImageSize(v, "image_size", at, &size);
  rd.Number(v, "horizontal_fov_deg", at, &fov);
  if (!v.contains("position_m") || !v.contains("look_at_m")) {
    rd.Fail(at, "a camera needs a calibration, or position_m and look_at_m");
    return;
  }
  rd.Vector3(v, "position_m", at, &position);
  rd.Vector3(v, "look_at_m", at, &look_at);
  rd.Distortion(v, "distortion", at, &distortion);
  if (!(fov > 10 && fov < 150)) {
    rd.Fail(at + "/horizontal_fov_deg", "horizontal_fov_deg must be in (10, 150)");
    return;
  }
  if (size.width < 16 || size.height < 16 || size.width > 8192 || size.height > 8192) {
    rd.Fail(at + "/image_size", "image_size must be 16 to 8192 pixels a side");
    return;
  }
  const Eigen::Vector3d view = look_at - position;
  if (view.norm() < 1e-6 || view.head<2>().norm() < 1e-3 * view.norm()) {
    rd.Fail(at + "/look_at_m", "look_at_m must differ from position_m and not be straight down");
    return;
  }
  camera->model = sim::CameraLookingAt(size, fov, position, look_at, distortion);
}

// Each part of the scene from its key of the scene JSON (absent: the defaults stay).
void ReadSite(SceneReader& rd, const json& j, sim::Scene* scene) {
  if (const json* v = rd.Find(j, "site"); v && rd.Object(*v, "/site", {"size_x_m", "size_y_m"})) {
    rd.Number(*v, "size_x_m", "/site", &scene->site.size_x_m);
    rd.Number(*v, "size_y_m", "/site", &scene->site.size_y_m);
  }
}

void ReadCameras(SceneReader& rd, const json& j, sim::Scene* scene, bool* explicit_cameras) {
  if (const json* v = rd.Find(j, "cameras")) {
    if (j.contains("auto_cameras")) {
      rd.Fail("/auto_cameras", "give cameras or auto_cameras, not both");
    }
    if (!v->is_array() || v->empty()) {
      rd.Fail("/cameras", "cameras must be a non-empty array");
    } else {
      *explicit_cameras = true;
      for (std::size_t i = 0; i < v->size(); ++i) {
        sim::SimCamera c;
        ReadCamera(rd, (*v)[i], "/cameras/" + std::to_string(i), &c);
        scene->cameras.push_back(c);
      }
    }
  }
}

void ReadAutoCameras(SceneReader& rd, const json& j, sim::CameraPlacement* placement) {
  if (const json* v = rd.Find(j, "auto_cameras");
      v && rd.Object(*v, "/auto_cameras",
                     {"count", "image_size", "horizontal_fov_deg", "min_height_m", "max_height_m",
                      "setback_m", "distortion", "name_prefix"})) {
    const std::string at = "/auto_cameras";
    rd.Integer(*v, "count", at, &placement->count);
    rd.ImageSize(*v, "image_size", at, &placement->image_size);
    rd.Number(*v, "horizontal_fov_deg", at, &placement->horizontal_fov_deg);
    rd.Number(*v, "min_height_m", at, &placement->min_height_m);
    rd.Number(*v, "max_height_m", at, &placement->max_height_m);
    rd.Number(*v, "setback_m", at, &placement->setback_m);
    rd.Distortion(*v, "distortion", at, &placement->distortion);
    rd.String(*v, "name_prefix", at, &placement->name_prefix);
  }
}

void ReadBoxes(SceneReader& rd, const json& j, sim::Scene* scene) {
  if (const json* v = rd.Find(j, "boxes")) {
    if (!v->is_array()) rd.Fail("/boxes", "boxes must be an array");
    for (std::size_t i = 0; v->is_array() && i < v->size(); ++i) {
      const std::string at = "/boxes/" + std::to_string(i);
      const json& b = (*v)[i];
      sim::StaticBox box;
      if (rd.Object(b, at,
                    {"centre_m", "length_m", "width_m", "height_m", "yaw_deg", "colour_bgr"})) {
        rd.Vector2(b, "centre_m", at, &box.centre_m);
        rd.Number(b, "length_m", at, &box.length_m);
        rd.Number(b, "width_m", at, &box.width_m);
        rd.Number(b, "height_m", at, &box.height_m);
        rd.Number(b, "yaw_deg", at, &box.yaw_deg);
        rd.Colour(b, "colour_bgr", at, &box.colour_bgr);
      }
      scene->boxes.push_back(box);
    }
  }
}

void ReadTrees(SceneReader& rd, const json& j, sim::Scene* scene) {
  if (const json* v = rd.Find(j, "trees")) {
    if (!v->is_array()) rd.Fail("/trees", "trees must be an array");
    for (std::size_t i = 0; v->is_array() && i < v->size(); ++i) {
      const std::string at = "/trees/" + std::to_string(i);
      const json& t = (*v)[i];
      sim::Tree tree;
      if (rd.Object(t, at,
                    {"position_m", "trunk_height_m", "trunk_radius_m", "crown_radius_m",
                     "crown_half_height_m", "sway_amplitude_m", "sway_period_s",
                     "sway_direction_deg", "crown_colour_bgr", "trunk_colour_bgr"})) {
        rd.Vector2(t, "position_m", at, &tree.position_m);
        rd.Number(t, "trunk_height_m", at, &tree.trunk_height_m);
        rd.Number(t, "trunk_radius_m", at, &tree.trunk_radius_m);
        rd.Number(t, "crown_radius_m", at, &tree.crown_radius_m);
        rd.Number(t, "crown_half_height_m", at, &tree.crown_half_height_m);
        rd.Number(t, "sway_amplitude_m", at, &tree.sway_amplitude_m);
        rd.Number(t, "sway_period_s", at, &tree.sway_period_s);
        rd.Number(t, "sway_direction_deg", at, &tree.sway_direction_deg);
        rd.Colour(t, "crown_colour_bgr", at, &tree.crown_colour_bgr);
        rd.Colour(t, "trunk_colour_bgr", at, &tree.trunk_colour_bgr);
      }
      scene->trees.push_back(tree);
    }
  }
}

void ReadTargets(SceneReader& rd, const json& j, sim::Scene* scene) {
  if (const json* v = rd.Find(j, "targets");
      v && rd.Object(*v, "/targets",
                     {"count", "min_speed_mps", "max_speed_mps", "min_height_m", "max_height_m",
                      "stop_probability", "min_stop_s", "max_stop_s", "min_waypoints",
                      "max_waypoints", "min_respawn_s", "max_respawn_s", "colours_bgr"})) {
    const std::string at = "/targets";
    sim::TargetOptions& t = scene->targets;
    rd.Integer(*v, "count", at, &t.count);
    rd.Number(*v, "min_speed_mps", at, &t.min_speed_mps);
    rd.Number(*v, "max_speed_mps", at, &t.max_speed_mps);
    rd.Number(*v, "min_height_m", at, &t.min_height_m);
    rd.Number(*v, "max_height_m", at, &t.max_height_m);
    rd.Number(*v, "stop_probability", at, &t.stop_probability);
    rd.Number(*v, "min_stop_s", at, &t.min_stop_s);
    rd.Number(*v, "max_stop_s", at, &t.max_stop_s);
    rd.Integer(*v, "min_waypoints", at, &t.min_waypoints);
    rd.Integer(*v, "max_waypoints", at, &t.max_waypoints);
    rd.Number(*v, "min_respawn_s", at, &t.min_respawn_s);
    rd.Number(*v, "max_respawn_s", at, &t.max_respawn_s);
    if (const json* c = rd.Find(*v, "colours_bgr")) {
      if (!c->is_array()) rd.Fail(at + "/colours_bgr", "colours_bgr must be an array");
      for (std::size_t i = 0; c->is_array() && i < c->size(); ++i) {
        cv::Scalar colour;
        rd.Colour((*c)[i], at + "/colours_bgr/" + std::to_string(i), &colour);
        t.colours_bgr.push_back(colour);
      }
    }
  }
}

void ReadLighting(SceneReader& rd, const json& j, sim::Scene* scene) {
  if (const json* v = rd.Find(j, "lighting");
      v && rd.Object(*v, "/lighting",
                     {"sun_azimuth_deg", "sun_elevation_deg", "ambient", "shadow_strength",
                      "shadow_softness", "illumination_amplitude", "illumination_period_s"})) {
    const std::string at = "/lighting";
    sim::Lighting& l = scene->lighting;
    rd.Number(*v, "sun_azimuth_deg", at, &l.sun_azimuth_deg);
    rd.Number(*v, "sun_elevation_deg", at, &l.sun_elevation_deg);
    rd.Number(*v, "ambient", at, &l.ambient);
    rd.Number(*v, "shadow_strength", at, &l.shadow_strength);
    rd.Number(*v, "shadow_softness", at, &l.shadow_softness);
    rd.Number(*v, "illumination_amplitude", at, &l.illumination_amplitude);
    rd.Number(*v, "illumination_period_s", at, &l.illumination_period_s);
  }
}

void ReadSensor(SceneReader& rd, const json& j, sim::Scene* scene) {
  if (const json* v = rd.Find(j, "sensor"); v && rd.Object(*v, "/sensor", {"noise_sigma"})) {
    rd.Number(*v, "noise_sigma", "/sensor", &scene->sensor.noise_sigma);
  }
}

void ReadGround(SceneReader& rd, const json& j, sim::Scene* scene) {
  if (const json* v = rd.Find(j, "ground");
      v && rd.Object(*v, "/ground", {"style", "tile_size_m", "texels_per_m", "margin_m"})) {
    const std::string at = "/ground";
    std::string style = sim::GroundStyleName(scene->ground.style);
    rd.String(*v, "style", at, &style);
    if (style == "tiles") {
      scene->ground.style = sim::GroundStyle::kTiles;
    } else if (style == "asphalt") {
      scene->ground.style = sim::GroundStyle::kAsphalt;
    } else if (style == "grass") {
      scene->ground.style = sim::GroundStyle::kGrass;
    } else {
      rd.Fail(at + "/style", "style must be tiles, asphalt or grass");
    }
    rd.Number(*v, "tile_size_m", at, &scene->ground.tile_size_m);
    rd.Number(*v, "texels_per_m", at, &scene->ground.texels_per_m);
    rd.Number(*v, "margin_m", at, &scene->ground.margin_m);
  }
}

}  // namespace

std::optional<sim::Scene> SceneFromJson(const json& j, std::vector<FieldError>* errors,
                                        bool* explicit_cameras, sim::CameraPlacement* placement) {
  SceneReader rd;
  sim::Scene s;
  *explicit_cameras = false;
  if (!rd.Object(j, "",
                 {"seed", "fps", "duration_s", "site", "cameras", "auto_cameras", "boxes", "trees",
                  "targets", "lighting", "sensor", "ground"})) {
    *errors = rd.errors;
    return std::nullopt;
  }
  rd.Integer(j, "seed", "", &s.seed);
  rd.Number(j, "fps", "", &s.fps);
  rd.Number(j, "duration_s", "", &s.duration_s);
  ReadSite(rd, j, &s);
  ReadCameras(rd, j, &s, explicit_cameras);
  ReadAutoCameras(rd, j, placement);
  ReadBoxes(rd, j, &s);
  ReadTrees(rd, j, &s);
  ReadTargets(rd, j, &s);
  ReadLighting(rd, j, &s);
  ReadSensor(rd, j, &s);
  ReadGround(rd, j, &s);
  *errors = rd.errors;
  if (!errors->empty()) return std::nullopt;
  return s;
}

namespace {

ordered_json Colour(const cv::Scalar& c) { return ordered_json::array({c[0], c[1], c[2]}); }

}  // namespace

ordered_json SceneToJson(const sim::Scene& s) {
  ordered_json j;
  j["seed"] = s.seed;
  j["fps"] = s.fps;
  j["duration_s"] = s.duration_s;
  j["site"] = {{"size_x_m", s.site.size_x_m}, {"size_y_m", s.site.size_y_m}};
  j["cameras"] = ordered_json::array();
  for (const sim::SimCamera& c : s.cameras) {
    j["cameras"].push_back(
        {{"name", c.name}, {"calibration", api::CalibrationToJson(sim::CalibrationOf(c))}});
  }
  j["boxes"] = ordered_json::array();
  for (const sim::StaticBox& b : s.boxes) {
    j["boxes"].push_back({{"centre_m", {b.centre_m.x(), b.centre_m.y()}},
                          {"length_m", b.length_m},
                          {"width_m", b.width_m},
                          {"height_m", b.height_m},
                          {"yaw_deg", b.yaw_deg},
                          {"colour_bgr", Colour(b.colour_bgr)}});
  }
  j["trees"] = ordered_json::array();
  for (const sim::Tree& t : s.trees) {
    j["trees"].push_back({{"position_m", {t.position_m.x(), t.position_m.y()}},
                          {"trunk_height_m", t.trunk_height_m},
                          {"trunk_radius_m", t.trunk_radius_m},
                          {"crown_radius_m", t.crown_radius_m},
                          {"crown_half_height_m", t.crown_half_height_m},
                          {"sway_amplitude_m", t.sway_amplitude_m},
                          {"sway_period_s", t.sway_period_s},
                          {"sway_direction_deg", t.sway_direction_deg},
                          {"crown_colour_bgr", Colour(t.crown_colour_bgr)},
                          {"trunk_colour_bgr", Colour(t.trunk_colour_bgr)}});
  }
  const sim::TargetOptions& t = s.targets;
  ordered_json colours = ordered_json::array();
  for (const cv::Scalar& c : t.colours_bgr) colours.push_back(Colour(c));
  j["targets"] = {{"count", t.count},
                  {"min_speed_mps", t.min_speed_mps},
                  {"max_speed_mps", t.max_speed_mps},
                  {"min_height_m", t.min_height_m},
                  {"max_height_m", t.max_height_m},
                  {"stop_probability", t.stop_probability},
                  {"min_stop_s", t.min_stop_s},
                  {"max_stop_s", t.max_stop_s},
                  {"min_waypoints", t.min_waypoints},
                  {"max_waypoints", t.max_waypoints},
                  {"min_respawn_s", t.min_respawn_s},
                  {"max_respawn_s", t.max_respawn_s},
                  {"colours_bgr", colours}};
  const sim::Lighting& l = s.lighting;
  j["lighting"] = {{"sun_azimuth_deg", l.sun_azimuth_deg},
                   {"sun_elevation_deg", l.sun_elevation_deg},
                   {"ambient", l.ambient},
                   {"shadow_strength", l.shadow_strength},
                   {"shadow_softness", l.shadow_softness},
                   {"illumination_amplitude", l.illumination_amplitude},
                   {"illumination_period_s", l.illumination_period_s}};
  j["sensor"] = {{"noise_sigma", s.sensor.noise_sigma}};
  j["ground"] = {{"style", sim::GroundStyleName(s.ground.style)},
                 {"tile_size_m", s.ground.tile_size_m},
                 {"texels_per_m", s.ground.texels_per_m},
                 {"margin_m", s.ground.margin_m}};
  return j;
}

Result<sim::Scene> ReadSceneFile(const std::string& path, int cameras, cv::Size image_size) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return engine::NotFound("cannot read '" + path + "'");
  std::ostringstream text;
  text << in.rdbuf();
  json j = json::parse(text.str(), nullptr, false);
  if (j.is_discarded()) return engine::InvalidArgument("scene " + path + " is not valid JSON");
  std::vector<FieldError> errors;
  bool explicit_cameras = false;
  sim::CameraPlacement placement;
  auto scene = SceneFromJson(j, &errors, &explicit_cameras, &placement);
  if (!scene) {
    std::string what = "scene " + path + ":";
    for (const auto& e : errors) {
      what += " " + (e.field.empty() ? "" : e.field + ": ") + e.detail + ";";
    }
    return engine::InvalidArgument(what);
  }
  std::string why;
  if (explicit_cameras && (cameras > 0 || image_size.area() > 0)) {
    return engine::InvalidArgument("--cameras and --size place cameras; scene " + path +
                                   " lists its own");
  }
  if (!explicit_cameras) {
    if (cameras > 0) placement.count = cameras;
    if (image_size.area() > 0) placement.image_size = image_size;
    if (!placement.IsValid(&why)) return engine::InvalidArgument("scene " + path + ": " + why);
    scene->cameras = sim::PlaceCameras(scene->site, placement);
  }
  if (!scene->IsValid(&why)) return engine::InvalidArgument("scene " + path + ": " + why);
  return *scene;
}

}  // namespace campos::api
