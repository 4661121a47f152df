#include "server/live/fusion_stage.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <utility>

#include "server/store/track_writer.hpp"

namespace campos::server {
namespace {

using SteadyClock = std::chrono::steady_clock;

// Positions lag the wall clock by at most this when frames stop coming (see Loop).
constexpr double kMaxReportLagS = 1.0;
// A camera that delivered nothing for this long (stopped, failing) holds nobody back.
constexpr double kSilentCameraS = 1.0;

double UnixNowS() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}
std::int64_t ToMs(double unix_s) { return static_cast<std::int64_t>(std::llround(unix_s * 1000)); }

// Inserts `id` into the ascending `ids` unless it is there.
void InsertSorted(std::vector<std::int64_t>* ids, std::int64_t id) {
  auto at = std::lower_bound(ids->begin(), ids->end(), id);
  if (at == ids->end() || *at != id) ids->insert(at, id);
}

}  // namespace

FusionStage::~FusionStage() { Stop(); }

void FusionStage::Start() {
  if (thread_.joinable()) return;
  world_ = std::make_unique<engine::fuse::WorldTracker>(options_.fusion);
  thread_ = std::thread([this] { Loop(); });
}

void FusionStage::Stop() {
  bus_->Close();
  if (thread_.joinable()) thread_.join();
}

void FusionStage::SetCoverage(std::vector<engine::fuse::CameraCoverage> views) {
  auto shared = std::make_shared<const std::vector<engine::fuse::CameraCoverage>>(std::move(views));
  MutexLock lock(&coverage_mutex_);
  coverage_ = std::move(shared);
}

int FusionStage::Covering(const Eigen::Vector2d& xy) const {
  std::shared_ptr<const std::vector<engine::fuse::CameraCoverage>> views;
  {
    MutexLock lock(&coverage_mutex_);
    views = coverage_;
  }
  return views ? engine::fuse::CountSeeing(*views, xy) : 0;
}

FusionMetrics FusionStage::Stats() const {
  FusionMetrics m;
  {
    MutexLock lock(&stats_mutex_);
    m.out_of_order = fusion_stats_.out_of_order;
    m.tracks_confirmed = fusion_stats_.tracks_confirmed;
    m.latency_p50_ms = publish_latency_ms_.Quantile(0.5);
    m.latency_p99_ms = publish_latency_ms_.Quantile(0.99);
  }
  m.scans = scans_.load();
  m.scans_dropped = bus_->dropped();
  m.tracks_ended = tracks_ended_.load();
  m.targets = live_targets_.load();
  return m;
}

void FusionStage::Loop() {
  const auto period = std::chrono::duration_cast<SteadyClock::duration>(
      std::chrono::duration<double>(1.0 / options_.positions_rate_hz));
  auto next_tick = SteadyClock::now() + period;
  for (;;) {
    const bool last_round = bus_->Take(next_tick, &pending_);
    const double now_s = UnixNowS();
    FuseDue(now_s, last_round);
    if (SteadyClock::now() < next_tick && !last_round) continue;
    next_tick += period;
    if (next_tick < SteadyClock::now()) next_tick = SteadyClock::now() + period;
    // Positions as of the newest capture fused, not of the wall clock: a camera sees a track
    // when it updated it within seen_window_s, which processing latency must not eat up. When
    // no frame arrives for a while, time goes on anyway, so that tracks end.
    Publish(std::max(latest_capture_s_, now_s - kMaxReportLagS));
    if (last_round) break;
  }
  MutexLock lock(&stats_mutex_);
  fusion_stats_ = world_->stats();
}

void FusionStage::FuseDue(double now_s, bool last_round) {
  for (const CameraScan& s : pending_) {
    auto& [latest, arrived] = delivered_[s.camera_id];
    latest = std::max(latest, s.time_s);
    arrived = now_s;
  }
  std::erase_if(delivered_,
                [now_s](const auto& kv) { return now_s - kv.second.second > kSilentCameraS; });
  // Scans are fused in capture-time order. The watermark: every camera that delivers has
  // delivered up to its newest scan, so scans up to the oldest of those can be fused without one
  // arriving later in the past (which fusion would drop). A camera far behind holds the rest
  // back at most max_hold_s; the reorder window is the least wait.
  std::stable_sort(pending_.begin(), pending_.end(),
                   [](const CameraScan& a, const CameraScan& b) { return a.time_s < b.time_s; });
  double watermark = now_s - options_.reorder_window_s;
  for (const auto& [id, d] : delivered_) watermark = std::min(watermark, d.first);
  watermark = std::max(watermark, now_s - options_.max_hold_s);
  const double release_before = last_round ? 1e300 : watermark;
  std::size_t taken = 0;
  for (; taken < pending_.size() && pending_[taken].time_s <= release_before; ++taken) {
    if (!pending_[taken].observations.empty()) world_->AddScan(pending_[taken].observations);
    latest_capture_s_ = std::max(latest_capture_s_, pending_[taken].time_s);
  }
  pending_.erase(pending_.begin(), pending_.begin() + static_cast<std::ptrdiff_t>(taken));
  scans_ += static_cast<long>(taken);
}

