#include "server/simulate_command.hpp"

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>
#include <optional>
#include <set>
#include <thread>

#include <nlohmann/json.hpp>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "api/calibration_json.hpp"
#include "engine/sim/live_scene.hpp"
#include "engine/sim/scene.hpp"
#include "server/config.hpp"  // ReadTextFile
#include "server/offline_io.hpp"
#include "server/progress.hpp"

namespace campos::server {
namespace {

namespace fs = std::filesystem;
namespace sim = engine::sim;
using engine::Result;
using engine::Status;
using nlohmann::json;
using nlohmann::ordered_json;

constexpr const char* kUsage =
    "Usage: campos simulate --out DIR [OPTIONS]\n\n"
    "Renders a simulated camera network (a paved site, walls and posts, a swaying tree, people\n"
    "walking, stopping, entering and leaving, their soft shadows, slow light changes, sensor\n"
    "noise, optional lens distortion) with its exact ground truth. Seeded: the same options give\n"
    "the same files. Writes into DIR:\n"
    "  site.json              the site's bounds and each camera's name, files and calibration\n"
    "                         (the calibration JSON of `campos calibrate`)\n"
    "  scene.json             the scene as rendered, in the format below (--scene reads it)\n"
    "  CAMERA.mp4             one H.264 video per camera (FFmpeg); if this machine cannot write\n"
    "                         H.264: MPEG-4 part 2 (.mp4), else Motion JPEG (.avi), said on "
    "stderr\n"
    "  CAMERA/%06d.png        instead of the video, with --images (frames from 000001)\n"
    "  gt/CAMERA.txt          MOT ground truth of the people each camera sees:\n"
    "                           frame,id,left,top,width,height,1,-1,-1,visibility\n"
    "                         frames from 1; pixels with (0, 0) the centre of the top-left one;\n"
    "                         the box of the whole projected body (hidden parts included), "
    "clipped\n"
    "                         to the image; visibility: the share of its pixels nothing nearer\n"
    "                         hides (people, walls, the tree)\n"
    "  gt/world.csv           frame,id,x,y,height of every person present (metres, world frame;\n"
    "                         people also walk up to 1.2 m outside the site to enter and leave)\n"
    "  gt/CAMERA-mask/%06d.png  with --masks: 255 on people's pixels (not their shadows)\n"
    "A progress bar and a summary go to stderr.\n\n"
    "Options:\n"
    "  --out DIR                where to write (made if missing)\n"
    "  --scene FILE.json        the scene (format below); without it, the default scene: a\n"
    "                           20 m x 15 m site with a wall, two posts and a tree\n"
    "  --cameras N              cameras placed around the site (default 4; not with a scene\n"
    "                           file that lists its cameras)\n"
    "  --targets M              people on the site at once (default 5)\n"
    "  --seconds S              duration (default 30)\n"
    "  --fps F                  frames per second (default 10)\n"
    "  --size WxH               image size of the placed cameras (default 640x480)\n"
    "  --seed K                 seed (default 1)\n"
    "  --masks                  also write the per-pixel masks\n"
    "  --images                 write PNG image sequences instead of videos\n"
    "  --stream CAMERA          instead of videos and ground truth, write CAMERA's frames to\n"
    "                           stdout in real time, for ever (raw BGR, 3 x width x height\n"
    "                           bytes a frame; the scene loops after --seconds): a live\n"
    "                           simulated camera for an encoder such as the compose demo's\n"
    "                           RTSP camera. DIR gets scene.json and site.json only\n"
    "  -h, --help               show this help\n"
    "The options override the scene file's values.\n\n"
    "Scene file: a JSON object; every key may be left out (its default is used; boxes and trees\n"
    "default to none); unknown keys are refused. Units: metres, seconds, degrees, colours as\n"
    "[blue, green, red] 0-255; world X, Y on the ground (Z = 0, up), the site [0, size_x_m] x\n"
    "[0, size_y_m].\n"
    "  {\"seed\": 1, \"fps\": 10, \"duration_s\": 30,\n"
    "   \"site\": {\"size_x_m\": 20, \"size_y_m\": 15},\n"
    "   \"cameras\": [                               cameras given one by one, either way:\n"
    "     {\"name\": \"gate\", \"calibration\": {...}},    a calibration JSON (ground_z_m 0)\n"
    "     {\"name\": \"pole\", \"image_size\": {\"width\": 640, \"height\": 480},\n"
    "      \"horizontal_fov_deg\": 70, \"position_m\": [10, -1, 5], \"look_at_m\": [10, 7.5, 0],\n"
    "      \"distortion\": {\"model\": \"opencv\", \"k1\": -0.2, \"k2\": 0, \"p1\": 0, \"p2\": 0,\n"
    "                     \"k3\": 0}}],\n"
    "   \"auto_cameras\": {\"count\": 4, \"image_size\": {...}, \"horizontal_fov_deg\": 70,\n"
    "     \"min_height_m\": 4, \"max_height_m\": 7, \"setback_m\": 1, \"distortion\": {...},\n"
    "     \"name_prefix\": \"cam\"},                 or placed evenly around the site, looking at\n"
    "                                              its centre (the default: 4 cameras)\n"
    "   \"boxes\": [{\"centre_m\": [6, 9.3], \"length_m\": 4, \"width_m\": 0.25, \"height_m\": "
    "1.2,\n"
    "              \"yaw_deg\": 10, \"colour_bgr\": [120, 140, 165]}],\n"
    "   \"trees\": [{\"position_m\": [17, 12], \"trunk_height_m\": 2.2, \"trunk_radius_m\": 0.15,\n"
    "              \"crown_radius_m\": 1.4, \"crown_half_height_m\": 1.1, \"sway_amplitude_m\": "
    "0.25,\n"
    "              \"sway_period_s\": 3, \"sway_direction_deg\": 20, \"crown_colour_bgr\": [...],\n"
    "              \"trunk_colour_bgr\": [...]}],\n"
    "   \"targets\": {\"count\": 5, \"min_speed_mps\": 0.8, \"max_speed_mps\": 1.6,\n"
    "     \"min_height_m\": 1.5, \"max_height_m\": 1.9, \"stop_probability\": 0.25,\n"
    "     \"min_stop_s\": 2, \"max_stop_s\": 8, \"min_waypoints\": 2, \"max_waypoints\": 5,\n"
    "     \"min_respawn_s\": 1, \"max_respawn_s\": 5, \"colours_bgr\": [[40, 40, 200], ...]},\n"
    "   \"lighting\": {\"sun_azimuth_deg\": 35, \"sun_elevation_deg\": 50, \"ambient\": 0.55,\n"
    "     \"shadow_strength\": 0.45, \"shadow_softness\": 0.02, \"illumination_amplitude\": 0.06,\n"
    "     \"illumination_period_s\": 60},\n"
    "   \"sensor\": {\"noise_sigma\": 2.5},\n"
    "   \"ground\": {\"style\": \"tiles\" | \"asphalt\" | \"grass\", \"tile_size_m\": 0.6,\n"
    "     \"texels_per_m\": 40, \"margin_m\": 10}}\n"
    "Exit codes: 0 done, 1 a file could not be read or written, 2 bad arguments or scene.\n";

int UsageError(const std::string& message) {
  return CommandUsageError("simulate", "simulate", message);
}

int Failure(const std::string& message) {
  std::fprintf(stderr, "campos simulate: %s\n", message.c_str());
  return 1;
}

bool ParseLong(const std::string& text, long lo, long hi, long* out) {
  long v = 0;
  auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (ec != std::errc() || end != text.data() + text.size() || v < lo || v > hi) return false;
  *out = v;
  return true;
}

bool ParseDouble(const std::string& text, double lo, double hi, double* out) {
  double v = 0;
  auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (ec != std::errc() || end != text.data() + text.size() || !std::isfinite(v) || v <= lo ||
      v > hi) {
    return false;
  }
  *out = v;
  return true;
}

bool ParseSize(const std::string& text, cv::Size* out) {
  int w = 0, h = 0;
  char x = 0, rest = 0;
  if (std::sscanf(text.c_str(), "%d%c%d%c", &w, &x, &h, &rest) != 3 || x != 'x' || w < 16 ||
      h < 16 || w > 8192 || h > 8192) {
    return false;
  }
  *out = {w, h};
  return true;
}

// --- the scene JSON ----------------------------------------------------------------------------

// Reads optional fields into values that already hold their defaults; every fault is recorded
// with its JSON pointer.
class SceneReader {
 public:
  std::vector<api::FieldError> errors;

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
    std::vector<api::FieldError> errors;
    auto calibration = api::ParseCalibration(*c, &errors);
    for (const api::FieldError& e : errors) rd.Fail(at + "/calibration" + e.field, e.detail);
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

// The scene from its JSON; `explicit_cameras` tells whether it listed its cameras.
std::optional<sim::Scene> ReadScene(const json& j, std::vector<api::FieldError>* errors,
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
  if (const json* v = rd.Find(j, "site"); v && rd.Object(*v, "/site", {"size_x_m", "size_y_m"})) {
    rd.Number(*v, "size_x_m", "/site", &s.site.size_x_m);
    rd.Number(*v, "size_y_m", "/site", &s.site.size_y_m);
  }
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
        s.cameras.push_back(c);
      }
    }
  }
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
      s.boxes.push_back(box);
    }
  }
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
      s.trees.push_back(tree);
    }
  }
  if (const json* v = rd.Find(j, "targets");
      v && rd.Object(*v, "/targets",
                     {"count", "min_speed_mps", "max_speed_mps", "min_height_m", "max_height_m",
                      "stop_probability", "min_stop_s", "max_stop_s", "min_waypoints",
                      "max_waypoints", "min_respawn_s", "max_respawn_s", "colours_bgr"})) {
    const std::string at = "/targets";
    sim::TargetOptions& t = s.targets;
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
  if (const json* v = rd.Find(j, "lighting");
      v && rd.Object(*v, "/lighting",
                     {"sun_azimuth_deg", "sun_elevation_deg", "ambient", "shadow_strength",
                      "shadow_softness", "illumination_amplitude", "illumination_period_s"})) {
    const std::string at = "/lighting";
    sim::Lighting& l = s.lighting;
    rd.Number(*v, "sun_azimuth_deg", at, &l.sun_azimuth_deg);
    rd.Number(*v, "sun_elevation_deg", at, &l.sun_elevation_deg);
    rd.Number(*v, "ambient", at, &l.ambient);
    rd.Number(*v, "shadow_strength", at, &l.shadow_strength);
    rd.Number(*v, "shadow_softness", at, &l.shadow_softness);
    rd.Number(*v, "illumination_amplitude", at, &l.illumination_amplitude);
    rd.Number(*v, "illumination_period_s", at, &l.illumination_period_s);
  }
  if (const json* v = rd.Find(j, "sensor"); v && rd.Object(*v, "/sensor", {"noise_sigma"})) {
    rd.Number(*v, "noise_sigma", "/sensor", &s.sensor.noise_sigma);
  }
  if (const json* v = rd.Find(j, "ground");
      v && rd.Object(*v, "/ground", {"style", "tile_size_m", "texels_per_m", "margin_m"})) {
    const std::string at = "/ground";
    std::string style = sim::GroundStyleName(s.ground.style);
    rd.String(*v, "style", at, &style);
    if (style == "tiles") {
      s.ground.style = sim::GroundStyle::kTiles;
    } else if (style == "asphalt") {
      s.ground.style = sim::GroundStyle::kAsphalt;
    } else if (style == "grass") {
      s.ground.style = sim::GroundStyle::kGrass;
    } else {
      rd.Fail(at + "/style", "style must be tiles, asphalt or grass");
    }
    rd.Number(*v, "tile_size_m", at, &s.ground.tile_size_m);
    rd.Number(*v, "texels_per_m", at, &s.ground.texels_per_m);
    rd.Number(*v, "margin_m", at, &s.ground.margin_m);
  }
  *errors = rd.errors;
  if (!errors->empty()) return std::nullopt;
  return s;
}

