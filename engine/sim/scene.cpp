#include "engine/sim/scene.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <set>

namespace campos::engine::sim {
namespace {

bool Fail(std::string* error, const std::string& why) {
  if (error != nullptr) *error = why;
  return false;
}

bool Finite(double v) { return std::isfinite(v); }

// v finite and lo <= v <= hi.
bool InRange(double v, double lo, double hi) { return Finite(v) && v >= lo && v <= hi; }

std::string Num(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%g", v);
  return text;
}

// "name must be in [lo, hi]".
bool CheckRange(std::string* error, const std::string& name, double v, double lo, double hi) {
  if (InRange(v, lo, hi)) return true;
  return Fail(error,
              name + " must be a number in [" + Num(lo) + ", " + Num(hi) + "], not " + Num(v));
}

bool CheckColour(std::string* error, const std::string& name, const cv::Scalar& c) {
  for (int i = 0; i < 3; ++i) {
    if (!InRange(c[i], 0, 255)) return Fail(error, name + " channels must be in [0, 255]");
  }
  return true;
}

bool CheckOrder(std::string* error, const std::string& lo_name, double lo,
                const std::string& hi_name, double hi) {
  if (lo <= hi) return true;
  return Fail(error, hi_name + " must be at least " + lo_name);
}

// Prefixes a nested message with the path of the thing that holds it.
bool Nested(std::string* error, const std::string& prefix, bool ok, const std::string& inner) {
  if (ok) return true;
  return Fail(error, prefix + inner);
}

}  // namespace

bool Site::IsValid(std::string* error) const {
  return CheckRange(error, "site.size_x_m", size_x_m, 1, 1000) &&
         CheckRange(error, "site.size_y_m", size_y_m, 1, 1000);
}

bool SimCamera::IsValid(std::string* error) const {
  if (name.empty() || name.size() > 64) {
    return Fail(error, "name must have 1 to 64 characters");
  }
  for (char c : name) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '_' || c == '-';
    if (!ok) return Fail(error, "name '" + name + "' may hold only letters, digits, '_' and '-'");
  }
  std::string why;
  if (!model.IsValid(&why)) return Fail(error, "model: " + why);
  if (model.image_size.width > 8192 || model.image_size.height > 8192) {
    return Fail(error, "model: the image may be at most 8192 pixels a side");
  }
  if (!(model.Centre().z() > 0.05)) {
    return Fail(error, "model: the camera centre must be above the ground (Z > 0.05 m)");
  }
  return true;
}

calib::CameraModel CameraLookingAt(cv::Size image_size, double horizontal_fov_deg,
                                   const Eigen::Vector3d& centre_m, const Eigen::Vector3d& target_m,
                                   const calib::Distortion& distortion) {
  calib::CameraModel m;
  m.image_size = image_size;
  const double f = 0.5 * image_size.width / std::tan(0.5 * horizontal_fov_deg * M_PI / 180.0);
  m.intrinsics = {f, f, 0.5 * (image_size.width - 1), 0.5 * (image_size.height - 1), 0};
  m.distortion = distortion;
  m.rotation = calib::LookAtRotation(centre_m, target_m);
  m.translation = -m.rotation * centre_m;
  return m;
}

bool CameraPlacement::IsValid(std::string* error) const {
  if (count < 1 || count > 64) return Fail(error, "auto_cameras.count must be in [1, 64]");
  if (image_size.width < 16 || image_size.height < 16 || image_size.width > 8192 ||
      image_size.height > 8192) {
    return Fail(error, "auto_cameras.image_size must be 16 to 8192 pixels a side");
  }
  if (!(Finite(horizontal_fov_deg) && horizontal_fov_deg > 10 && horizontal_fov_deg < 150)) {
    return Fail(error, "auto_cameras.horizontal_fov_deg must be in (10, 150)");
  }
  if (!CheckRange(error, "auto_cameras.min_height_m", min_height_m, 0.5, 100) ||
      !CheckRange(error, "auto_cameras.max_height_m", max_height_m, 0.5, 100) ||
      !CheckOrder(error, "auto_cameras.min_height_m", min_height_m, "auto_cameras.max_height_m",
                  max_height_m) ||
      !CheckRange(error, "auto_cameras.setback_m", setback_m, 0, 100)) {
    return false;
  }
  calib::CameraModel probe;
  probe.image_size = image_size;
  probe.intrinsics = {100, 100, 0, 0, 0};
  probe.distortion = distortion;
  std::string why;
  if (!probe.IsValid(&why)) return Fail(error, "auto_cameras.distortion: " + why);
  if (name_prefix.empty() || name_prefix.size() > 32) {
    return Fail(error, "auto_cameras.name_prefix must have 1 to 32 characters");
  }
  return true;
}