std::vector<store::TrackEnd> FusionStage::EndTracks(
    const std::vector<engine::fuse::WorldTrack>& tracks, std::int64_t now_ms) {
  std::set<long> now_alive;
  for (const auto& t : tracks) now_alive.insert(t.id);
  std::vector<store::TrackEnd> ends;
  for (long id : alive_) {
    if (now_alive.count(id) != 0) continue;
    auto it = started_.find(id);
    if (it == started_.end()) continue;  // never reported: nothing to end
    const std::int64_t global = options_.first_track_id - 1 + id;
    ends.push_back({global, now_ms});
    if (sinks_.stream != nullptr) {
      sinks_.stream->PublishTrackEnd(
          {now_ms, static_cast<long>(global), it->second.start_ms, it->second.cameras});
    }
    started_.erase(it);
    ++tracks_ended_;
  }
  alive_ = std::move(now_alive);
  return ends;
}

void FusionStage::Publish(double now_s) {
  const std::int64_t now_ms = ToMs(now_s);
  // No frame fused since the last message, and the clock has not moved on it: nothing new.
  if (now_ms == last_published_ms_) return;
  last_published_ms_ = now_ms;
  const auto tracks = world_->Tracks(now_s);
  const auto reported = engine::fuse::SelectReported(
      tracks, now_s, [this](const Eigen::Vector2d& xy) { return Covering(xy); }, options_.report);
  std::vector<store::TrackEnd> ends = EndTracks(tracks, now_ms);

  api::PositionsMessage message;
  message.time_ms = now_ms;
  message.latest_capture_ms = latest_capture_s_ > 0 ? ToMs(latest_capture_s_) : 0;
  std::vector<store::TrackPoint> points;
  for (const auto& w : reported) {
    const std::int64_t global = options_.first_track_id - 1 + w.id;
    Reported& reported_track = started_.try_emplace(w.id, Reported{now_ms, {}}).first->second;
    api::StreamTarget t;
    t.id = static_cast<long>(global);
    t.x_m = w.xy_m.x();
    t.y_m = w.xy_m.y();
    t.vx_mps = w.velocity_mps.x();
    t.vy_mps = w.velocity_mps.y();
    t.cov_xx = w.covariance_m2(0, 0);
    t.cov_xy = w.covariance_m2(0, 1);
    t.cov_yy = w.covariance_m2(1, 1);
    t.height_m = w.height_m;
    t.cameras = w.cameras;
    t.cls = w.cls;
    for (std::int64_t c : t.cameras) InsertSorted(&reported_track.cameras, c);
    points.push_back({.track_id = global,
                      .time_ms = now_ms,
                      .x_m = t.x_m,
                      .y_m = t.y_m,
                      .cov_xx = t.cov_xx,
                      .cov_xy = t.cov_xy,
                      .cov_yy = t.cov_yy,
                      .height_m = t.height_m,
                      .cameras = t.cameras,
                      .cls = w.cls});
    message.targets.push_back(std::move(t));
  }
  live_targets_ = static_cast<long>(message.targets.size());
  if (sinks_.stream != nullptr) {
    sinks_.stream->PublishPositions(message);
    if (message.latest_capture_ms > 0) {
      MutexLock lock(&stats_mutex_);
      publish_latency_ms_.Add(UnixNowS() * 1000 - static_cast<double>(message.latest_capture_ms));
    }
  }
  if (sinks_.tracks != nullptr && (!points.empty() || !ends.empty())) {
    sinks_.tracks->Submit(std::move(points), std::move(ends));
  }
  MutexLock lock(&stats_mutex_);
  fusion_stats_ = world_->stats();
}

}  // namespace campos::server
