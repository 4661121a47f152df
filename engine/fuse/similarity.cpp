#include "engine/fuse/similarity.hpp"

#include <cmath>

namespace campos::engine::fuse {
namespace {

// A person's half width when a camera gave none: shoulders of about 0.5 m.
constexpr double kDefaultHalfWidthM = 0.25;

double HalfWidth(const TargetShape& t) {
  return std::isfinite(t.width_m) && t.width_m > 0 ? t.width_m / 2 : kDefaultHalfWidthM;
}

double RatioSimilarity(double a, double b) {
  if (!(std::isfinite(a) && std::isfinite(b)) || a <= 0 || b <= 0) return 0.5;
  return 2 * a * b / (a * a + b * b);
}

}  // namespace

bool SimilarityWeights::IsValid(std::string* error) const {
  for (double w : {alpha, beta, gamma}) {
    if (!(w >= 0 && w <= 1)) {
      *error = "similarity weights alpha, beta and gamma must each be from 0 to 1";
      return false;
    }
  }
  if (std::abs(alpha + beta + gamma - 1) > 1e-9) {
    *error = "similarity weights alpha + beta + gamma must sum to 1";
    return false;
  }
  return true;
}

double PositionSimilarity(const TargetShape& a, const TargetShape& b) {
  const double w = HalfWidth(a) + HalfWidth(b);
  const double dx = std::abs(a.xy_m.x() - b.xy_m.x());
  const double dy = std::abs(a.xy_m.y() - b.xy_m.y());
  return w / (w + dx) * (w / (w + dy));
}

double SizeSimilarity(const TargetShape& a, const TargetShape& b) {
  if (!(std::isfinite(a.width_m) && std::isfinite(b.width_m) && std::isfinite(a.height_m) &&
        std::isfinite(b.height_m))) {
    return 0.5;
  }
  return RatioSimilarity(a.width_m * a.height_m / 4, b.width_m * b.height_m / 4);
}

double HeightSimilarity(const TargetShape& a, const TargetShape& b) {
  return RatioSimilarity(a.height_m, b.height_m);
}

double Similarity(const TargetShape& a, const TargetShape& b, const SimilarityWeights& w) {
  return w.alpha * PositionSimilarity(a, b) + w.beta * SizeSimilarity(a, b) +
         w.gamma * HeightSimilarity(a, b);
}

}  // namespace campos::engine::fuse
