#include "server/live/live_service.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <map>
#include <mutex>
#include <set>
#include <sstream>
#include <thread>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "api/source_url.hpp"
#include "api/stream_messages.hpp"
#include "server/http/stream_hub.hpp"
#include "server/store/track_writer.hpp"

namespace campos::server {
namespace {

using SteadyClock = std::chrono::steady_clock;

// Positions lag the wall clock by at most this when frames stop coming (see FusionLoop).
constexpr double kMaxReportLagS = 1.0;

double UnixNowS() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}
std::int64_t ToMs(double unix_s) { return static_cast<std::int64_t>(std::llround(unix_s * 1000)); }

// The last `capacity` values, for medians and percentiles of recent frames.
class Window {
 public:
  explicit Window(std::size_t capacity) : capacity_(capacity) {}
  void Add(double v) {
    if (values_.size() < capacity_) {
      values_.push_back(v);
    } else {
      values_[next_] = v;
    }
    next_ = (next_ + 1) % capacity_;
  }
  // The q-quantile (0..1) by nearest rank; 0 when empty.
  double Quantile(double q) const {
    if (values_.empty()) return 0;
    std::vector<double> v = values_;
    auto k = static_cast<std::size_t>(std::min<double>(
        static_cast<double>(v.size() - 1), std::floor(q * static_cast<double>(v.size()))));
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
    return v[k];
  }

 private:
  std::size_t capacity_;
  std::vector<double> values_;
  std::size_t next_ = 0;
};

// Frames processed per second over the last few seconds.
class RateMeter {
 public:
  void Tick(SteadyClock::time_point t) {
    times_.push_back(t);
    while (!times_.empty() && t - times_.front() > std::chrono::seconds(5)) times_.pop_front();
  }
  double PerSecond(SteadyClock::time_point now) const {
    std::size_t n = 0;
    for (auto t : times_) n += now - t <= std::chrono::seconds(5);
    if (n < 2) return 0;
    double span = std::chrono::duration<double>(now - times_.front()).count();
    return span > 0 ? static_cast<double>(n) / std::max(span, 1.0) : 0;
  }

 private:
  std::deque<SteadyClock::time_point> times_;
};

// A track's label on the pictures. The hook for classes: once TrackOutput carries a class
// ("person", "car"), it follows the id here ("12 person").
std::string TrackLabel(const engine::track::TrackOutput& track) { return std::to_string(track.id); }

// The snapshot's and the live MJPEG's picture: the frame, with the overlay its detections
// (orange, thin) and its tracks with their labels (green), as JPEG quality 80.
engine::Result<std::string> EncodePicture(cv::Mat image,
                                          const std::vector<engine::detect::Detection>& detections,
                                          const std::vector<engine::track::TrackOutput>& tracks,
                                          bool overlay) {
  if (overlay) {
    // Drawn on a copy: `image` shares its pixels with the camera's last frame.
    if (image.channels() == 1) {
      cv::cvtColor(image, image, cv::COLOR_GRAY2BGR);
    } else {
      image = image.clone();
    }
    for (const auto& d : detections) {
      cv::rectangle(image, cv::Rect(d.box_px), cv::Scalar(0, 200, 255), 1);
    }
    for (const auto& t : tracks) {
      cv::rectangle(image, cv::Rect(t.box_px), cv::Scalar(0, 255, 0), 2);
      cv::putText(image, TrackLabel(t),
                  cv::Point(static_cast<int>(t.box_px.x), static_cast<int>(t.box_px.y) - 3),
                  cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 255, 0), 1);
    }
  }
  std::vector<unsigned char> jpeg;
  if (!cv::imencode(".jpg", image, jpeg, {cv::IMWRITE_JPEG_QUALITY, 80})) {
    return engine::Internal("JPEG encoding failed");
  }
  return std::string(jpeg.begin(), jpeg.end());
}

std::string EscapeLabel(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '\\' || c == '"') out += '\\';
    if (c == '\n') {
      out += "\\n";
      continue;
    }
    out += c;
  }
  return out;
}

}  // namespace

bool LiveServiceOptions::IsValid(std::string* error) const {
  if (workers < 0 || workers > 256) {
    *error = "workers must be from 0 (one per core) to 256";
    return false;
  }
  if (frame_queue < 1 || frame_queue > 100) {
    *error = "frame_queue must be from 1 to 100";
    return false;
  }
  if (!(positions_rate_hz >= 0.1 && positions_rate_hz <= 100)) {
    *error = "positions_rate_hz must be from 0.1 to 100";
    return false;
  }
  if (!(reorder_window_s >= 0 && reorder_window_s <= 2)) {
    *error = "reorder_window_s must be from 0 to 2 seconds";
    return false;
  }
  if (!(max_hold_s >= reorder_window_s && max_hold_s <= 5)) {
    *error = "max_hold_s must be from reorder_window_s to 5 seconds";
    return false;
  }
  if (fusion_queue < 1) {
    *error = "fusion_queue must be at least 1";
    return false;
  }
  if (first_track_id < 1) {
    *error = "first_track_id must be positive";
    return false;
  }
  return pipeline.IsValid(error) && fusion.IsValid(error) && report.IsValid(error) &&
         coverage.IsValid(error) && capture.IsValid(error);
}

// One camera as it runs now. A restart makes a new Camera; the old one is stopped and dropped
// when the last worker lets go of it.
struct Camera {
  std::int64_t id = 0;
  std::string name;
  std::string url;
  bool enabled = true;
  std::unique_ptr<ingest::CameraCapture> capture;  // null when disabled