ordered_json Colour(const cv::Scalar& c) { return ordered_json::array({c[0], c[1], c[2]}); }

// The scene as rendered, cameras listed with their calibrations: ReadScene gives it back.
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

// --- outputs -----------------------------------------------------------------------------------

Status WriteText(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) return engine::Unavailable("cannot write " + path.string());
  out << text;
  out.flush();
  if (!out) return engine::ResourceExhausted("cannot write " + path.string() + " (disk full?)");
  return Status::Ok();
}

// The video codecs tried, best first.
struct Codec {
  const char* fourcc;
  const char* extension;
  const char* name;
};
constexpr Codec kCodecs[] = {
    {"avc1", ".mp4", "H.264 (avc1)"},
    {"mp4v", ".mp4", "MPEG-4 part 2 (mp4v)"},
    {"MJPG", ".avi", "Motion JPEG (MJPG)"},
};

// One camera's outputs.
struct CameraOutput {
  std::string name;
  std::string video;  // file name in DIR, or the image pattern "NAME/%06d.png"
  cv::VideoWriter writer;
  fs::path frames_dir;  // with --images
  fs::path mask_dir;    // with --masks
  std::ofstream gt;
};

cv::VideoWriter OpenWriter(const fs::path& path, const Codec& codec, double fps, cv::Size size) {
  cv::VideoWriter w;
  const int fourcc =
      cv::VideoWriter::fourcc(codec.fourcc[0], codec.fourcc[1], codec.fourcc[2], codec.fourcc[3]);
  w.open(path.string(), cv::CAP_FFMPEG, fourcc, fps, size, true);
  return w;
}

