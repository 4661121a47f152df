#include "engine/sim/ground.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "engine/sim/shapes.hpp"

namespace campos::engine::sim {
namespace {

std::uint32_t Hash(std::uint32_t x) {
  x ^= x >> 16;
  x *= 0x7feb352dU;
  x ^= x >> 15;
  x *= 0x846ca68bU;
  x ^= x >> 16;
  return x;
}

double Lattice(int ix, int iy, std::uint32_t seed) {
  const std::uint32_t h = Hash(static_cast<std::uint32_t>(ix) * 0x9e3779b1U ^
                               Hash(static_cast<std::uint32_t>(iy) + seed * 0x85ebca77U));
  return (h & 0xffffff) / 16777216.0;
}

// Gaussian noise of standard deviation `sigma` at the scale of `cell` texels: drawn on a coarse
// grid and enlarged (bilinear), so that it varies smoothly over about `cell` texels.
cv::Mat Noise(cv::RNG& rng, cv::Size size, int cell, double sigma) {
  const cv::Size small(std::max(2, size.width / cell + 2), std::max(2, size.height / cell + 2));
  cv::Mat n(small, CV_32F);
  rng.fill(n, cv::RNG::NORMAL, 0, sigma);
  if (cell <= 1) return n(cv::Rect(0, 0, size.width, size.height)).clone();
  cv::Mat big;
  cv::resize(n, big, cv::Size(small.width * cell, small.height * cell), 0, 0, cv::INTER_LINEAR);
  return big(cv::Rect(cell / 2, cell / 2, size.width, size.height)).clone();
}

}  // namespace

Eigen::Matrix3d GroundTexture::TextureToWorld() const {
  Eigen::Matrix3d a;
  a << 1 / texels_per_m, 0, origin_m.x(), 0, 1 / texels_per_m, origin_m.y(), 0, 0, 1;
  return a;
}

double ValueNoise(double x, double y, std::uint32_t seed) {
  const double fx = std::floor(x);
  const double fy = std::floor(y);
  const int ix = static_cast<int>(fx);
  const int iy = static_cast<int>(fy);
  auto smooth = [](double t) { return t * t * (3 - 2 * t); };
  const double tx = smooth(x - fx);
  const double ty = smooth(y - fy);
  const double a = Lattice(ix, iy, seed);
  const double b = Lattice(ix + 1, iy, seed);
  const double c = Lattice(ix, iy + 1, seed);
  const double d = Lattice(ix + 1, iy + 1, seed);
  return (a + (b - a) * tx) + ((c + (d - c) * tx) - (a + (b - a) * tx)) * ty;
}

double Brightness(const Lighting& lighting, const Eigen::Vector3d& normal) {
  return lighting.ambient +
         (1 - lighting.ambient) * std::max(0.0, normal.dot(lighting.SunDirection()));
}

GroundTexture MakeGroundTexture(const Scene& scene) {
  GroundTexture g;
  const double tpm = scene.ground.texels_per_m;
  const double margin = scene.ground.margin_m;
  g.texels_per_m = tpm;
  g.origin_m = {-margin + 0.5 / tpm, -margin + 0.5 / tpm};
  const cv::Size size(static_cast<int>(std::ceil((scene.site.size_x_m + 2 * margin) * tpm)),
                      static_cast<int>(std::ceil((scene.site.size_y_m + 2 * margin) * tpm)));
  cv::RNG rng(static_cast<std::uint64_t>(scene.seed) * 0x9E3779B97F4A7C15ULL + 0x1234567ULL);
  const int cell_fine = 1;
  const int cell_mid = std::max(2, static_cast<int>(0.15 * tpm));
  const int cell_coarse = std::max(4, static_cast<int>(1.5 * tpm));
  const cv::Mat fine = Noise(rng, size, cell_fine, 1.0);
  const cv::Mat mid = Noise(rng, size, cell_mid, 1.0);
  const cv::Mat coarse = Noise(rng, size, cell_coarse, 1.0);
  // Per-tile brightness, and a second coarse field for the grass's hue.
  const cv::Mat hue = Noise(rng, size, cell_coarse, 1.0);
  const double tile = scene.ground.tile_size_m;
  const int tiles_x = static_cast<int>(std::ceil(scene.site.size_x_m / tile)) + 1;
  const int tiles_y = static_cast<int>(std::ceil(scene.site.size_y_m / tile)) + 1;
  cv::Mat tile_shade(tiles_y, tiles_x, CV_32F);
  rng.fill(tile_shade, cv::RNG::NORMAL, 0, 1.0);
  const double grout = std::min(0.02, 0.08 * tile);  // half-width of the joints, metres
  const double line = 0.06;                          // half-width of the edge line, metres
  const double sx = scene.site.size_x_m;
  const double sy = scene.site.size_y_m;

  g.image.create(size, CV_8UC3);
  const cv::Vec3d grass(70, 128, 92);
  g.beyond_bgr = cv::Scalar(grass[0], grass[1], grass[2]);
  for (int r = 0; r < size.height; ++r) {
    const double y = g.origin_m.y() + r / tpm;
    const float* pf = fine.ptr<float>(r);
    const float* pm = mid.ptr<float>(r);
    const float* pc = coarse.ptr<float>(r);
    const float* ph = hue.ptr<float>(r);
    cv::Vec3b* out = g.image.ptr<cv::Vec3b>(r);
    for (int c = 0; c < size.width; ++c) {
      const double x = g.origin_m.x() + c / tpm;
      const bool on_site = x >= 0 && x <= sx && y >= 0 && y <= sy;
      const double edge = std::min(std::min(std::abs(x), std::abs(x - sx)),
                                   std::min(std::abs(y), std::abs(y - sy)));
      const bool on_line = edge < line && x > -line && x < sx + line && y > -line && y < sy + line;
      cv::Vec3d v;
      GroundStyle style = on_site ? scene.ground.style : GroundStyle::kGrass;
      if (on_line) {
        v = cv::Vec3d(205, 210, 212) * (1 + 0.03 * pf[c]);
      } else if (style == GroundStyle::kGrass) {
        const double shade = 1 + 0.10 * pc[c] + 0.07 * pm[c] + 0.09 * pf[c];
        v = cv::Vec3d(grass[0] * (1 - 0.08 * ph[c]), grass[1] * (1 + 0.05 * ph[c]),
                      grass[2] * (1 + 0.10 * ph[c])) *
            shade;
      } else if (style == GroundStyle::kAsphalt) {
        const double shade = 1 + 0.05 * pc[c] + 0.04 * pm[c] + 0.10 * pf[c];
        v = cv::Vec3d(108, 108, 112) * shade;
      } else {
        const int tx = std::clamp(static_cast<int>(x / tile), 0, tiles_x - 1);
        const int ty = std::clamp(static_cast<int>(y / tile), 0, tiles_y - 1);
        const double fx = x - tx * tile;
        const double fy = y - ty * tile;
        const bool joint = fx < grout || fx > tile - grout || fy < grout || fy > tile - grout;
        const double shade =
            1 + 0.05 * tile_shade.at<float>(ty, tx) + 0.03 * pc[c] + 0.03 * pm[c] + 0.05 * pf[c];
        v = cv::Vec3d(160, 170, 178) * shade * (joint ? 0.72 : 1.0);
      }
      for (int k = 0; k < 3; ++k) out[c][k] = cv::saturate_cast<uchar>(v[k]);
    }
  }
  // Sunlight on the horizontal ground.
  const double lit = Brightness(scene.lighting, Eigen::Vector3d::UnitZ());
  g.image.convertTo(g.image, -1, lit, 0);
  g.beyond_bgr *= lit;

  // The static shadows: each box's (and trunk's) corners cast along the sun, their convex hull.
  std::vector<StaticBox> casters = scene.boxes;
  for (const Tree& t : scene.trees) casters.push_back(TrunkBox(t));
  if (!casters.empty() && scene.lighting.shadow_strength > 0) {
    const Eigen::Vector3d sun = scene.lighting.SunDirection();
    cv::Mat shadow = cv::Mat::zeros(size, CV_8U);
    for (const StaticBox& b : casters) {
      std::vector<cv::Point2f> ground;
      for (const Eigen::Vector3d& corner : BoxCorners(b)) {
        const Eigen::Vector2d p = ShadowOnGround(corner, sun);
        ground.emplace_back(static_cast<float>((p.x() - g.origin_m.x()) * tpm),
                            static_cast<float>((p.y() - g.origin_m.y()) * tpm));
      }
      std::vector<cv::Point2f> hull;
      cv::convexHull(ground, hull);
      std::vector<cv::Point> fixed;
      for (const cv::Point2f& p : hull) {
        fixed.emplace_back(static_cast<int>(std::lround(p.x * 16)),
                           static_cast<int>(std::lround(p.y * 16)));
      }
      cv::fillConvexPoly(shadow, fixed, cv::Scalar(255), cv::LINE_8, 4);
    }
    const double sigma = std::max(0.5, 0.03 * tpm);
    cv::GaussianBlur(shadow, shadow, cv::Size(), sigma);
    const double strength = scene.lighting.shadow_strength;
    for (int r = 0; r < size.height; ++r) {
      const uchar* s = shadow.ptr<uchar>(r);
      cv::Vec3b* out = g.image.ptr<cv::Vec3b>(r);
      for (int c = 0; c < size.width; ++c) {
        if (s[c] == 0) continue;
        const double f = 1 - strength * s[c] / 255.0;
        for (int k = 0; k < 3; ++k) out[c][k] = cv::saturate_cast<uchar>(out[c][k] * f);
      }
    }
  }
  return g;
}

}  // namespace campos::engine::sim