  std::atomic<bool> stopped{false};

  // The handoff from the capture thread to the workers.
  std::mutex slot_mutex;
  std::condition_variable slot_space;  // a backpressure capture waits on it for room
  // A file read as fast as possible (pace=fast) waits for room instead of dropping: its frames
  // are all wanted, as fast as processing takes them. Live sources drop the oldest.
  bool backpressure = false;
  std::deque<ingest::Frame> slot;  // GUARDED_BY(slot_mutex), oldest first
  bool scheduled = false;          // GUARDED_BY(slot_mutex): in the ready queue or being run
  std::int64_t dropped = 0;        // GUARDED_BY(slot_mutex)

  // Used by one worker at a time (scheduled guarantees it).
  std::unique_ptr<engine::pipeline::CameraPipeline> pipeline;

  // What the API reads.
  mutable std::mutex state_mutex;
  api::CameraState state = api::CameraState::kConnecting;  // GUARDED_BY(state_mutex)
  std::string last_error;                                  // GUARDED_BY(state_mutex)
  std::int64_t since_ms = 0;                               // GUARDED_BY(state_mutex)
  std::int64_t processed = 0;                              // GUARDED_BY(state_mutex)
  std::int64_t pipeline_errors = 0;                        // GUARDED_BY(state_mutex)
  Window processing_ms{200};                               // GUARDED_BY(state_mutex)
  Window latency_ms{200};                                  // GUARDED_BY(state_mutex)
  RateMeter out_rate;                                      // GUARDED_BY(state_mutex)
  cv::Mat last_frame;                                      // GUARDED_BY(state_mutex)
  std::uint64_t frame_serial = 0;  // GUARDED_BY(state_mutex): last_frame's, from Impl::serials
  std::vector<engine::detect::Detection> last_detections;  // GUARDED_BY(state_mutex)
  std::vector<engine::track::TrackOutput> last_tracks;     // GUARDED_BY(state_mutex)
  bool positioning = false;                                // GUARDED_BY(state_mutex)
  std::string positioning_error;                           // GUARDED_BY(state_mutex)
  std::optional<engine::calib::Calibration> calibration;   // set before Start, then read-only
  double max_range_m = 0;  // the camera's own range for fusion's coverage (0: none); read-only

  // The live MJPEG's JPEG of the latest frame, without and with the overlay ([0], [1]): encoded
  // by the first client that asks for a new frame, shared by the others. Held while encoding, so
  // that a second client asking at the same tick waits for it rather than encoding again.
  std::mutex jpeg_mutex;
  api::LiveFrame encoded[2];  // GUARDED_BY(jpeg_mutex)
};

// Unavailable, in words: the camera runs but has given no frame yet. Holds cam.state_mutex.
engine::Status NoFrameYet(const Camera& cam) {
  return engine::Unavailable("camera " + std::to_string(cam.id) + " has no frame yet (state " +
                             api::CameraStateName(cam.state) +
                             (cam.last_error.empty() ? "" : ": " + cam.last_error) + ")");
}

// What a worker hands to fusion: one camera's positioned targets at one capture time.
struct CameraScan {
  std::int64_t camera_id = 0;
  double time_s = 0;  // capture time, Unix seconds
  std::vector<engine::fuse::WorldObservation> observations;
};

// A world track once reported: when it was first, and every camera behind it since (ascending),
// for its track_end message.
struct Reported {
  std::int64_t start_ms = 0;
  std::vector<std::int64_t> cameras;
};

struct LiveService::Impl {
  Impl(LiveServiceOptions o, api::CameraRepository* c, api::CalibrationRepository* k, StreamHub* h,
       store::TrackWriter* w, const Logger* l)
      : options(std::move(o)), cameras_repo(c), calibrations(k), hub(h), writer(w), logger(l) {}

  // --- cameras ---------------------------------------------------------------------------------

  std::shared_ptr<Camera> MakeCamera(const api::Camera& record) {
    auto cam = std::make_shared<Camera>();
    cam->id = record.id;
    cam->name = record.name;
    cam->url = record.url;
    cam->enabled = record.enabled;
    cam->max_range_m = record.options.max_range_m;
    cam->since_ms = ToMs(UnixNowS());
    if (!record.enabled) {
      cam->state = api::CameraState::kDisabled;
      return cam;
    }
    std::optional<engine::calib::Calibration> calibration;
    if (calibrations != nullptr) {
      auto active = calibrations->Active(record.id);
      if (active.ok()) calibration = active->calibration;
    }
    cam->calibration = calibration;
    engine::pipeline::PipelineOptions pipeline_options = options.pipeline;
    pipeline_options.model = record.options.model;
    pipeline_options.shadow = record.options.shadow;
    if (record.options.grey) pipeline_options.vibe.colour = false;
    auto pipeline = engine::pipeline::CameraPipeline::Create(std::to_string(record.id),
                                                             pipeline_options, calibration);
    if (!pipeline.ok()) {
      cam->state = api::CameraState::kFailed;
      cam->last_error = "cannot build its pipeline: " + pipeline.status().message();
      return cam;
    }
    cam->pipeline = std::move(*pipeline);
    cam->positioning = cam->pipeline->positioning();
    cam->positioning_error = cam->pipeline->positioning_error();
    if (auto spec = ingest::ParseSourceUrl(record.url); spec.ok()) {
      cam->backpressure = spec->kind == ingest::SourceKind::kFile && !spec->realtime;
    }
    std::weak_ptr<Camera> weak = cam;
    cam->capture = std::make_unique<ingest::CameraCapture>(
        record.url, options.capture,
        [this, weak](ingest::Frame&& frame) {
          if (auto c = weak.lock()) OnFrame(c, std::move(frame));
        },
        [this, weak](api::CameraState state, const std::string& error) {
          if (auto c = weak.lock()) OnState(*c, state, error);
        },
        logger, ingest::SourceFactory{}, LogCamera{record.id, record.name});
    return cam;
  }

