#include "engine/sim/shapes.hpp"

#include <cmath>

namespace campos::engine::sim {
namespace {

// A ring of n vertices at height z around `centre` (X, Y): half-axis `forward` along the heading
// and `lateral` across it, the first vertex straight ahead, then anticlockwise.
std::vector<Eigen::Vector3d> Ring(const Eigen::Vector2d& centre, double z, double heading,
                                  double forward, double lateral, int n) {
  const Eigen::Vector2d f(std::cos(heading), std::sin(heading));
  const Eigen::Vector2d l(-f.y(), f.x());
  std::vector<Eigen::Vector3d> ring;
  ring.reserve(static_cast<std::size_t>(n));
  for (int j = 0; j < n; ++j) {
    const double a = 2 * M_PI * j / n;
    const Eigen::Vector2d p = centre + f * (forward * std::cos(a)) + l * (lateral * std::sin(a));
    ring.emplace_back(p.x(), p.y(), z);
  }
  return ring;
}

}  // namespace

std::vector<Part> PersonParts(const TargetState& state, const TargetLook& look) {
  const double h = look.height_m;
  const double th = state.heading_rad;
  const Eigen::Vector2d c = state.position_m;
  const Eigen::Vector2d f(std::cos(th), std::sin(th));
  const Eigen::Vector2d l(-f.y(), f.x());
  const double sw = look.shoulder_half_width_m;
  const double sd = look.torso_half_depth_m;
  const double hip = 0.48 * h;
  const double chest = 0.70 * h;
  const double shoulder = 0.82 * h;
  const double chin = 0.86 * h;
  const double brow = 0.94 * h;
  std::vector<Part> parts;
  // Legs: from the soles (0.045 m round, 0.045 m either side of the centre) to the hips.
  for (double side : {-1.0, 1.0}) {
    Part leg;
    leg.bottom = Ring(c + l * (0.045 * side), 0, th, 0.045, 0.045, 8);
    leg.top = Ring(c + l * (0.085 * side), hip, th, 0.09, 0.085, 8);
    leg.colour_bgr = look.legs_bgr;
    parts.push_back(std::move(leg));
  }
  Part lower;
  lower.bottom = Ring(c, hip, th, 0.92 * sd, 0.85 * sw, 12);
  lower.top = Ring(c, chest, th, sd, sw, 12);
  lower.colour_bgr = look.torso_bgr;
  parts.push_back(lower);
  Part upper;
  upper.bottom = lower.top;
  upper.top = Ring(c, shoulder, th, 0.85 * sd, 0.92 * sw, 12);
  upper.colour_bgr = look.torso_bgr;
  parts.push_back(upper);
  Part neck;
  neck.bottom = Ring(c, shoulder, th, 0.05, 0.05, 8);
  neck.top = Ring(c, chin, th, 0.055, 0.055, 8);
  neck.colour_bgr = look.skin_bgr;
  parts.push_back(neck);
  Part face;
  face.bottom = Ring(c + f * 0.01, chin, th, 0.08, 0.075, 10);
  face.top = Ring(c, brow, th, 0.1, 0.09, 10);
  face.colour_bgr = look.skin_bgr;
  parts.push_back(face);
  Part hair;
  hair.bottom = face.top;
  hair.top = Ring(c, h, th, 0.035, 0.03, 10);
  hair.colour_bgr = look.hair_bgr;
  parts.push_back(hair);
  return parts;
}

std::array<Eigen::Vector3d, 8> BoxCorners(const StaticBox& box) {
  const double yaw = box.yaw_deg * M_PI / 180.0;
  const Eigen::Vector2d u(std::cos(yaw), std::sin(yaw));
  const Eigen::Vector2d v(-u.y(), u.x());
  const Eigen::Vector2d a = u * (0.5 * box.length_m);
  const Eigen::Vector2d b = v * (0.5 * box.width_m);
  const Eigen::Vector2d foot[4] = {box.centre_m - a - b, box.centre_m + a - b, box.centre_m + a + b,
                                   box.centre_m - a + b};
  std::array<Eigen::Vector3d, 8> corners;
  for (int i = 0; i < 4; ++i) {
    corners[static_cast<std::size_t>(i)] = {foot[i].x(), foot[i].y(), 0};
    corners[static_cast<std::size_t>(i + 4)] = {foot[i].x(), foot[i].y(), box.height_m};
  }
  return corners;
}

StaticBox TrunkBox(const Tree& tree) {
  StaticBox trunk;
  trunk.centre_m = tree.position_m;
  trunk.length_m = 2 * tree.trunk_radius_m;
  trunk.width_m = 2 * tree.trunk_radius_m;
  // Up into the crown, so that no gap shows between them while the crown sways.
  trunk.height_m = tree.trunk_height_m + 0.3 * tree.crown_half_height_m;
  trunk.yaw_deg = 0;
  trunk.colour_bgr = tree.trunk_colour_bgr;
  return trunk;
}

Eigen::Vector3d CrownCentre(const Tree& tree, double time_s) {
  const double dir = tree.sway_direction_deg * M_PI / 180.0;
  const Eigen::Vector2d along(std::cos(dir), std::sin(dir));
  const Eigen::Vector2d across(-along.y(), along.x());
  const double a = tree.sway_amplitude_m;
  const double w = 2 * M_PI / tree.sway_period_s;
  const Eigen::Vector2d p = tree.position_m + along * (a * std::sin(w * time_s)) +
                            across * (0.3 * a * std::sin(w * time_s / 0.37));
  return {p.x(), p.y(), tree.trunk_height_m + 0.6 * tree.crown_half_height_m};
}

std::vector<Eigen::Vector3d> CrownPoints(const Tree& tree, double time_s,
                                         std::vector<Eigen::Vector3d>* normals) {
  const Eigen::Vector3d c = CrownCentre(tree, time_s);
  // The crown breathes a little too: its radii change by 4% with the sway.
  const double breathe = 1 + 0.04 * std::sin(2 * M_PI * time_s / (0.6 * tree.sway_period_s));
  const double r = tree.crown_radius_m * breathe;
  const double hh = tree.crown_half_height_m / breathe;
  std::vector<Eigen::Vector3d> points;
  if (normals != nullptr) normals->clear();
  auto add = [&](const Eigen::Vector3d& unit) {
    points.push_back(c + Eigen::Vector3d(unit.x() * r, unit.y() * r, unit.z() * hh));
    if (normals != nullptr) {
      normals->push_back(Eigen::Vector3d(unit.x() / r, unit.y() / r, unit.z() / hh).normalized());
    }
  };
  add({0, 0, 1});
  add({0, 0, -1});
  for (double s : {-0.85, -0.5, 0.0, 0.5, 0.85}) {
    const double ring = std::sqrt(1 - s * s);
    for (int j = 0; j < 12; ++j) {
      const double a = 2 * M_PI * j / 12 + 0.26 * s;
      add({ring * std::cos(a), ring * std::sin(a), s});
    }
  }
  return points;
}

Eigen::Vector2d ShadowOnGround(const Eigen::Vector3d& point, const Eigen::Vector3d& sun) {
  const Eigen::Vector3d g = point - (point.z() / sun.z()) * sun;
  return g.head<2>();
}

}  // namespace campos::engine::sim