std::vector<SimCamera> PlaceCameras(const Site& site, const CameraPlacement& placement) {
  std::vector<SimCamera> cameras;
  const double w = site.size_x_m;
  const double h = site.size_y_m;
  const double perimeter = 2 * (w + h);
  const Eigen::Vector3d look_at(0.5 * w, 0.5 * h, 0);
  for (int i = 0; i < placement.count; ++i) {
    // Arc length from the middle of the south edge, anticlockwise (east edge next).
    double s = std::fmod(0.5 * w + perimeter * i / placement.count, perimeter);
    Eigen::Vector2d p;
    Eigen::Vector2d outward;
    if (s < w) {
      p = {s, 0};
      outward = {0, -1};
    } else if (s < w + h) {
      p = {w, s - w};
      outward = {1, 0};
    } else if (s < 2 * w + h) {
      p = {w - (s - w - h), h};
      outward = {0, 1};
    } else {
      p = {0, h - (s - 2 * w - h)};
      outward = {-1, 0};
    }
    p += placement.setback_m * outward;
    const double t = placement.count == 1 ? 0.5 : static_cast<double>(i) / (placement.count - 1);
    const double z = placement.min_height_m + t * (placement.max_height_m - placement.min_height_m);
    SimCamera c;
    c.name = placement.name_prefix + std::to_string(i + 1);
    c.model = CameraLookingAt(placement.image_size, placement.horizontal_fov_deg,
                              Eigen::Vector3d(p.x(), p.y(), z), look_at, placement.distortion);
    cameras.push_back(std::move(c));
  }
  return cameras;
}

bool StaticBox::IsValid(std::string* error) const {
  if (!centre_m.allFinite()) return Fail(error, "centre_m must be finite numbers");
  if (!(length_m > 0 && length_m <= 1000 && width_m > 0 && width_m <= 1000 && height_m > 0 &&
        height_m <= 1000)) {
    return Fail(error, "length_m, width_m and height_m must be in (0, 1000]");
  }
  if (!Finite(yaw_deg)) return Fail(error, "yaw_deg must be a finite number");
  return CheckColour(error, "colour_bgr", colour_bgr);
}

bool Tree::IsValid(std::string* error) const {
  if (!position_m.allFinite()) return Fail(error, "position_m must be finite numbers");
  if (!(trunk_height_m > 0 && trunk_height_m <= 100)) {
    return Fail(error, "trunk_height_m must be in (0, 100]");
  }
  if (!(trunk_radius_m > 0 && trunk_radius_m <= 10)) {
    return Fail(error, "trunk_radius_m must be in (0, 10]");
  }
  if (!(crown_radius_m > 0 && crown_radius_m <= 50 && crown_half_height_m > 0 &&
        crown_half_height_m <= 50)) {
    return Fail(error, "crown_radius_m and crown_half_height_m must be in (0, 50]");
  }
  if (!CheckRange(error, "sway_amplitude_m", sway_amplitude_m, 0, 10)) return false;
  if (!(sway_period_s > 0 && sway_period_s <= 1000)) {
    return Fail(error, "sway_period_s must be in (0, 1000]");
  }
  if (!Finite(sway_direction_deg)) return Fail(error, "sway_direction_deg must be finite");
  return CheckColour(error, "crown_colour_bgr", crown_colour_bgr) &&
         CheckColour(error, "trunk_colour_bgr", trunk_colour_bgr);
}