  void StartCamera(const std::shared_ptr<Camera>& cam) {
    {
      std::lock_guard lock(cameras_mutex);
      running[cam->id] = cam;
    }
    UpdateCoverage();  // a camera that positions, or no longer does, changes what is covered
    PublishState(*cam);
    if (cam->capture) cam->capture->Start();
  }

  void StopCamera(const std::shared_ptr<Camera>& cam) {
    {
      std::lock_guard lock(cam->slot_mutex);
      cam->stopped = true;
    }
    cam->slot_space.notify_all();  // a capture waiting for room gives up
    if (cam->capture) cam->capture->Stop();
    std::lock_guard lock(cam->slot_mutex);
    cam->slot.clear();
  }

  // Runs on the control thread: brings the camera in line with the repository.
  void Reload(std::int64_t id) {
    std::shared_ptr<Camera> old;
    {
      std::lock_guard lock(cameras_mutex);
      if (auto it = running.find(id); it != running.end()) {
        old = it->second;
        running.erase(it);
      }
    }
    if (old) StopCamera(old);
    auto record = cameras_repo->Get(id);
    if (!record.ok()) {
      UpdateCoverage();
      if (old) {
        logger->Info("camera_removed", {{"camera", id}, {"name", old->name}});
        if (hub != nullptr) {
          api::CameraMessage m = StateMessage(*old);
          m.state = "deleted";
          m.error = "";
          hub->PublishCamera(m);
        }
      }
      return;
    }
    auto cam = MakeCamera(*record);
    logger->Info(old ? "camera_restarted" : "camera_started",
                 {{"camera", id},
                  {"name", cam->name},
                  {"enabled", cam->enabled},
                  {"positioning", cam->positioning},
                  {"positioning_error", cam->positioning_error}});
    StartCamera(cam);
  }

  void OnState(Camera& cam, api::CameraState state, const std::string& error) {
    if (cam.stopped) return;
    {
      std::lock_guard lock(cam.state_mutex);
      if (cam.state == state && cam.last_error == error) return;
      cam.state = state;
      if (!error.empty() || state == api::CameraState::kStreaming) cam.last_error = error;
      cam.since_ms = ToMs(UnixNowS());
    }
    PublishState(cam);
  }

  api::CameraMessage StateMessage(const Camera& cam) const {
    std::lock_guard lock(cam.state_mutex);
    api::CameraMessage m;
    m.time_ms = ToMs(UnixNowS());
    m.camera_id = cam.id;
    m.name = cam.name;
    m.state = api::CameraStateName(cam.state);
    m.error = cam.last_error;
    return m;
  }

  void PublishState(const Camera& cam) {
    if (hub != nullptr) hub->PublishCamera(StateMessage(cam));
  }

  // --- capture -> workers ----------------------------------------------------------------------

  // On the camera's capture thread.
  void OnFrame(const std::shared_ptr<Camera>& cam, ingest::Frame&& frame) {
    if (cam->stopped) return;
    bool schedule = false;
    {
      std::unique_lock lock(cam->slot_mutex);
      if (cam->backpressure) {
        cam->slot_space.wait(
            lock, [&] { return cam->stopped || cam->slot.size() < options.frame_queue; });
        if (cam->stopped) return;
      }
      cam->slot.push_back(std::move(frame));
      while (cam->slot.size() > options.frame_queue) {
        cam->slot.pop_front();
        ++cam->dropped;
      }
      if (!cam->scheduled) {
        cam->scheduled = true;
        schedule = true;
      }
    }
    if (schedule) {
      std::lock_guard lock(ready_mutex);
      ready.push_back(cam);
      ready_cv.notify_one();
    }
  }

  void WorkerLoop() {
    for (;;) {
      std::shared_ptr<Camera> cam;
      {
        std::unique_lock lock(ready_mutex);
        ready_cv.wait(lock, [&] { return stopping_workers || !ready.empty(); });
        if (ready.empty()) return;  // stopping and nothing left
        cam = std::move(ready.front());
        ready.pop_front();
      }
      ingest::Frame frame;
      {
        std::lock_guard lock(cam->slot_mutex);
        if (cam->slot.empty() || cam->stopped) {
          cam->scheduled = false;
          continue;
        }
        frame = std::move(cam->slot.front());
        cam->slot.pop_front();
      }
      cam->slot_space.notify_one();
      ProcessFrame(*cam, frame);
      bool again = false;
      {
        std::lock_guard lock(cam->slot_mutex);
        again = !cam->slot.empty() && !cam->stopped;
        if (!again) cam->scheduled = false;
      }
      if (again) {  // to the back of the queue: one frame per turn, fair between cameras
        std::lock_guard lock(ready_mutex);
        ready.push_back(cam);
        ready_cv.notify_one();
      }
    }
  }

