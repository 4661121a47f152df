// The fusion stage, one per site: takes every camera's scans from the ScanBus in capture-time
// order, fuses them into world tracks (engine::fuse::WorldTracker), and at each tick of the
// positions rate reports them (engine::fuse::SelectReported) to the sinks: a positions message
// and the track ends to the stream, the points and the ends to the track writer.
//
// Ordering: scans are fused up to the oldest of every delivering camera's newest scan (a
// watermark), so that one camera processed later than another does not put its scans out of
// order (fusion would drop them, counted). Scans wait at least reorder_window_s and at most
// max_hold_s for a camera that lags; a camera silent for a second holds nobody back.
//
// Owns the fusion thread (Start to Stop) and the world tracker, which only that thread touches.
// SetCoverage and Stats are thread-safe.
#pragma once

#include <atomic>
#include <cstdint>
#include <map>
#include <memory>
#include <set>
#include <thread>
#include <vector>

#include "engine/fuse/coverage.hpp"
#include "engine/fuse/reporting.hpp"
#include "engine/fuse/world_tracker.hpp"
#include "engine/thread_annotations.hpp"
#include "server/live/metrics.hpp"
#include "server/live/recent_stats.hpp"
#include "server/live/scan_bus.hpp"
#include "server/live/sinks.hpp"

namespace campos::server {

struct FusionStageOptions {
  double positions_rate_hz = 10;  // positions messages and stored points per second
  double reorder_window_s = 0.0;
  double max_hold_s = 0.5;
  engine::fuse::FusionOptions fusion;
  engine::fuse::ReportOptions report;
  std::int64_t first_track_id = 1;  // world track ids continue after the largest stored
};

class FusionStage {
 public:
  // `bus` and the sinks outlive the stage; either sink may be null.
  FusionStage(FusionStageOptions options, ScanBus* bus, LiveSinks sinks)
      : options_(std::move(options)), bus_(bus), sinks_(sinks) {}
  ~FusionStage();  // Stop()
  FusionStage(const FusionStage&) = delete;
  FusionStage& operator=(const FusionStage&) = delete;

  void Start();
  // Closes the bus, fuses what it still holds, publishes once more (so that the writer gets the
  // last points) and joins the thread. Idempotent. Stop the cameras' workers first.
  void Stop();

  // The cameras that position now, for SelectReported's coverage test (coverage.hpp).
  void SetCoverage(std::vector<engine::fuse::CameraCoverage> views) EXCLUDES(coverage_mutex_);

  // The counters for the metrics (scans_dropped is the bus's).
  FusionMetrics Stats() const EXCLUDES(stats_mutex_);

 private:
  // A world track once reported: when it was first, and every camera behind it since
  // (ascending), for its track_end message.
  struct Reported {
    std::int64_t start_ms = 0;
    std::vector<std::int64_t> cameras;
  };

  void Loop();
  // Fuses the pending scans that are due at `now_s` (all of them when `last_round`).
  void FuseDue(double now_s, bool last_round);
  // The positions and ends as of `now_s`, to the sinks.
  void Publish(double now_s) EXCLUDES(stats_mutex_);
  // Track ends: the world tracks confirmed at the last tick that fusion no longer has.
  std::vector<store::TrackEnd> EndTracks(const std::vector<engine::fuse::WorldTrack>& tracks,
                                         std::int64_t now_ms);
  int Covering(const Eigen::Vector2d& xy) const EXCLUDES(coverage_mutex_);

  const FusionStageOptions options_;
  ScanBus* const bus_;
  const LiveSinks sinks_;
  std::thread thread_;

  // The fusion thread's own.
  std::unique_ptr<engine::fuse::WorldTracker> world_;
  std::vector<CameraScan> pending_;
  std::map<long, Reported> started_;  // reported world id -> its first time and cameras
  std::set<long> alive_;              // world ids confirmed at the last tick
  // Per camera: the capture time of its newest scan, and when that arrived (Unix seconds).
  std::map<std::int64_t, std::pair<double, double>> delivered_;
  double latest_capture_s_ = 0;  // of the newest scan fused
  std::int64_t last_published_ms_ = 0;

  mutable Mutex coverage_mutex_;
  std::shared_ptr<const std::vector<engine::fuse::CameraCoverage>> coverage_
      GUARDED_BY(coverage_mutex_);

  mutable Mutex stats_mutex_;
  engine::fuse::FusionStats fusion_stats_ GUARDED_BY(stats_mutex_);
  Window publish_latency_ms_ GUARDED_BY(stats_mutex_){200};
  std::atomic<long> scans_{0};
  std::atomic<long> live_targets_{0};
  std::atomic<long> tracks_ended_{0};
};

}  // namespace campos::server
