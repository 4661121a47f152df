// The paper's similarity of two targets seen by two cameras (its equation 3), in the world frame:
//   f(a, b) = alpha Md + beta Ms + gamma Mh,   alpha + beta + gamma = 1
//   Md = (Wa + Wb) / ((Wa + Wb) + Dx) * (Wa + Wb) / ((Wa + Wb) + Dy)     position
//   Ms = 2 (Wa Ha)(Wb Hb) / ((Wa Ha)^2 + (Wb Hb)^2)                      size
//   Mh = 2 ha hb / (ha^2 + hb^2)                                         height
// W: half the target's width, H: half its height, h: its height (metres); Dx, Dy: |Xa - Xb|,
// |Ya - Yb|. The paper's Md uses "H" along Y; read literally that mixes a vertical size with a
// ground distance, so we use the footprint's half-size W along both ground axes, and keep W H
// (the frontal area) for Ms. Every term lies in [0, 1]; an unknown size or height makes its term
// neutral (0.5), so that it neither helps nor hurts a match.
#pragma once

#include "engine/fuse/observation.hpp"

namespace campos::engine::fuse {

struct SimilarityWeights {
  double alpha = 0.6;  // position: the most reliable term across views
  double beta = 0.2;   // size: a person's width depends on the side it is seen from
  double gamma = 0.2;  // height

  bool IsValid(std::string* error) const;  // each in [0, 1], summing to 1 (to 1e-9)
};

// With width and height of a target; `xy` in metres.
struct TargetShape {
  Eigen::Vector2d xy_m;
  double width_m;   // NaN: unknown
  double height_m;  // NaN: unknown
};

double PositionSimilarity(const TargetShape& a, const TargetShape& b);
double SizeSimilarity(const TargetShape& a, const TargetShape& b);
double HeightSimilarity(const TargetShape& a, const TargetShape& b);
double Similarity(const TargetShape& a, const TargetShape& b, const SimilarityWeights& w);

}  // namespace campos::engine::fuse