  void ProcessFrame(Camera& cam, ingest::Frame& frame) {
    const auto t0 = SteadyClock::now();
    auto out = cam.pipeline->Process(frame.image, frame.capture_unix_s);
    const auto t1 = SteadyClock::now();
    if (!out.ok()) {
      std::int64_t errors = 0;
      {
        std::lock_guard lock(cam.state_mutex);
        errors = ++cam.pipeline_errors;
        cam.last_error = "processing failed: " + out.status().message();
      }
      if (errors == 1 || errors % 1000 == 0) {
        logger->Warn("camera_processing_failed", {{"camera", cam.id},
                                                  {"name", cam.name},
                                                  {"error", out.status().message()},
                                                  {"count", errors}});
      }
      return;
    }
    {
      std::lock_guard lock(cam.state_mutex);
      ++cam.processed;
      cam.processing_ms.Add(std::chrono::duration<double, std::milli>(t1 - t0).count());
      cam.latency_ms.Add(std::chrono::duration<double, std::milli>(t1 - frame.captured).count());
      cam.out_rate.Tick(t1);
      cam.last_frame = frame.image;  // the frame is ours: no copy
      cam.frame_serial = ++frame_serials;
      cam.last_detections = out->detections;
      cam.last_tracks = out->tracks;
      if (cam.positioning && !cam.pipeline->positioning()) {
        cam.positioning = false;
        cam.positioning_error = cam.pipeline->positioning_error();
        logger->Warn("camera_cannot_position",
                     {{"camera", cam.id}, {"name", cam.name}, {"reason", cam.positioning_error}});
      }
    }
    if (!cam.positioning || cam.stopped) return;
    CameraScan scan;
    scan.camera_id = cam.id;
    scan.time_s = frame.capture_unix_s;
    scan.observations = std::move(out->observations);
    {
      std::lock_guard lock(fusion_mutex);
      fusion_in.push_back(std::move(scan));
      while (fusion_in.size() > options.fusion_queue) {
        fusion_in.pop_front();
        ++fusion_dropped;
      }
    }
    // Fusion takes its queue at each tick of the positions rate (FusionLoop): no wake-up here.
  }

  // --- fusion ----------------------------------------------------------------------------------

  void UpdateCoverage() {
    std::vector<engine::fuse::CameraCoverage> views;
    {
      std::lock_guard lock(cameras_mutex);
      for (const auto& [id, cam] : running) {
        std::lock_guard state_lock(cam->state_mutex);
        if (cam->positioning && cam->calibration) {
          views.emplace_back(*cam->calibration, cam->max_range_m, options.coverage);
        }
      }
    }
    auto shared =
        std::make_shared<const std::vector<engine::fuse::CameraCoverage>>(std::move(views));
    std::lock_guard lock(coverage_mutex);
    coverage = std::move(shared);
  }

  // How many running, positioning cameras see a person at a ground point (coverage.hpp).
  int Covering(const Eigen::Vector2d& xy) const {
    std::shared_ptr<const std::vector<engine::fuse::CameraCoverage>> views;
    {
      std::lock_guard lock(coverage_mutex);
      views = coverage;
    }
    return views ? engine::fuse::CountSeeing(*views, xy) : 0;
  }

  void FusionLoop() {
    engine::fuse::WorldTracker world(options.fusion);
    const auto period = std::chrono::duration_cast<SteadyClock::duration>(
        std::chrono::duration<double>(1.0 / options.positions_rate_hz));
    auto next_tick = SteadyClock::now() + period;
    std::vector<CameraScan> pending;
    std::map<long, Reported> started;  // reported world id -> its first time and cameras
    std::set<long> alive;              // world ids confirmed at the last tick
    // Per camera: the capture time of its newest scan, and when that arrived (Unix seconds).
    std::map<std::int64_t, std::pair<double, double>> delivered;
    const engine::fuse::CoverageFn covering = [this](const Eigen::Vector2d& xy) {
      return Covering(xy);
    };
    bool last_round = false;
    for (;;) {
      {
        std::unique_lock lock(fusion_mutex);
        fusion_cv.wait_until(lock, next_tick, [&] { return stopping_fusion; });
        last_round = stopping_fusion;
        for (auto& s : fusion_in) pending.push_back(std::move(s));
        fusion_in.clear();
      }
      const double now_s = UnixNowS();
      for (const CameraScan& s : pending) {
        auto& [latest, arrived] = delivered[s.camera_id];
        latest = std::max(latest, s.time_s);
        arrived = now_s;
      }
      // A camera silent for a second (stopped, failing) holds nobody back.
      std::erase_if(delivered, [now_s](const auto& kv) { return now_s - kv.second.second > 1.0; });
      // Scans are fused in capture-time order. The watermark: every camera that delivers has
      // delivered up to its newest scan, so scans up to the oldest of those can be fused
      // without one arriving later in the past (which fusion would drop). A camera far behind
      // holds the rest back at most max_hold_s; the reorder window is the least wait.
      std::stable_sort(
          pending.begin(), pending.end(),
          [](const CameraScan& a, const CameraScan& b) { return a.time_s < b.time_s; });
      double watermark = now_s - options.reorder_window_s;
      for (const auto& [id, d] : delivered) watermark = std::min(watermark, d.first);
      watermark = std::max(watermark, now_s - options.max_hold_s);
      const double release_before = last_round ? 1e300 : watermark;
      std::size_t taken = 0;
      for (; taken < pending.size() && pending[taken].time_s <= release_before; ++taken) {
        if (!pending[taken].observations.empty()) world.AddScan(pending[taken].observations);
        latest_capture_s = std::max(latest_capture_s.load(), pending[taken].time_s);
      }
      pending.erase(pending.begin(), pending.begin() + static_cast<std::ptrdiff_t>(taken));
      fusion_scans += static_cast<long>(taken);
      if (SteadyClock::now() < next_tick && !last_round) continue;
      next_tick += period;
      if (next_tick < SteadyClock::now()) next_tick = SteadyClock::now() + period;
      // Positions as of the newest capture fused, not of the wall clock: a camera sees a track
      // when it updated it within seen_window_s, which processing latency must not eat up. When
      // no frame arrives for a while, time goes on anyway, so that tracks end.
      const double report_s = std::max(latest_capture_s.load(), now_s - kMaxReportLagS);
      Publish(&world, report_s, covering, &started, &alive);
      if (last_round) break;
    }
    std::lock_guard lock(stats_mutex);
    fusion_stats = world.stats();
  }

