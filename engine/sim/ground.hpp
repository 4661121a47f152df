// The ground as a texture in site coordinates: the site paved (tiles, asphalt or grass) with a
// painted line along its edge, grass in the margin around it, lit by the sun, with the soft
// shadows of the static boxes and tree trunks (they never move, so they are baked in). Seeded
// by the scene's seed (cv::RNG). Each camera warps it into its image with the homography of
// the ground plane (renderer.hpp).
// A plain value; thread-compatible.
#pragma once

#include <cstdint>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "engine/sim/scene.hpp"

namespace campos::engine::sim {

struct GroundTexture {
  cv::Mat image;                                       // BGR, 8 bits a channel
  Eigen::Vector2d origin_m = Eigen::Vector2d::Zero();  // world X, Y of texel (0, 0)'s centre
  double texels_per_m = 40;  // texel (col, row) has its centre at origin + (col, row) / this
  cv::Scalar beyond_bgr;     // the ground's colour beyond the texture (the grass's mean)

  // world (X, Y, 1) = texture_to_world * (col, row, 1).
  Eigen::Matrix3d TextureToWorld() const;
};

// The scene must be valid.
GroundTexture MakeGroundTexture(const Scene& scene);

// Smooth value noise in [0, 1]: random values on the integer lattice (a hash of the cell and
// `seed`), interpolated with a smoothstep. Same input, same output, on every machine.
double ValueNoise(double x, double y, std::uint32_t seed);

// Brightness of a surface of unit normal n under `lighting`: ambient + (1 - ambient) max(0, n.s).
double Brightness(const Lighting& lighting, const Eigen::Vector3d& normal);

}  // namespace campos::engine::sim