std::string FramePath(const fs::path& dir, long frame) {
  char name[32];
  std::snprintf(name, sizeof name, "%06ld.png", frame);
  return (dir / name).string();
}

}  // namespace

Result<sim::Scene> ReadSceneFile(const std::string& path, int cameras, cv::Size image_size) {
  auto text = ReadTextFile(path);
  if (!text.ok()) return text.status();
  json j = json::parse(text.value(), nullptr, false);
  if (j.is_discarded()) return engine::InvalidArgument("scene " + path + " is not valid JSON");
  std::vector<api::FieldError> errors;
  bool explicit_cameras = false;
  sim::CameraPlacement placement;
  auto scene = ReadScene(j, &errors, &explicit_cameras, &placement);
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

namespace {

// site.json: the site's bounds, and each camera's name, video, ground truth and calibration.
Status WriteSite(const sim::LiveScene& live, const fs::path& dir,
                 const std::vector<std::string>& videos, bool ground_truth) {
  const sim::Scene& scene = live.scene();
  ordered_json site;
  site["version"] = 1;
  site["site"] = {{"min_m", {0.0, 0.0}}, {"max_m", {scene.site.size_x_m, scene.site.size_y_m}}};
  site["fps"] = scene.fps;
  site["frames"] = live.frame_count();
  site["seed"] = scene.seed;
  if (ground_truth) site["world_truth"] = "gt/world.csv";
  site["cameras"] = ordered_json::array();
  for (int c = 0; c < live.camera_count(); ++c) {
    ordered_json camera = {{"name", live.camera(c).name},
                           {"video", videos[static_cast<std::size_t>(c)]}};
    if (ground_truth) camera["ground_truth"] = "gt/" + live.camera(c).name + ".txt";
    camera["calibration"] = api::CalibrationToJson(live.calibration(c));
    site["cameras"].push_back(std::move(camera));
  }
  return WriteText(dir / "site.json", site.dump(2) + "\n");
}

// --stream: frame floor(elapsed x fps) of one camera, raw BGR on stdout, paced in real time.
// A reader that falls behind (or is away: the pipe blocks) skips frames rather than lagging.
// Ends with 0 when stdout closes.
int StreamCamera(const sim::LiveScene& live, const fs::path& dir, const std::string& name) {
  auto index = live.CameraIndex(name);
  if (!index.ok()) return UsageError(index.status().message());
  std::vector<std::string> videos(static_cast<std::size_t>(live.camera_count()), "");
  videos[static_cast<std::size_t>(*index)] = "-";
  if (Status s = WriteSite(live, dir, videos, false); !s.ok()) return Failure(s.message());
  std::signal(SIGPIPE, SIG_IGN);
  const cv::Size size = live.camera(*index).model.image_size;
  std::fprintf(stderr,
               "campos simulate: streaming camera %s on stdout: %dx%d BGR (%d bytes a frame) at "
               "%g fps; the scene loops every %ld frames\n",
               name.c_str(), size.width, size.height, size.area() * 3, live.fps(),
               live.frame_count());
  using Clock = std::chrono::steady_clock;
  const Clock::time_point start = Clock::now();
  const double fps = live.fps();
  for (;;) {
    const double elapsed = std::chrono::duration<double>(Clock::now() - start).count();
    const long k = static_cast<long>(std::floor(elapsed * fps));
    auto f = live.Render(*index, k);
    if (!f.ok()) return Failure("frame " + std::to_string(k) + ": " + f.status().message());
    const cv::Mat& image = f->image;
    for (int row = 0; row < image.rows; ++row) {
      const std::size_t bytes = static_cast<std::size_t>(image.cols) * 3;
      if (std::fwrite(image.ptr(row), 1, bytes, stdout) != bytes) return 0;  // reader gone
    }
    if (std::fflush(stdout) != 0) return 0;
    std::this_thread::sleep_until(
        start + std::chrono::duration_cast<Clock::duration>(
                    std::chrono::duration<double>(static_cast<double>(k + 1) / fps)));
  }
}

}  // namespace

int RunSimulate(const std::vector<std::string>& args) {
  std::string out_dir;
  std::string scene_path;
  long cameras = -1, targets = -1, seed = -1;
  double seconds = -1, fps = -1;
  cv::Size size;
  bool masks = false, images = false;
  std::string stream_camera;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    std::string v;
    auto value = [&]() {
      if (i + 1 >= args.size()) return false;
      v = args[++i];
      return true;
    };
    if (a == "-h" || a == "--help") {
      std::fputs(kUsage, stdout);
      return 0;
    } else if (a == "--out") {
      if (!value() || v.empty()) return UsageError("--out needs a directory");
      out_dir = v;
    } else if (a == "--scene") {
      if (!value() || v.empty()) return UsageError("--scene needs a file");
      scene_path = v;
    } else if (a == "--cameras") {
      if (!value() || !ParseLong(v, 1, 64, &cameras)) return UsageError("--cameras needs 1 to 64");
    } else if (a == "--targets") {
      if (!value() || !ParseLong(v, 0, 200, &targets)) {
        return UsageError("--targets needs 0 to 200");
      }
    } else if (a == "--seconds") {
      if (!value() || !ParseDouble(v, 0, 86400, &seconds)) {
        return UsageError("--seconds needs a duration in (0, 86400]");
      }
    } else if (a == "--fps") {
      if (!value() || !ParseDouble(v, 0, 240, &fps)) return UsageError("--fps needs (0, 240]");
    } else if (a == "--size") {
      if (!value() || !ParseSize(v, &size)) {
        return UsageError("--size needs WIDTHxHEIGHT, 16 to 8192 pixels a side, such as 640x480");
      }
    } else if (a == "--seed") {
      if (!value() || !ParseLong(v, 0, 4294967295L, &seed)) {
        return UsageError("--seed needs a number in [0, 4294967295]");
      }
    } else if (a == "--masks") {
      masks = true;
    } else if (a == "--images") {
      images = true;
    } else if (a == "--stream") {
      if (!value() || v.empty()) return UsageError("--stream needs a camera name");
      stream_camera = v;
    } else {
      return UsageError("unexpected argument '" + a + "'");
    }
  }
  if (out_dir.empty()) return UsageError("--out DIR is required");
  if (!stream_camera.empty() && (images || masks)) {
    return UsageError("--stream writes frames to stdout: not with --images or --masks");
  }

  // The scene: the default one, or the file's, then the options over it.
  sim::Scene scene;
  if (scene_path.empty()) {
    scene = sim::DefaultScene(
        cameras > 0 ? static_cast<int>(cameras) : 4, targets >= 0 ? static_cast<int>(targets) : 5,
        seconds > 0 ? seconds : 30, fps > 0 ? fps : 10, size.area() > 0 ? size : cv::Size(640, 480),
        seed >= 0 ? static_cast<std::uint32_t>(seed) : 1);
  } else {
    auto read = ReadSceneFile(scene_path, static_cast<int>(std::max(0L, cameras)), size);
    if (!read.ok()) {
      if (read.status().code() == engine::StatusCode::kInvalidArgument) {
        return UsageError(read.status().message());
      }
      return Failure(read.status().message());
    }
    scene = std::move(read).value();
    if (targets >= 0) scene.targets.count = static_cast<int>(targets);
    if (seconds > 0) scene.duration_s = seconds;
    if (fps > 0) scene.fps = fps;
    if (seed >= 0) scene.seed = static_cast<std::uint32_t>(seed);
  }
  std::string why;
  if (!scene.IsValid(&why)) {
    return UsageError((scene_path.empty() ? "" : "scene " + scene_path + ": ") + why);
  }

  // The directories first: a bad --out fails before any rendering.
  const fs::path dir(out_dir);
  std::error_code ec;
  fs::create_directories(stream_camera.empty() ? dir / "gt" : dir, ec);
  if (ec) return Failure("cannot make " + (dir / "gt").string() + ": " + ec.message());
  for (const sim::SimCamera& c : scene.cameras) {
    if (images) fs::create_directories(dir / c.name, ec);
    if (!ec && masks) fs::create_directories(dir / "gt" / (c.name + "-mask"), ec);
    if (ec) return Failure("cannot make the directories of camera " + c.name + ": " + ec.message());
  }
  if (Status s = WriteText(dir / "scene.json", SceneToJson(scene).dump(2) + "\n"); !s.ok()) {
    return Failure(s.message());
  }

  auto live = sim::LiveScene::Create(scene);
  if (!live.ok()) return UsageError(live.status().message());
  if (!stream_camera.empty()) return StreamCamera(*live, dir, stream_camera);

  // One output per camera; the first camera finds the best codec this machine can write.
  std::vector<std::unique_ptr<CameraOutput>> outputs;
  const Codec* codec = nullptr;
  for (int c = 0; c < live->camera_count(); ++c) {
    auto o = std::make_unique<CameraOutput>();
    const sim::SimCamera& cam = live->camera(c);
    o->name = cam.name;
    if (images) {
      o->frames_dir = dir / cam.name;
      o->video = cam.name + "/%06d.png";
    } else {
      for (const Codec& k : kCodecs) {
        if (codec != nullptr && &k != codec) continue;
        const fs::path path = dir / (cam.name + k.extension);
        o->writer = OpenWriter(path, k, scene.fps, cam.model.image_size);
        if (o->writer.isOpened()) {
          if (codec == nullptr && &k != &kCodecs[0]) {
            std::fprintf(stderr,
                         "campos simulate: the H.264 (avc1) writer does not open on this "
                         "machine; writing %s\n",
                         k.name);
          }
          codec = &k;
          o->video = cam.name + k.extension;
          break;
        }
        std::error_code ignored;
        fs::remove(path, ignored);
      }
      if (!o->writer.isOpened()) {
        return Failure("cannot open a video writer for " + (dir / cam.name).string() +
                       " (tried H.264, MPEG-4 and Motion JPEG through FFmpeg)");
      }
    }
    if (masks) o->mask_dir = dir / "gt" / (cam.name + "-mask");
    o->gt.open(dir / "gt" / (cam.name + ".txt"), std::ios::trunc);
    if (!o->gt) return Failure("cannot write " + (dir / "gt" / (cam.name + ".txt")).string());
    outputs.push_back(std::move(o));
  }

  // site.json: what the rest of campos needs to use the output as a site.
  std::vector<std::string> videos;
  for (const auto& o : outputs) videos.push_back(o->video);
  if (Status s = WriteSite(*live, dir, videos, true); !s.ok()) return Failure(s.message());
  std::ofstream world(dir / "gt" / "world.csv", std::ios::trunc);
  if (!world) return Failure("cannot write " + (dir / "gt" / "world.csv").string());
  world << "frame,id,x,y,height\n";

  const long frames = live->frame_count();
  Progress progress("simulate", frames * live->camera_count());
  std::vector<double> ms;
  ms.reserve(static_cast<std::size_t>(frames * live->camera_count()));
  long boxes = 0;
  char line[200];
  const sim::RenderOptions options{masks};
  for (long k = 0; k < frames; ++k) {
    for (const sim::TargetState& p : live->People(k)) {
      std::snprintf(line, sizeof line, "%ld,%d,%.4f,%.4f,%.3f\n", k + 1, p.id, p.position_m.x(),
                    p.position_m.y(), p.height_m);
      world << line;
    }
    for (int c = 0; c < live->camera_count(); ++c) {
      CameraOutput& o = *outputs[static_cast<std::size_t>(c)];
      const auto t0 = std::chrono::steady_clock::now();
      auto f = live->Render(c, k, options);
      ms.push_back(
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
      if (!f.ok()) return Failure("frame " + std::to_string(k + 1) + ": " + f.status().message());
      if (images) {
        if (!cv::imwrite(FramePath(o.frames_dir, k + 1), f->image)) {
          return Failure("cannot write " + FramePath(o.frames_dir, k + 1));
        }
      } else {
        o.writer.write(f->image);
      }
      if (masks && !cv::imwrite(FramePath(o.mask_dir, k + 1), f->mask)) {
        return Failure("cannot write " + FramePath(o.mask_dir, k + 1));
      }
      for (const sim::TargetTruth& t : f->truth) {
        std::snprintf(line, sizeof line, "%ld,%d,%.2f,%.2f,%.2f,%.2f,1,-1,-1,%.3f\n", k + 1, t.id,
                      t.box_px.x, t.box_px.y, t.box_px.width, t.box_px.height, t.visibility);
        o.gt << line;
        ++boxes;
      }
      progress.Update(k * live->camera_count() + c + 1);
    }
  }
  progress.Finish(frames * live->camera_count());
  for (auto& o : outputs) {
    o->writer.release();
    o->gt.flush();
    if (!o->gt) return Failure("writing gt/" + o->name + ".txt failed");
  }
  world.flush();
  if (!world) return Failure("writing gt/world.csv failed");
  std::sort(ms.begin(), ms.end());
  const double median = ms.empty() ? 0 : ms[ms.size() / 2];
  const cv::Size first = live->camera(0).model.image_size;
  std::fprintf(stderr,
               "campos simulate: %d cameras x %ld frames (%dx%d, %g fps) in %s: %s, %ld "
               "ground-truth boxes, %d people; rendering %.2f ms per frame (median)\n",
               live->camera_count(), frames, first.width, first.height, scene.fps,
               dir.string().c_str(),
               images ? "PNG image sequences" : (std::string(codec->name) + " videos").c_str(),
               boxes, live->world().people(), median);
  return 0;
}

}  // namespace campos::server