  void Publish(engine::fuse::WorldTracker* world, double now_s,
               const engine::fuse::CoverageFn& covering, std::map<long, Reported>* started,
               std::set<long>* alive) {
    // No frame fused since the last message, and the clock has not moved on it: nothing new.
    if (ToMs(now_s) == last_published_ms) return;
    last_published_ms = ToMs(now_s);
    const auto tracks = world->Tracks(now_s);
    const auto reported = engine::fuse::SelectReported(tracks, now_s, covering, options.report);
    const std::int64_t now_ms = ToMs(now_s);
    // Ends: confirmed tracks of the last round that fusion no longer has.
    std::set<long> now_alive;
    for (const auto& t : tracks) now_alive.insert(t.id);
    std::vector<store::TrackEnd> ends;
    for (long id : *alive) {
      if (now_alive.count(id) != 0) continue;
      auto it = started->find(id);
      if (it == started->end()) continue;  // never reported: nothing to end
      const std::int64_t global = options.first_track_id - 1 + id;
      ends.push_back({global, now_ms});
      if (hub != nullptr) {
        hub->PublishTrackEnd(
            {now_ms, static_cast<long>(global), it->second.start_ms, it->second.cameras});
      }
      started->erase(it);
      ++tracks_ended;
    }
    *alive = std::move(now_alive);

    api::PositionsMessage message;
    message.time_ms = now_ms;
    message.latest_capture_ms = latest_capture_s > 0 ? ToMs(latest_capture_s) : 0;
    std::vector<store::TrackPoint> points;
    for (const auto& w : reported) {
      const std::int64_t global = options.first_track_id - 1 + w.id;
      Reported& reported_track = started->try_emplace(w.id, Reported{now_ms, {}}).first->second;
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
      for (const auto& name : w.cameras) {
        try {
          t.cameras.push_back(std::stoll(name));
        } catch (const std::exception&) {
        }
      }
      for (std::int64_t c : t.cameras) {
        auto at = std::lower_bound(reported_track.cameras.begin(), reported_track.cameras.end(), c);
        if (at == reported_track.cameras.end() || *at != c) reported_track.cameras.insert(at, c);
      }
      store::TrackPoint p;
      p.track_id = global;
      p.time_ms = now_ms;
      p.x_m = t.x_m;
      p.y_m = t.y_m;
      p.cov_xx = t.cov_xx;
      p.cov_xy = t.cov_xy;
      p.cov_yy = t.cov_yy;
      p.height_m = t.height_m;
      p.cameras = t.cameras;
      points.push_back(std::move(p));
      message.targets.push_back(std::move(t));
    }
    live_targets = static_cast<long>(message.targets.size());
    if (hub != nullptr) {
      hub->PublishPositions(message);
      if (message.latest_capture_ms > 0) {
        std::lock_guard lock(stats_mutex);
        publish_latency_ms.Add(UnixNowS() * 1000 - static_cast<double>(message.latest_capture_ms));
      }
    }
    if (writer != nullptr && (!points.empty() || !ends.empty())) {
      writer->Submit(std::move(points), std::move(ends));
    }
    std::lock_guard lock(stats_mutex);
    fusion_stats = world->stats();
  }

  // --- control ---------------------------------------------------------------------------------

  void ControlLoop() {
    for (;;) {
      std::int64_t id = 0;
      {
        std::unique_lock lock(control_mutex);
        control_cv.wait(lock, [&] { return stopping_control || !control.empty(); });
        if (stopping_control) return;
        id = control.front();
        control.pop_front();
      }
      Reload(id);
    }
  }

  void Queue(std::int64_t id) {
    {
      std::lock_guard lock(control_mutex);
      if (std::find(control.begin(), control.end(), id) == control.end()) control.push_back(id);
    }
    control_cv.notify_one();
  }

  std::shared_ptr<Camera> Find(std::int64_t id) const {
    std::lock_guard lock(cameras_mutex);
    auto it = running.find(id);
    return it == running.end() ? nullptr : it->second;
  }

  LiveServiceOptions options;
  api::CameraRepository* cameras_repo;
  api::CalibrationRepository* calibrations;
  StreamHub* hub;
  store::TrackWriter* writer;
  const Logger* logger;

  mutable std::mutex cameras_mutex;
  std::map<std::int64_t, std::shared_ptr<Camera>> running;  // GUARDED_BY(cameras_mutex)