bool TargetOptions::IsValid(std::string* error) const {
  if (count < 0 || count > 200) return Fail(error, "targets.count must be in [0, 200]");
  if (!CheckRange(error, "targets.min_speed_mps", min_speed_mps, 0.1, 5) ||
      !CheckRange(error, "targets.max_speed_mps", max_speed_mps, 0.1, 5) ||
      !CheckOrder(error, "targets.min_speed_mps", min_speed_mps, "targets.max_speed_mps",
                  max_speed_mps) ||
      !CheckRange(error, "targets.min_height_m", min_height_m, 0.5, 2.5) ||
      !CheckRange(error, "targets.max_height_m", max_height_m, 0.5, 2.5) ||
      !CheckOrder(error, "targets.min_height_m", min_height_m, "targets.max_height_m",
                  max_height_m) ||
      !CheckRange(error, "targets.stop_probability", stop_probability, 0, 1) ||
      !CheckRange(error, "targets.min_stop_s", min_stop_s, 0, 3600) ||
      !CheckRange(error, "targets.max_stop_s", max_stop_s, 0, 3600) ||
      !CheckOrder(error, "targets.min_stop_s", min_stop_s, "targets.max_stop_s", max_stop_s) ||
      !CheckRange(error, "targets.min_respawn_s", min_respawn_s, 0, 3600) ||
      !CheckRange(error, "targets.max_respawn_s", max_respawn_s, 0, 3600) ||
      !CheckOrder(error, "targets.min_respawn_s", min_respawn_s, "targets.max_respawn_s",
                  max_respawn_s)) {
    return false;
  }
  if (min_waypoints < 1 || min_waypoints > 1000 || max_waypoints < 1 || max_waypoints > 1000) {
    return Fail(error, "targets.min_waypoints and targets.max_waypoints must be in [1, 1000]");
  }
  if (!CheckOrder(error, "targets.min_waypoints", min_waypoints, "targets.max_waypoints",
                  max_waypoints)) {
    return false;
  }
  for (std::size_t i = 0; i < colours_bgr.size(); ++i) {
    if (!CheckColour(error, "targets.colours_bgr[" + std::to_string(i) + "]", colours_bgr[i])) {
      return false;
    }
  }
  return true;
}

Eigen::Vector3d Lighting::SunDirection() const {
  const double a = sun_azimuth_deg * M_PI / 180.0;
  const double e = sun_elevation_deg * M_PI / 180.0;
  return {std::cos(e) * std::cos(a), std::cos(e) * std::sin(a), std::sin(e)};
}

bool Lighting::IsValid(std::string* error) const {
  if (!Finite(sun_azimuth_deg)) return Fail(error, "lighting.sun_azimuth_deg must be finite");
  if (!CheckRange(error, "lighting.sun_elevation_deg", sun_elevation_deg, 5, 90) ||
      !CheckRange(error, "lighting.ambient", ambient, 0, 1) ||
      !CheckRange(error, "lighting.shadow_strength", shadow_strength, 0, 1) ||
      !CheckRange(error, "lighting.shadow_softness", shadow_softness, 0, 0.5) ||
      !CheckRange(error, "lighting.illumination_amplitude", illumination_amplitude, 0, 0.5)) {
    return false;
  }
  if (!(illumination_period_s > 0 && illumination_period_s <= 1e6)) {
    return Fail(error, "lighting.illumination_period_s must be in (0, 1e6]");
  }
  return true;
}

bool Sensor::IsValid(std::string* error) const {
  return CheckRange(error, "sensor.noise_sigma", noise_sigma, 0, 50);
}

const char* GroundStyleName(GroundStyle style) {
  switch (style) {
    case GroundStyle::kTiles:
      return "tiles";
    case GroundStyle::kAsphalt:
      return "asphalt";
    case GroundStyle::kGrass:
      return "grass";
  }
  return "tiles";
}

bool Ground::IsValid(std::string* error) const {
  return CheckRange(error, "ground.tile_size_m", tile_size_m, 0.1, 10) &&
         CheckRange(error, "ground.texels_per_m", texels_per_m, 5, 200) &&
         CheckRange(error, "ground.margin_m", margin_m, 0, 500);
}

long Scene::FrameCount() const {
  if (!Finite(duration_s) || !Finite(fps)) return 1;
  return std::max(1L, std::lround(duration_s * fps));
}

