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

// Gaussian values (unit variance) on a grid of `cell` texels, read bilinearly: noise that varies
// smoothly over about `cell` texels. Read a row at a time: Row(r), then At(c) along it.
class NoiseGrid {
 public:
  NoiseGrid(cv::RNG& rng, cv::Size size, int cell) : cell_(cell) {
    grid_.create(size.height / cell + 2, size.width / cell + 2, CV_32F);
    rng.fill(grid_, cv::RNG::NORMAL, 0, 1.0);
  }
  void Row(int r) {
    const int i = r / cell_;
    wy_ = static_cast<double>(r - i * cell_) / cell_;
    upper_ = grid_.ptr<float>(i);
    lower_ = grid_.ptr<float>(i + 1);
  }
  double At(int c) const {
    const int i = c / cell_;
    const double wx = static_cast<double>(c - i * cell_) / cell_;
    const double top = upper_[i] + (upper_[i + 1] - upper_[i]) * wx;
    const double bottom = lower_[i] + (lower_[i + 1] - lower_[i]) * wx;
    return top + (bottom - top) * wy_;
  }

 private:
  int cell_;
  cv::Mat grid_;
  double wy_ = 0;
  const float* upper_ = nullptr;
  const float* lower_ = nullptr;
};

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

namespace {

// The static shadows on the ground texture: each box's (and trunk's) corners cast along the sun,
// their convex hull, blurred.
void CastStaticShadows(const Scene& scene, GroundTexture* g) {
  const double tpm = g->texels_per_m;
  const cv::Size size = g->image.size();
  std::vector<StaticBox> casters = scene.boxes;
  for (const Tree& t : scene.trees) casters.push_back(TrunkBox(t));
  if (!casters.empty() && scene.lighting.shadow_strength > 0) {
    const Eigen::Vector3d sun = scene.lighting.SunDirection();
    const double sigma = std::max(0.5, 0.03 * tpm);
    const int margin_px = static_cast<int>(std::ceil(3 * sigma)) + 2;
    cv::Mat shadow = cv::Mat::zeros(size, CV_8U);
    cv::Rect touched;  // the union of the shadows' bounds: only there is work to do
    for (const StaticBox& b : casters) {
      std::vector<cv::Point2f> ground;
      for (const Eigen::Vector3d& corner : BoxCorners(b)) {
        const Eigen::Vector2d p = ShadowOnGround(corner, sun);
        ground.emplace_back(static_cast<float>((p.x() - g->origin_m.x()) * tpm),
                            static_cast<float>((p.y() - g->origin_m.y()) * tpm));
      }
      std::vector<cv::Point2f> hull;
      cv::convexHull(ground, hull);
      std::vector<cv::Point> fixed;
      for (const cv::Point2f& p : hull) {
        const float x = std::clamp(p.x, -1e6f, 1e6f);
        const float y = std::clamp(p.y, -1e6f, 1e6f);
        fixed.emplace_back(static_cast<int>(std::lround(x * 16)),
                           static_cast<int>(std::lround(y * 16)));
      }
      cv::fillConvexPoly(shadow, fixed, cv::Scalar(255), cv::LINE_8, 4);
      cv::Rect bounds = cv::boundingRect(fixed);
      bounds =
          cv::Rect(bounds.x / 16 - margin_px, bounds.y / 16 - margin_px,
                   bounds.width / 16 + 2 * margin_px + 2, bounds.height / 16 + 2 * margin_px + 2);
      touched = touched.empty() ? bounds : (touched | bounds);
    }
    touched &= cv::Rect(0, 0, size.width, size.height);
    if (!touched.empty()) {
      cv::Mat area = shadow(touched);
      cv::GaussianBlur(area, area, cv::Size(), sigma);
      const double strength = scene.lighting.shadow_strength;
      for (int r = touched.y; r < touched.y + touched.height; ++r) {
        const uchar* s = shadow.ptr<uchar>(r);
        cv::Vec3b* out = g->image.ptr<cv::Vec3b>(r);
        for (int c = touched.x; c < touched.x + touched.width; ++c) {
          if (s[c] == 0) continue;
          const double f = 1 - strength * s[c] / 255.0;
          for (int k = 0; k < 3; ++k) out[c][k] = cv::saturate_cast<uchar>(out[c][k] * f);
        }
      }
    }
  }
}

}  // namespace