  std::mutex ready_mutex;
  std::condition_variable ready_cv;
  std::deque<std::shared_ptr<Camera>> ready;  // GUARDED_BY(ready_mutex)
  bool stopping_workers = false;              // GUARDED_BY(ready_mutex)
  std::vector<std::thread> workers;

  mutable std::mutex fusion_mutex;
  std::condition_variable fusion_cv;  // wakes the fusion thread to stop
  std::deque<CameraScan> fusion_in;   // GUARDED_BY(fusion_mutex)
  long fusion_dropped = 0;            // GUARDED_BY(fusion_mutex)
  bool stopping_fusion = false;       // GUARDED_BY(fusion_mutex)
  std::thread fusion_thread;
  std::atomic<long> fusion_scans{0};
  std::atomic<double> latest_capture_s{0};
  std::atomic<long> live_targets{0};
  std::atomic<long> tracks_ended{0};
  std::atomic<std::uint64_t> frame_serials{0};  // the last frame serial given (Camera)
  std::atomic<std::int64_t> live_encodes{0};
  std::int64_t last_published_ms = 0;  // fusion thread only

  mutable std::mutex coverage_mutex;
  std::shared_ptr<const std::vector<engine::fuse::CameraCoverage>> coverage;  // GUARDED_BY

  mutable std::mutex stats_mutex;
  engine::fuse::FusionStats fusion_stats;  // GUARDED_BY(stats_mutex)
  Window publish_latency_ms{200};          // GUARDED_BY(stats_mutex)

  std::mutex control_mutex;
  std::condition_variable control_cv;
  std::deque<std::int64_t> control;  // GUARDED_BY(control_mutex)
  bool stopping_control = false;     // GUARDED_BY(control_mutex)
  std::thread control_thread;

  std::once_flag start_once;
  std::once_flag stop_once;
};

LiveService::LiveService(LiveServiceOptions options, api::CameraRepository* cameras,
                         api::CalibrationRepository* calibrations, StreamHub* hub,
                         store::TrackWriter* writer, const Logger* logger)
    : impl_(
          std::make_unique<Impl>(std::move(options), cameras, calibrations, hub, writer, logger)) {}

LiveService::~LiveService() { Stop(); }

void LiveService::Start() {
  std::call_once(impl_->start_once, [this] {
    Impl& s = *impl_;
    int n = s.options.workers > 0
                ? s.options.workers
                : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
    for (int i = 0; i < n; ++i) s.workers.emplace_back([&s] { s.WorkerLoop(); });
    s.fusion_thread = std::thread([&s] { s.FusionLoop(); });
    s.control_thread = std::thread([&s] { s.ControlLoop(); });
    auto list = s.cameras_repo->List();
    if (!list.ok()) {
      s.logger->Error("cameras_unreadable", {{"error", list.status().message()}});
      return;
    }
    for (const auto& record : *list) s.StartCamera(s.MakeCamera(record));
    s.logger->Info("live_started", {{"cameras", list->size()}, {"workers", n}});
  });
}

void LiveService::Stop() {
  std::call_once(impl_->stop_once, [this] {
    Impl& s = *impl_;
    {
      std::lock_guard lock(s.control_mutex);
      s.stopping_control = true;
    }
    s.control_cv.notify_all();
    if (s.control_thread.joinable()) s.control_thread.join();
    std::map<std::int64_t, std::shared_ptr<Camera>> cams;
    {
      std::lock_guard lock(s.cameras_mutex);
      cams = s.running;
    }
    for (auto& [id, cam] : cams) s.StopCamera(cam);
    {
      std::lock_guard lock(s.ready_mutex);
      s.stopping_workers = true;
    }
    s.ready_cv.notify_all();
    for (auto& t : s.workers) t.join();
    s.workers.clear();
    {
      std::lock_guard lock(s.fusion_mutex);
      s.stopping_fusion = true;
    }
    s.fusion_cv.notify_all();
    if (s.fusion_thread.joinable()) s.fusion_thread.join();
  });
}

void LiveService::CameraChanged(std::int64_t camera_id) { impl_->Queue(camera_id); }
void LiveService::CameraDeleted(std::int64_t camera_id) { impl_->Queue(camera_id); }

std::vector<std::string> LiveService::CameraStateMessages() const {
  std::vector<std::shared_ptr<Camera>> cams;
  {
    std::lock_guard lock(impl_->cameras_mutex);
    for (const auto& [id, cam] : impl_->running) cams.push_back(cam);
  }
  std::vector<std::string> out;
  for (const auto& cam : cams) out.push_back(api::ToJson(impl_->StateMessage(*cam)));
  return out;
}

engine::Result<api::CameraStatus> LiveService::Status(std::int64_t camera_id) const {
  auto cam = impl_->Find(camera_id);
  if (!cam) return engine::NotFound("camera " + std::to_string(camera_id) + " is not running");
  api::CameraStatus st;
  st.id = cam->id;
  const auto now = SteadyClock::now();
  std::optional<ingest::CaptureSnapshot> capture;
  if (cam->capture) {
    capture = cam->capture->Snapshot();
    const ingest::CaptureSnapshot& snap = *capture;
    st.frames_in = snap.frames_in;
    st.reconnects = snap.reconnects;
    st.fps_in = snap.fps_in;
    st.width = snap.width;
    st.height = snap.height;
    st.last_frame_ms = snap.last_frame_ms;
    for (ingest::StreamFailure f : ingest::kAllStreamFailures) {
      st.failures.emplace_back(ingest::StreamFailureName(f),
                               snap.failures[static_cast<std::size_t>(f)]);
    }
  }
  {
    std::lock_guard lock(cam->slot_mutex);
    st.frames_dropped = cam->dropped;
  }
  std::lock_guard lock(cam->state_mutex);
  st.state = cam->state;
  st.last_error = cam->last_error;
  // The capture's class goes with the capture's error; an error of the pipeline's has none.
  if (capture && capture->failure && !st.last_error.empty() &&
      capture->last_error == st.last_error) {
    st.failure = ingest::StreamFailureName(*capture->failure);
  }
  st.since_ms = cam->since_ms;
  st.frames_processed = cam->processed;
  st.fps_out = cam->out_rate.PerSecond(now);
  st.processing_ms = cam->processing_ms.Quantile(0.5);
  st.latency_ms = cam->latency_ms.Quantile(0.5);
  st.positioning = cam->positioning;
  st.positioning_error = cam->positioning_error;
  st.tracks = static_cast<int>(cam->last_tracks.size());
  return st;
}