bool Scene::IsValid(std::string* error) const {
  std::string why;
  if (!site.IsValid(error)) return false;
  if (cameras.empty() || cameras.size() > 64) {
    return Fail(error, "cameras must hold 1 to 64 cameras");
  }
  std::set<std::string> names;
  for (std::size_t i = 0; i < cameras.size(); ++i) {
    const std::string at = "cameras[" + std::to_string(i) + "].";
    if (!Nested(error, at, cameras[i].IsValid(&why), why)) return false;
    if (!names.insert(cameras[i].name).second) {
      return Fail(error, at + "name '" + cameras[i].name + "' is used by another camera");
    }
  }
  for (std::size_t i = 0; i < boxes.size(); ++i) {
    if (!Nested(error, "boxes[" + std::to_string(i) + "].", boxes[i].IsValid(&why), why)) {
      return false;
    }
  }
  for (std::size_t i = 0; i < trees.size(); ++i) {
    if (!Nested(error, "trees[" + std::to_string(i) + "].", trees[i].IsValid(&why), why)) {
      return false;
    }
  }
  if (!targets.IsValid(error) || !lighting.IsValid(error) || !sensor.IsValid(error) ||
      !ground.IsValid(error)) {
    return false;
  }
  const double texels_x = (site.size_x_m + 2 * ground.margin_m) * ground.texels_per_m;
  const double texels_y = (site.size_y_m + 2 * ground.margin_m) * ground.texels_per_m;
  if (texels_x > 8192 || texels_y > 8192) {
    return Fail(error,
                "ground.texels_per_m: the ground texture (site plus 2 ground.margin_m) would be "
                "more than 8192 texels a side; lower ground.texels_per_m or ground.margin_m");
  }
  if (!(Finite(fps) && fps > 0 && fps <= 240)) return Fail(error, "fps must be in (0, 240]");
  if (!(Finite(duration_s) && duration_s > 0 && duration_s <= 86400)) {
    return Fail(error, "duration_s must be in (0, 86400]");
  }
  if (duration_s * fps > 1e7) return Fail(error, "duration_s: at most 10 million frames");
  // The world is simulated up front, about 64 bytes a person a frame.
  if (duration_s * fps * std::max(1, targets.count) > 1e7) {
    return Fail(error,
                "duration_s: at most 10 million person-frames (duration_s x fps x "
                "targets.count) are simulated up front; shorten duration_s or lower "
                "targets.count");
  }
  return true;
}

calib::Calibration CalibrationOf(const SimCamera& camera) {
  calib::Calibration c;
  c.camera = camera.model;
  c.ground_z_m = 0;
  c.source = "simulated";
  return c;
}

Scene DefaultScene(int cameras, int targets, double seconds, double fps, cv::Size image_size,
                   std::uint32_t seed) {
  Scene scene;
  scene.seed = seed;
  scene.fps = fps;
  scene.duration_s = seconds;
  scene.targets.count = targets;
  CameraPlacement placement;
  placement.count = std::clamp(cameras, 0, 1000);
  placement.image_size = image_size;
  scene.cameras = PlaceCameras(scene.site, placement);
  const double w = scene.site.size_x_m;
  const double h = scene.site.size_y_m;
  // A low wall a third of the way in, two posts, a tree near a corner: occluders, shadows and a
  // distractor, placed so that people can walk around all of them.
  StaticBox wall;
  wall.centre_m = {0.3 * w, 0.62 * h};
  wall.length_m = 4;
  wall.width_m = 0.25;
  wall.height_m = 1.2;
  wall.yaw_deg = 10;
  wall.colour_bgr = {120, 140, 165};
  scene.boxes.push_back(wall);
  for (double fx : {0.62, 0.78}) {
    StaticBox post;
    post.centre_m = {fx * w, 0.35 * h};
    post.length_m = 0.2;
    post.width_m = 0.2;
    post.height_m = 2.6;
    post.colour_bgr = {70, 75, 80};
    scene.boxes.push_back(post);
  }
  Tree tree;
  tree.position_m = {0.85 * w, 0.8 * h};
  scene.trees.push_back(tree);
  return scene;
}

}  // namespace campos::engine::sim