GroundTexture MakeGroundTexture(const Scene& scene) {
  GroundTexture g;
  const double tpm = scene.ground.texels_per_m;
  const double margin = scene.ground.margin_m;
  g.texels_per_m = tpm;
  g.origin_m = {-margin + 0.5 / tpm, -margin + 0.5 / tpm};
  const cv::Size size(static_cast<int>(std::ceil((scene.site.size_x_m + 2 * margin) * tpm)),
                      static_cast<int>(std::ceil((scene.site.size_y_m + 2 * margin) * tpm)));
  cv::RNG rng(static_cast<std::uint64_t>(scene.seed) * 0x9E3779B97F4A7C15ULL + 0x1234567ULL);
  const int cell_mid = std::max(2, static_cast<int>(0.15 * tpm));
  const int cell_coarse = std::max(4, static_cast<int>(1.5 * tpm));
  // Texel-scale noise from a hash (uniform, unit variance): much cheaper than Gaussian draws.
  const std::uint32_t fine_seed = Hash(scene.seed * 0x27d4eb2dU + 0x165667b1U);
  NoiseGrid mid(rng, size, cell_mid);
  NoiseGrid coarse(rng, size, cell_coarse);
  NoiseGrid hue(rng, size, cell_coarse);  // the grass's hue
  // Each paving stone's own brightness.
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
  // Sunlight on the horizontal ground.
  const double lit = Brightness(scene.lighting, Eigen::Vector3d::UnitZ());
  g.beyond_bgr = cv::Scalar(grass[0], grass[1], grass[2]) * lit;
  for (int r = 0; r < size.height; ++r) {
    const double y = g.origin_m.y() + r / tpm;
    const std::uint32_t row_hash = Hash(static_cast<std::uint32_t>(r) ^ fine_seed);
    mid.Row(r);
    coarse.Row(r);
    hue.Row(r);
    cv::Vec3b* out = g.image.ptr<cv::Vec3b>(r);
    for (int c = 0; c < size.width; ++c) {
      const double fine =
          ((Hash(static_cast<std::uint32_t>(c) * 0x9e3779b1U + row_hash) & 0xffff) / 65535.0 -
           0.5) *
          3.4641016;  // sqrt(12): unit variance
      const double x = g.origin_m.x() + c / tpm;
      const bool on_site = x >= 0 && x <= sx && y >= 0 && y <= sy;
      const double edge = std::min(std::min(std::abs(x), std::abs(x - sx)),
                                   std::min(std::abs(y), std::abs(y - sy)));
      const bool on_line = edge < line && x > -line && x < sx + line && y > -line && y < sy + line;
      cv::Vec3d v;
      GroundStyle style = on_site ? scene.ground.style : GroundStyle::kGrass;
      if (on_line) {
        v = cv::Vec3d(205, 210, 212) * (1 + 0.03 * fine);
      } else if (style == GroundStyle::kGrass) {
        const double shade = 1 + 0.10 * coarse.At(c) + 0.07 * mid.At(c) + 0.09 * fine;
        v = cv::Vec3d(grass[0] * (1 - 0.08 * hue.At(c)), grass[1] * (1 + 0.05 * hue.At(c)),
                      grass[2] * (1 + 0.10 * hue.At(c))) *
            shade;
      } else if (style == GroundStyle::kAsphalt) {
        const double shade = 1 + 0.05 * coarse.At(c) + 0.04 * mid.At(c) + 0.10 * fine;
        v = cv::Vec3d(108, 108, 112) * shade;
      } else {
        const int tx = std::clamp(static_cast<int>(x / tile), 0, tiles_x - 1);
        const int ty = std::clamp(static_cast<int>(y / tile), 0, tiles_y - 1);
        const double fx = x - tx * tile;
        const double fy = y - ty * tile;
        const bool joint = fx < grout || fx > tile - grout || fy < grout || fy > tile - grout;
        const double shade = 1 + 0.05 * tile_shade.at<float>(ty, tx) + 0.03 * coarse.At(c) +
                             0.03 * mid.At(c) + 0.05 * fine;
        v = cv::Vec3d(160, 170, 178) * shade * (joint ? 0.72 : 1.0);
      }
      for (int k = 0; k < 3; ++k) out[c][k] = cv::saturate_cast<uchar>(v[k] * lit);
    }
  }

  CastStaticShadows(scene, &g);
  return g;
}

}  // namespace campos::engine::sim