engine::Result<std::string> LiveService::SnapshotJpeg(std::int64_t camera_id, bool overlay) const {
  auto cam = impl_->Find(camera_id);
  if (!cam) return engine::NotFound("camera " + std::to_string(camera_id) + " is not running");
  cv::Mat image;
  std::vector<engine::detect::Detection> detections;
  std::vector<engine::track::TrackOutput> tracks;
  {
    std::lock_guard lock(cam->state_mutex);
    if (cam->last_frame.empty()) return NoFrameYet(*cam);
    image = cam->last_frame;
    if (overlay) {
      detections = cam->last_detections;
      tracks = cam->last_tracks;
    }
  }
  return EncodePicture(image, detections, tracks, overlay);
}

engine::Result<api::LiveFrame> LiveService::LiveJpeg(std::int64_t camera_id, bool overlay) const {
  auto cam = impl_->Find(camera_id);
  if (!cam) return engine::NotFound("camera " + std::to_string(camera_id) + " is not running");
  api::LiveFrame& cached = cam->encoded[overlay ? 1 : 0];
  std::lock_guard jpeg_lock(cam->jpeg_mutex);
  cv::Mat image;
  std::uint64_t serial = 0;
  std::vector<engine::detect::Detection> detections;
  std::vector<engine::track::TrackOutput> tracks;
  {
    std::lock_guard lock(cam->state_mutex);
    if (cam->last_frame.empty()) return NoFrameYet(*cam);
    serial = cam->frame_serial;
    if (cached.serial == serial) return cached;
    image = cam->last_frame;
    if (overlay) {
      detections = cam->last_detections;
      tracks = cam->last_tracks;
    }
  }
  auto jpeg = EncodePicture(image, detections, tracks, overlay);
  if (!jpeg.ok()) return jpeg.status();
  ++impl_->live_encodes;
  cached.serial = serial;
  cached.jpeg = std::make_shared<const std::string>(std::move(*jpeg));
  return cached;
}

std::int64_t LiveService::live_jpeg_encodes() const { return impl_->live_encodes.load(); }

std::optional<std::pair<int, int>> LiveService::FrameSize(std::int64_t camera_id) const {
  auto cam = impl_->Find(camera_id);
  if (!cam || !cam->capture) return std::nullopt;
  auto snap = cam->capture->Snapshot();
  if (snap.width <= 0) return std::nullopt;
  return std::make_pair(snap.width, snap.height);
}

