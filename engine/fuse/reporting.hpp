// Which world tracks to report at a time: the output policy of fusion, shared by `campos fuse`
// and the live service.
//
// A track seen now by fewer cameras than can see its place is suspect: most often it is one
// camera's false or displaced detection that association could not join to the others. It is
// reported only
//   - where fewer than min_views cameras can see at all (the edge of coverage), or
//   - when two or more cameras saw it together within hold_s (a target one camera misses for a
//     moment), it is placed to within held_max_sigma_m, and no track that the cameras do agree
//     on lies within the duplicate gate (else it is the displaced copy of that one);
// and in both cases only when its measured height is a person's (min_height_m to
// max_height_m): what fewer cameras report must at least look like a person. A shadow's
// remnant, a fragment or a ghost seldom does.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "engine/fuse/world_tracker.hpp"

namespace campos::engine::fuse {

struct ReportOptions {
  int min_views = 2;  // 1: every track seen now
  // 0: corroboration does not vouch. Measured (docs/benchmarks.md, fusion), 2 s against 0: our
  // detector on simulated video 0.644 -> 0.700 MODA, WILDTRACK with 10 % missed boxes 0.941 ->
  // 0.965, from its true boxes 0.983 -> 0.985, from perturbed boxes 0.808 -> 0.797.
  double hold_s = 2.0;
  double duplicate_chi2 = 9.21;  // squared Mahalanobis distance on the summed covariances
  // A person's height, for tracks fewer cameras report. Without this test the hold costs our
  // detector on the simulator precision (0.85 against 0.94) and 0.07 MODA.
  double min_height_m = 1.3;
  double max_height_m = 2.2;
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
