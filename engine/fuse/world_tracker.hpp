// Fusion across cameras: every camera's positioned targets (WorldObservation) become one set of
// world tracks with global ids (the paper's section 3, made statistical).
//
// Observations are taken in capture-time order, one *scan* at a time: the observations of one
// camera at one capture time. Cameras need not be synchronised: each scan predicts every world
// track to its time. Within a scan, association is one-to-one (a camera never sees one target
// twice, so its observations never merge with each other):
//   1. an observation whose local track is bound to a world track keeps it while it stays within
//      a loose gate (sticky: a local track keeps its world track until the evidence says
//      otherwise);
//   2. the rest are assigned optimally (Hungarian) on cost 1 - f, f the paper's similarity
//      (similarity.hpp), among pairs within the Mahalanobis gate on the ground:
//        d^2 = (z - x)^T (P + R + body^2 I)^-1 (z - x) <= gate_chi2,
//      P the track's predicted covariance, R the observation's;
//   3. what is left starts tentative tracks.
// A matched observation updates its track's Kalman filter (state [x, y, vx, vy], constant
// velocity, white acceleration noise). Taking a target's observations from several cameras one
// after the other is the covariance-weighted fusion of them (sequential Kalman updates).
// body_sigma_m models what the pixel covariance does not: two cameras see a body from different
// sides, so their foot points differ by about its depth.
//
// Classes: an observation is associated (sticky, by cost, recovered) only with a track of a
// compatible class (engine::ClassesCompatible: the same class, or either unknown), and two tracks
// of incompatible classes are never merged. A track's class is the one most of its classified
// observations name (unknown ones do not vote; a tie keeps the class it had).
//
// Life cycle: tentative until min_hits updates (from any cameras), confirmed, ended after
// max_gap_s without an update. Hand-off: a target leaving camera A and appearing in camera B near
// its predicted position is a new local track of B that step 2 gives the existing world track.
// Ids are given at confirmation, from 1. Not thread-safe: one tracker per site, fed in time order.
#pragma once

#include <array>
#include <cstdint>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "engine/fuse/observation.hpp"
#include "engine/fuse/similarity.hpp"

namespace campos::engine::fuse {

struct FusionOptions {
  SimilarityWeights weights;
  double gate_chi2 = 9.21;         // chi-square, 2 degrees of freedom, 99 %
  double sticky_gate_chi2 = 9.21;  // a bound local track keeps its world track within this
  // The assignment cost is (1 - f) + distance_weight d^2 / gate_chi2: the paper's similarity,
  // plus the statistical distance, which knows how far each camera can be trusted.
  double distance_weight = 1.0;
  double min_similarity = 0.15;      // f below this never matches
  double body_sigma_m = 0.08;        // see above, metres
  double acceleration_sigma = 0.6;   // white acceleration noise, m/s^2
  double initial_speed_sigma = 1.5;  // a new track's velocity uncertainty, m/s
  int min_hits = 2;                  // updates that confirm a track
  double max_gap_s = 2.0;            // a track unseen this long ends (identities survive gaps)
  double tentative_gap_s = 0.6;      // a tentative track unseen this long ends
  double seen_window_s = 0.25;       // cameras that updated a track this recently "see" it
  double size_learning = 0.2;        // how fast a track's width and height follow observations
  // Two tracks that no camera has seen together (updated both in one recent scan) and whose
  // estimates are statistically one place (d^2 under this, on their summed covariances) are one
  // target that association split: merged into the one with more hits, keeping its id. 0 turns it
  // off.
  double merge_chi2 = 6.0;
  // A confirmed track no camera has updated within seen_window_s may take an observation left
  // over by the assignment within this looser gate (see the .cpp: step 2b).
  double recover_chi2 = 25.0;

