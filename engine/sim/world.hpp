// The simulated world: where every person is in every frame, exactly. The whole duration is
// simulated once, at creation, in fixed steps (at most 50 ms, a whole number per frame) from the
// scene's seed, so frame k's state is the same however and in whatever order frames are asked
// for. People walk their waypoints (see TargetOptions), avoid each other with a short-range
// repulsion and a keep-right rule, never come closer than 0.55 m (centre to centre), and keep
// 0.3 m clear of the boxes and tree trunks.
//
// Random numbers: one std::mt19937 seeded with the scene's seed, turned into uniform values by
// our own arithmetic (not std::uniform_real_distribution, whose output differs between standard
// libraries), so a seed gives the same world everywhere.
//
// Immutable after Simulate; thread-safe.
#pragma once

#include <cstdint>
#include <random>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core/types.hpp>

#include "engine/sim/scene.hpp"
#include "engine/status.hpp"

namespace campos::engine::sim {

// How one person looks, for its whole life.
struct TargetLook {
  double height_m = 1.75;              // feet (Z = 0) to the top of the head
  double shoulder_half_width_m = 0.2;  // half the body's width across it, arms included
  double torso_half_depth_m = 0.12;    // half its depth front to back
  cv::Scalar torso_bgr;
  cv::Scalar legs_bgr;
  cv::Scalar skin_bgr;
  cv::Scalar hair_bgr;
};

// One person in one frame.
struct TargetState {
  int id = 0;  // from 1, in the order people appear; never reused
  Eigen::Vector2d position_m = Eigen::Vector2d::Zero();  // world X, Y of the point between the
                                                         // feet, on the ground Z = 0
  double heading_rad = 0;  // the way the person faces, from +X towards +Y
  double height_m = 0;
  double speed_mps = 0;  // 0 while standing
  bool on_site = false;  // inside the site's rectangle (people enter and leave across its edges)
};

class World {
 public:
  // Fails (InvalidArgument, naming the field) when the scene is not valid.
  static Result<World> Simulate(const Scene& scene);

  long frame_count() const { return static_cast<long>(frames_.size()); }
  double fps() const { return fps_; }
  // The people present in frame k (time k / fps seconds), by increasing id; 0 <= k < count.
  const std::vector<TargetState>& Frame(long k) const { return frames_[k]; }
  // People that ever appeared: ids 1 .. people().
  int people() const { return static_cast<int>(looks_.size()); }
  const TargetLook& Look(int id) const { return looks_[id - 1]; }

 private:
  World() = default;

  double fps_ = 10;
  std::vector<std::vector<TargetState>> frames_;
  std::vector<TargetLook> looks_;
};

// Uniform and normal numbers from std::mt19937's (standardised) output, the same on every
// standard library.
double UniformReal(std::mt19937& rng, double lo, double hi);  // [lo, hi)
int UniformInt(std::mt19937& rng, int lo, int hi);            // [lo, hi]

// An HSV colour (h in degrees, s and v in [0, 1]) as BGR in [0, 255].
cv::Scalar HsvToBgr(double h_deg, double s, double v);

}  // namespace campos::engine::sim