std::string LiveService::PrometheusMetrics() const {
  const Impl& s = *impl_;
  std::ostringstream out;
  out.precision(10);
  std::vector<std::shared_ptr<Camera>> cams;
  {
    std::lock_guard lock(s.cameras_mutex);
    for (const auto& [id, cam] : s.running) cams.push_back(cam);
  }
  struct Row {
    std::string labels;
    api::CameraStatus st;
  };
  std::vector<Row> rows;
  for (const auto& cam : cams) {
    auto st = Status(cam->id);
    if (!st.ok()) continue;
    rows.push_back(
        {"camera=\"" + std::to_string(cam->id) + "\",name=\"" + EscapeLabel(cam->name) + "\"",
         *st});
  }
  auto family = [&](const char* name, const char* type, const char* help, auto value) {
    out << "# HELP " << name << ' ' << help << "\n# TYPE " << name << ' ' << type << '\n';
    for (const auto& r : rows) out << name << '{' << r.labels << "} " << value(r.st) << '\n';
  };
  family(
      "campos_camera_up", "gauge", "1 while the camera streams",
      [](const api::CameraStatus& st) { return st.state == api::CameraState::kStreaming ? 1 : 0; });
  family("campos_camera_positioning", "gauge", "1 when the camera has a usable calibration",
         [](const api::CameraStatus& st) { return st.positioning ? 1 : 0; });
  family("campos_camera_frames_in_total", "counter", "frames read from the stream",
         [](const api::CameraStatus& st) { return st.frames_in; });
  family("campos_camera_frames_processed_total", "counter", "frames through the pipeline",
         [](const api::CameraStatus& st) { return st.frames_processed; });
  family("campos_camera_frames_dropped_total", "counter",
         "frames dropped because processing fell behind",
         [](const api::CameraStatus& st) { return st.frames_dropped; });
  family("campos_camera_reconnects_total", "counter", "stream reconnections",
         [](const api::CameraStatus& st) { return st.reconnects; });
  family("campos_camera_fps_in", "gauge", "frames read per second (last 5 s)",
         [](const api::CameraStatus& st) { return st.fps_in; });
  family("campos_camera_fps_out", "gauge", "frames processed per second (last 5 s)",
         [](const api::CameraStatus& st) { return st.fps_out; });
  family("campos_camera_processing_ms", "gauge", "pipeline time per frame, median of recent frames",
         [](const api::CameraStatus& st) { return st.processing_ms; });
  family("campos_camera_latency_ms", "gauge",
         "capture to the end of processing, median of recent frames",
         [](const api::CameraStatus& st) { return st.latency_ms; });
  family("campos_camera_tracks", "gauge", "image tracks the camera follows now",
         [](const api::CameraStatus& st) { return st.tracks; });
  // One series a class (docs/reliability.md): refused, no_route, unauthorized, not_found,
  // timeout, codec, closed, other.
  out << "# HELP campos_camera_stream_failures_total failed opens and reads of the camera's "
         "stream (and stalls), by class\n# TYPE campos_camera_stream_failures_total counter\n";
  for (const auto& r : rows) {
    for (const auto& [reason, count] : r.st.failures) {
      out << "campos_camera_stream_failures_total{" << r.labels << ",reason=\"" << reason << "\"} "
          << count << '\n';
    }
  }

  engine::fuse::FusionStats fs;
  double lat50 = 0;
  double lat99 = 0;
  {
    std::lock_guard lock(s.stats_mutex);
    fs = s.fusion_stats;
    lat50 = s.publish_latency_ms.Quantile(0.5);
    lat99 = s.publish_latency_ms.Quantile(0.99);
  }
  long fusion_dropped = 0;
  {
    std::lock_guard lock(s.fusion_mutex);
    fusion_dropped = s.fusion_dropped;
  }
  auto single = [&](const char* name, const char* type, const char* help, double value) {
    out << "# HELP " << name << ' ' << help << "\n# TYPE " << name << ' ' << type << '\n'
        << name << ' ' << value << '\n';
  };
  single("campos_fusion_scans_total", "counter", "camera scans taken by fusion",
         static_cast<double>(s.fusion_scans.load()));
  single("campos_fusion_scans_dropped_total", "counter", "scans dropped: the fusion queue was full",
         static_cast<double>(fusion_dropped));
  single("campos_fusion_out_of_order_total", "counter",
         "scans older than one already fused, dropped", static_cast<double>(fs.out_of_order));
  single("campos_fusion_tracks_confirmed_total", "counter", "world tracks confirmed",
         static_cast<double>(fs.tracks_confirmed));
  single("campos_fusion_tracks_ended_total", "counter", "reported world tracks ended",
         static_cast<double>(s.tracks_ended.load()));
  single("campos_fusion_targets", "gauge", "targets in the last positions message",
         static_cast<double>(s.live_targets.load()));
  out << "# HELP campos_stream_latency_ms capture of the newest fused frame to the positions "
         "message, recent quantiles\n# TYPE campos_stream_latency_ms summary\n"
      << "campos_stream_latency_ms{quantile=\"0.5\"} " << lat50 << '\n'
      << "campos_stream_latency_ms{quantile=\"0.99\"} " << lat99 << '\n';
  if (s.hub != nullptr) {
    StreamHubStats h = s.hub->Stats();
    single("campos_ws_clients", "gauge", "WebSocket clients connected",
           static_cast<double>(h.clients));
    single("campos_ws_clients_total", "counter", "WebSocket connections accepted",
           static_cast<double>(h.clients_total));
    single("campos_ws_messages_sent_total", "counter", "WebSocket messages written",
           static_cast<double>(h.messages_sent));
    single("campos_ws_messages_queued", "gauge", "WebSocket messages waiting in client queues",
           static_cast<double>(h.messages_queued));
    single("campos_ws_positions_coalesced_total", "counter",
           "positions messages replaced by a newer one before a slow client took them",
           static_cast<double>(h.positions_coalesced));
    single("campos_ws_messages_dropped_total", "counter",
           "camera and track_end messages dropped from a full client queue",
           static_cast<double>(h.messages_dropped));
    single("campos_ws_slow_clients_disconnected_total", "counter",
           "clients closed because they could not keep up",
           static_cast<double>(h.slow_clients_disconnected));
  }
  if (s.writer != nullptr) {
    store::TrackWriterStats w = s.writer->Stats();
    single("campos_db_points_written_total", "counter", "track points committed",
           static_cast<double>(w.points_written));
    single("campos_db_batches_total", "counter", "write transactions committed",
           static_cast<double>(w.batches));
    single("campos_db_points_dropped_total", "counter", "points dropped: the write queue was full",
           static_cast<double>(w.points_dropped));
    single("campos_db_write_errors_total", "counter", "failed write transactions",
           static_cast<double>(w.write_errors));
    single("campos_db_queue_depth", "gauge", "points waiting to be written",
           static_cast<double>(w.queue_depth));
    single("campos_db_write_failing", "gauge",
           "1 while the last write of track points failed (disk full, read-only); 0 otherwise",
           w.last_error.empty() ? 0.0 : 1.0);
    out << "# HELP campos_db_write_ms write transaction time, recent quantiles\n"
        << "# TYPE campos_db_write_ms summary\n"
        << "campos_db_write_ms{quantile=\"0.5\"} " << w.p50_write_ms << '\n'
        << "campos_db_write_ms{quantile=\"0.99\"} " << w.p99_write_ms << '\n';
  }
  return out.str();
}

}  // namespace campos::server
