#include "engine/fuse/reporting.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Eigenvalues>
#include <Eigen/LU>

namespace campos::engine::fuse {

bool ReportOptions::IsValid(std::string* error) const {
  if (min_views < 1 || min_views > 100) {
    *error = "min_views must be from 1 to 100";
    return false;
  }
  if (!(hold_s >= 0 && hold_s <= 3600)) {
    *error = "hold_s must be from 0 to 3600 seconds";
    return false;
  }
  if (!(held_max_sigma_m > 0)) {
    *error = "held_max_sigma_m must be positive";
    return false;
  }
  if (!(min_height_m >= 0 && min_height_m < max_height_m)) {
    *error = "the height range must satisfy 0 <= min_height_m < max_height_m";
    return false;
  }
  if (!(duplicate_chi2 >= 0)) {
    *error = "duplicate_chi2 must not be negative";
    return false;
  }
  return true;
}

std::vector<WorldTrack> SelectReported(const std::vector<WorldTrack>& tracks, double time_s,
                                       const CoverageFn& covering, const ReportOptions& options) {
  enum class Kind { kDropped, kAgreed, kHeld };
  std::vector<Kind> kind(tracks.size(), Kind::kDropped);
  for (std::size_t i = 0; i < tracks.size(); ++i) {
    const WorldTrack& w = tracks[i];
    if (w.cameras.empty()) continue;
    const int views = static_cast<int>(w.cameras.size());
    if (views >= options.min_views) {
      kind[i] = Kind::kAgreed;
      continue;
    }
    // Fewer views than asked for: it must look like a person (false for an unknown height).
    if (!(w.height_m >= options.min_height_m && w.height_m <= options.max_height_m)) continue;
    if (views >= covering(w.xy_m)) {
      kind[i] = Kind::kAgreed;
    } else if (std::isfinite(w.corroborated_s) && time_s - w.corroborated_s <= options.hold_s &&
               Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(w.covariance_m2).eigenvalues()(1) <=
                   options.held_max_sigma_m * options.held_max_sigma_m) {
      kind[i] = Kind::kHeld;
    }
  }
  std::vector<WorldTrack> out;
  for (std::size_t i = 0; i < tracks.size(); ++i) {
    if (kind[i] == Kind::kDropped) continue;
    if (kind[i] == Kind::kHeld) {
      bool duplicate = false;
      for (std::size_t j = 0; j < tracks.size() && !duplicate; ++j) {
        if (kind[j] != Kind::kAgreed) continue;
        const Eigen::Vector2d d = tracks[i].xy_m - tracks[j].xy_m;
        const Eigen::Matrix2d s = tracks[i].covariance_m2 + tracks[j].covariance_m2;
        duplicate = d.dot(s.inverse() * d) <= options.duplicate_chi2;
      }
      if (duplicate) continue;
    }
    out.push_back(tracks[i]);
  }
  return out;
}

}  // namespace campos::engine::fuse
