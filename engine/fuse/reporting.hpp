// Which world tracks to report at a time: the output policy of fusion, shared by `campos fuse`
// and the live service.
//
// A track seen now by fewer cameras than can see its place is suspect: most often it is one
// camera's false or displaced detection that association could not join to the others. It is
// reported only
//   - where fewer than min_views cameras can see at all (the edge of coverage), or
//   - when two or more cameras saw it together within hold_s (a target one camera misses for a
//     moment), and no track that the cameras do agree on lies within the duplicate gate (else it
//     is the displaced copy of that one).
#pragma once

#include <functional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "engine/fuse/world_tracker.hpp"

namespace campos::engine::fuse {

struct ReportOptions {
  int min_views = 2;  // 1: every track seen now
  // 0 (the default): corroboration does not vouch. Measured (README, fusion benchmark): 2 s lifts
  // WILDTRACK's MODA from 0.941 to 0.965 with 10 % missed boxes, but lowers it with jittered
  // boxes (0.808 to 0.796) and with our detector on simulated video (0.586 to 0.538): one
  // camera's lone position is too often more than half a metre off to be worth reporting.
  double hold_s = 0;
  double duplicate_chi2 = 9.21;    // squared Mahalanobis distance on the summed covariances
  double held_max_sigma_m = 0.15;  // a held track is reported only this well placed (1 sigma)

  bool IsValid(std::string* error) const;
};

// How many cameras can see a ground point.
using CoverageFn = std::function<int(const Eigen::Vector2d& xy_m)>;

// The tracks (from WorldTracker::Tracks(time_s)) to report, in their order. Tracks no camera
// sees now are never reported.
std::vector<WorldTrack> SelectReported(const std::vector<WorldTrack>& tracks, double time_s,
                                       const CoverageFn& covering, const ReportOptions& options);

}  // namespace campos::engine::fuse
