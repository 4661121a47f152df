// What the simulator renders: a scene, as plain values. A flat site (world X, Y in metres, Z up,
// the ground at Z = 0), cameras with their full camera model, static boxes (walls, posts), trees
// whose crowns sway, people walking on the site, the sun, the sensor. Everything the simulation
// and rendering draw at random comes from `seed` (std::mt19937 and cv::RNG seeded from it), so a
// scene renders to the same frames every time.
//
// Every struct documents its defaults and has `bool IsValid(std::string* error) const`, whose
// message names the field at fault with the path the JSON scene format uses
// ("targets.max_speed_mps must be at least targets.min_speed_mps").
// Plain values: copyable, thread-compatible.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core/types.hpp>

#include "engine/calib/calibration.hpp"
#include "engine/calib/camera_model.hpp"

namespace campos::engine::sim {

// The site: a rectangle of flat ground, world X in [0, size_x_m], Y in [0, size_y_m], Z = 0.
// People enter and leave it across its edges; the ground texture continues `Ground::margin_m`
// beyond it.
struct Site {
  double size_x_m = 20;
  double size_y_m = 15;

  bool IsValid(std::string* error) const;  // each in [1, 1000] m
};

struct SimCamera {
  std::string name;          // 1-64 of [A-Za-z0-9_-]: it names the camera's files
  calib::CameraModel model;  // image size, intrinsics, distortion, camera_from_world pose

  bool IsValid(std::string* error) const;  // the model valid, its centre above the ground
};

// A pinhole camera at `centre_m` looking at `target_m` with zero roll (calib::LookAtRotation),
// its principal point at the image centre, fx = fy = (width / 2) / tan(horizontal_fov / 2).
calib::CameraModel CameraLookingAt(cv::Size image_size, double horizontal_fov_deg,
                                   const Eigen::Vector3d& centre_m, const Eigen::Vector3d& target_m,
                                   const calib::Distortion& distortion = {});

// Automatic placement: `count` cameras spread evenly along the site's perimeter (arc length,
// the first at the middle of the south edge Y = 0, then anticlockwise), `setback_m` outside it,
// at heights spread evenly over [min_height_m, max_height_m], each looking at the site's centre
// on the ground: every camera sees most of the site, so the views overlap.
// Its messages name fields as the scene JSON's "auto_cameras" object does.
struct CameraPlacement {
  int count = 4;  // 1-64
  cv::Size image_size{640, 480};
  double horizontal_fov_deg = 70;  // (10, 150)
  double min_height_m = 4;         // camera centres, above the ground; 0.5 <= min <= max <= 100
  double max_height_m = 7;
  double setback_m = 1;             // outwards from the perimeter, metres, [0, 100]
  calib::Distortion distortion;     // every camera's lens (default: none)
  std::string name_prefix = "cam";  // cameras are named cam1, cam2, ...

  bool IsValid(std::string* error) const;
};

std::vector<SimCamera> PlaceCameras(const Site& site, const CameraPlacement& placement);

// A static box standing on the ground: a wall, a post, a kiosk. Its footprint is a rectangle
// centred at centre_m, `length_m` along its own axis, which makes yaw_deg with world +X
// (anticlockwise seen from above), `width_m` across.
struct StaticBox {
  Eigen::Vector2d centre_m = Eigen::Vector2d::Zero();
  double length_m = 1;
  double width_m = 1;
  double height_m = 1;
  double yaw_deg = 0;
  cv::Scalar colour_bgr{150, 160, 170};  // each channel [0, 255]

  bool IsValid(std::string* error) const;  // sizes in (0, 1000] m, finite numbers
};

// A tree: a static trunk (rendered as a square post) and a crown, an ellipsoid of foliage that
// sways: its centre moves horizontally by
//   a sin(2 pi t / T) along the sway direction + 0.3 a sin(2 pi t / (0.37 T)) across it
// (t seconds, a = sway_amplitude_m, T = sway_period_s), the distractor the detector must ignore.
struct Tree {
  Eigen::Vector2d position_m = Eigen::Vector2d::Zero();
  double trunk_height_m = 2.2;
  double trunk_radius_m = 0.15;
  double crown_radius_m = 1.4;       // horizontal half-axis of the crown
  double crown_half_height_m = 1.1;  // vertical half-axis; the crown's centre is at
                                     // trunk_height_m + 0.6 crown_half_height_m
  double sway_amplitude_m = 0.25;    // [0, 10]
  double sway_period_s = 3;          // (0, 1000]
  double sway_direction_deg = 20;    // from +X towards +Y
  cv::Scalar crown_colour_bgr{45, 115, 60};
  cv::Scalar trunk_colour_bgr{40, 65, 95};