  bool IsValid(std::string* error) const;
};

struct WorldTrack {
  long id = 0;  // 0 while tentative
  Eigen::Vector2d xy_m = Eigen::Vector2d::Zero();
  Eigen::Vector2d velocity_mps = Eigen::Vector2d::Zero();
  Eigen::Matrix2d covariance_m2 = Eigen::Matrix2d::Zero();  // of xy_m
  double height_m = 0;                                      // NaN while unknown
  double width_m = 0;                                       // NaN while unknown
  double time_s = 0;                                        // of the estimate (the last update)
  std::vector<std::int64_t> cameras;  // ids of those that see it now (seen_window_s), ascending
  ObjectClass cls = ObjectClass::kUnknown;  // what its observations agree it is
  int hits = 0;
  // The last time two or more cameras saw it together (within seen_window_s of each other);
  // NaN if never. A track corroborated by two cameras a moment ago is a target, even while one
  // of them misses it; one that never was may be one camera's false or displaced detection.
  double corroborated_s = 0;
};

struct FusionStats {
  long scans = 0;
  long observations = 0;
  long tracks_confirmed = 0;
  long tracks_ended = 0;  // confirmed ones
  long sticky_kept = 0;   // observations kept on their bound world track
  long rebound = 0;       // local tracks moved to another world track
  long out_of_order = 0;  // scans older than the last one, dropped
  long merged = 0;        // tracks merged into another (see merge_chi2)
  long recovered = 0;     // observations given to a drifted track (see recover_chi2)
};

class WorldTracker {
 public:
  explicit WorldTracker(const FusionOptions& options) : options_(options) {}

  // One scan: observations of one camera at one time (their time_s and camera must agree). A
  // scan older than the last one processed is dropped (counted): fusion runs in time order.
  void AddScan(const std::vector<WorldObservation>& scan);

  // Ends tracks unseen for too long as of `time_s` and returns the confirmed ones, predicted to
  // `time_s` (their covariance grown accordingly).
  std::vector<WorldTrack> Tracks(double time_s);

  const FusionStats& stats() const { return stats_; }

 private:
  struct Track {
    Eigen::Vector4d x;  // [x, y, vx, vy]
    Eigen::Matrix4d p;
    double time_s = 0;
    long id = 0;
    int hits = 0;
    double height_m = 0;
    double width_m = 0;
    long key = 0;                         // internal, stable while the track lives
    std::map<std::int64_t, double> seen;  // camera id -> last update time
    double corroborated_s = -std::numeric_limits<double>::infinity();  // see WorldTrack
    std::array<int, kObjectClassCount> votes{};  // classified observations, by class
    ObjectClass cls = ObjectClass::kUnknown;     // the most voted class (see above)
  };

  // Counts `count` votes for `cls` (none for unknown) and sets t->cls to the most voted class.
  static void Vote(Track* t, ObjectClass cls, int count);

  // Marks `t` corroborated at `time_s` when two or more cameras updated it within seen_window_s.
  void NoteViews(Track* t, double time_s) const;

  // When any camera last updated the track (its creation time when none has).
  static double LastUpdate(const Track& t);
  void Predict(Track* t, double time_s) const;
  void Update(Track* t, const WorldObservation& o);
  double Mahalanobis2(const Track& t, const WorldObservation& o) const;
  void EndStale(double time_s);
  void MergeDuplicates(double time_s);
  // AddScan's stages (world_tracker.cpp), in their order.
  struct Matching;
  void KeepBindings(const std::vector<WorldObservation>& scan, Matching* m);
  void AssignByCost(const std::vector<WorldObservation>& scan, Matching* m);
  void RecoverDrifted(const std::vector<WorldObservation>& scan, double time, Matching* m);
  void ApplyMatching(const std::vector<WorldObservation>& scan, double time, Matching* m);

  FusionOptions options_;
  FusionStats stats_;
  std::vector<Track> tracks_;
  std::map<std::pair<std::int64_t, long>, long> binding_;  // (camera id, local id) -> track key
  double last_time_s_ = -1e300;
  long next_key_ = 1;
  long next_id_ = 1;
};

}  // namespace campos::engine::fuse
