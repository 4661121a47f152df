// The 3-D shapes the simulator draws, in the world frame (metres, Z up):
// - a person: convex frustums between rings of vertices, stacked: two legs, the torso in two
//   pieces, the neck, the head in two (face and hair), each ring an ellipse turned with the
//   person's heading;
// - a box's eight corners; a tree crown's ellipsoid points;
// - a shadow: a point's projection onto the ground Z = 0 along the sun direction.
// Pure functions of plain values; thread-safe.
#pragma once

#include <array>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core/types.hpp>

#include "engine/sim/scene.hpp"
#include "engine/sim/world.hpp"

namespace campos::engine::sim {

// A convex piece of a body: the frustum between two rings with the same number of vertices,
// `bottom` below `top`, both anticlockwise seen from above.
struct Part {
  std::vector<Eigen::Vector3d> bottom;
  std::vector<Eigen::Vector3d> top;
  cv::Scalar colour_bgr;
};

// The person's parts. Its lowest points (the soles) lie on Z = 0 within 0.09 m of
// `state.position_m`, its highest (the crown of the head) at Z = state.height_m within 0.035 m
// of it.
std::vector<Part> PersonParts(const TargetState& state, const TargetLook& look);

// The box's corners: the footprint's four at Z = 0 (anticlockwise from above), then the four
// above them at Z = height_m.
std::array<Eigen::Vector3d, 8> BoxCorners(const StaticBox& box);
// A tree's trunk as the box the renderer draws.
StaticBox TrunkBox(const Tree& tree);

// The crown's centre at time t (seconds), swaying (see Tree).
Eigen::Vector3d CrownCentre(const Tree& tree, double time_s);
// Points on the crown's ellipsoid surface at time t (rings of 12), and, in `normals`, the unit
// outward normal at each.
std::vector<Eigen::Vector3d> CrownPoints(const Tree& tree, double time_s,
                                         std::vector<Eigen::Vector3d>* normals);

// Where the ray from `point` towards the sun (unit `sun`, sun.z() > 0) leaves the ground, that is
// the shadow of `point` on Z = 0:  point - (point.z / sun.z) sun.
Eigen::Vector2d ShadowOnGround(const Eigen::Vector3d& point, const Eigen::Vector3d& sun);

}  // namespace campos::engine::sim