  bool IsValid(std::string* error) const;
};

// People. `count` are on the site at once: each walks from waypoint to waypoint (random points
// on the site, reachable in a straight line clear of the boxes), stops at some of them for a
// while, then leaves across an edge; after a respawn delay a new person (a new id) enters across
// an edge. The first `count` people start on the site. They avoid each other (a repulsion within
// 2 m, keeping to the right when facing one another) and the boxes.
struct TargetOptions {
  int count = 5;               // [0, 200]
  double min_speed_mps = 0.8;  // each person's walking speed, uniform in [min, max], [0.1, 5]
  double max_speed_mps = 1.6;
  double min_height_m = 1.5;  // each person's height, uniform in [min, max], [0.5, 2.5]
  double max_height_m = 1.9;
  double stop_probability = 0.25;  // chance of stopping at each waypoint, [0, 1]
  double min_stop_s = 2;           // how long a stop lasts, uniform in [min, max], [0, 3600]
  double max_stop_s = 8;
  int min_waypoints = 2;  // waypoints before leaving, uniform in [min, max], [1, 1000]
  int max_waypoints = 5;
  double min_respawn_s = 1;  // from one person's leaving to the next one's entering, [0, 3600]
  double max_respawn_s = 5;
  std::vector<cv::Scalar> colours_bgr;  // torso colours, used in turn; empty: random colours

  bool IsValid(std::string* error) const;
};

// Light. The sun is a direction: s = (cos e cos a, cos e sin a, sin e) points towards it
// (a = sun_azimuth_deg from +X towards +Y, e = sun_elevation_deg). A surface of normal n has
// brightness ambient + (1 - ambient) max(0, n . s); the ground inside a cast shadow is multiplied
// by 1 - shadow_strength, with an edge blurred by a Gaussian of sigma shadow_softness times the
// caster's height in the image. The whole image is multiplied by the global gain
//   g(t) = 1 + illumination_amplitude sin(2 pi t / illumination_period_s)
// (a slow change of the light, clouds or the camera's exposure), t in seconds.
struct Lighting {
  double sun_azimuth_deg = 35;
  double sun_elevation_deg = 50;         // [5, 90]
  double ambient = 0.55;                 // [0, 1]
  double shadow_strength = 0.45;         // [0, 1]
  double shadow_softness = 0.02;         // [0, 0.5]
  double illumination_amplitude = 0.06;  // [0, 0.5]
  double illumination_period_s = 60;     // (0, 1e6]

  // The unit vector towards the sun (world frame).
  Eigen::Vector3d SunDirection() const;
  bool IsValid(std::string* error) const;
};

struct Sensor {
  double noise_sigma = 2.5;  // additive Gaussian noise, grey levels (of 255) per channel, [0, 50]

  bool IsValid(std::string* error) const;
};

enum class GroundStyle { kTiles, kAsphalt, kGrass };
const char* GroundStyleName(GroundStyle style);  // "tiles", "asphalt", "grass"

// The ground texture: the site paved in `style`, grass for `margin_m` around it, a uniform colour
// beyond. Rendered once, `texels_per_m` texels a metre, and warped into each camera.
struct Ground {
  GroundStyle style = GroundStyle::kTiles;
  double tile_size_m = 0.6;  // paving stones' side, [0.1, 10]
  double texels_per_m = 40;  // [5, 200]; the texture is at most 8192 texels a side
  double margin_m = 10;      // [0, 500]

  bool IsValid(std::string* error) const;
};

struct Scene {
  Site site;
  std::vector<SimCamera> cameras;  // 1-64, names unique
  std::vector<StaticBox> boxes;
  std::vector<Tree> trees;
  TargetOptions targets;
  Lighting lighting;
  Sensor sensor;
  Ground ground;
  std::uint32_t seed = 1;
  double fps = 10;         // (0, 240]
  double duration_s = 30;  // (0, 86400]; at most 10 million frames, and 10 million
                           // person-frames (duration_s x fps x targets.count)

  // max(1, round(duration_s fps)).
  long FrameCount() const;
  bool IsValid(std::string* error) const;
};

// The calibration campos would use for a simulated camera: its exact model on the ground Z = 0.
calib::Calibration CalibrationOf(const SimCamera& camera);

// The default scene: a 20 m x 15 m paved site with a wall, two posts and a tree, `cameras`
// cameras of `image_size` placed automatically (CameraPlacement's defaults otherwise), `targets`
// people, `seconds` at `fps`, `seed`. Not validated: check IsValid (a count or a size may be
// out of range).
Scene DefaultScene(int cameras, int targets, double seconds, double fps, cv::Size image_size,
                   std::uint32_t seed);

}  // namespace campos::engine::sim
