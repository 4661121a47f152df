#include "server/live/live_service.hpp"

#include <algorithm>
#include <atomic>
#include <deque>
#include <map>
#include <mutex>
#include <thread>

#include "engine/thread_annotations.hpp"
#include "server/live/camera_scheduler.hpp"
#include "server/live/camera_stage.hpp"
#include "server/live/capture_stage.hpp"
#include "server/live/fusion_stage.hpp"
#include "server/live/metrics.hpp"
#include "server/live/scan_bus.hpp"
#include "server/store/track_writer.hpp"

namespace campos::server {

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

namespace {

FusionStageOptions FusionOptionsOf(const LiveServiceOptions& o) {
  return {.positions_rate_hz = o.positions_rate_hz,
          .reorder_window_s = o.reorder_window_s,
          .max_hold_s = o.max_hold_s,
          .fusion = o.fusion,
          .report = o.report,
          .first_track_id = o.first_track_id};
}

// One camera as it runs now: its pipeline stage and, when it streams, its capture. A restart
// makes a new one.
struct LiveCamera {
  std::shared_ptr<CameraStage> stage;
  std::unique_ptr<CaptureStage> capture;  // null when disabled or its pipeline failed
};

}  // namespace

struct LiveService::Impl {
  Impl(LiveServiceOptions o, api::CameraRepository* c, api::CalibrationRepository* k, LiveSinks s,
       const Logger* l)
      : options(std::move(o)),
        cameras_repo(c),
        calibrations(k),
        sinks(s),
        logger(l),
        bus(options.fusion_queue),
        scheduler(options.frame_queue, &bus),
        fusion(FusionOptionsOf(options), &bus, sinks) {}

  std::shared_ptr<LiveCamera> MakeCamera(const api::Camera& record) {
    std::optional<engine::calib::Calibration> calibration;
    if (record.enabled && calibrations != nullptr) {
      auto active = calibrations->Active(record.id);
      if (active.ok()) calibration = active->calibration;
    }
    auto cam = std::make_shared<LiveCamera>();
    cam->stage = std::make_shared<CameraStage>(record, std::move(calibration), options.pipeline,
                                               options.model_error, &frame_serials, logger);
    if (!cam->stage->has_pipeline()) return cam;
    cam->capture = std::make_unique<CaptureStage>(
        record, options.capture, cam->stage, &scheduler,
        [this](const CameraStage& stage) { PublishState(stage); }, logger);
    return cam;
  }

  void StartCamera(const std::shared_ptr<LiveCamera>& cam) {
    {
      MutexLock lock(&cameras_mutex);
      running[cam->stage->id()] = cam;
    }
    UpdateCoverage();  // a camera that positions, or no longer does, changes what is covered
    PublishState(*cam->stage);
    if (cam->capture) cam->capture->Start();
  }

  // Runs on the control thread: brings the camera in line with the repository.
  void Reload(std::int64_t id) {
    std::shared_ptr<LiveCamera> old;
    {
      MutexLock lock(&cameras_mutex);
      if (auto it = running.find(id); it != running.end()) {
        old = it->second;
        running.erase(it);
      }
    }
    if (old && old->capture) old->capture->Stop();
    auto record = cameras_repo->Get(id);
    if (!record.ok()) {
      UpdateCoverage();
      if (old) {
        logger->Info("camera_removed", {{"camera", id}, {"name", old->stage->name()}});
        if (sinks.stream != nullptr) {
          api::CameraMessage m = old->stage->StateMessage();
          m.state = "deleted";
          m.error = "";
          sinks.stream->PublishCamera(m);
        }
      }
      return;
    }
    auto cam = MakeCamera(*record);
    logger->Info(old ? "camera_restarted" : "camera_started",
                 {{"camera", id},
                  {"name", cam->stage->name()},
                  {"enabled", cam->stage->enabled()},
                  {"positioning", cam->stage->positioning()},
                  {"positioning_error", cam->stage->positioning_error()}});
    StartCamera(cam);
  }

  void PublishState(const CameraStage& stage) {
    if (sinks.stream != nullptr) sinks.stream->PublishCamera(stage.StateMessage());
  }

  void UpdateCoverage() {
    std::vector<engine::fuse::CameraCoverage> views;
    for (const auto& cam : Running()) {
      if (auto view = cam->stage->Coverage(options.coverage)) views.push_back(std::move(*view));
    }
    fusion.SetCoverage(std::move(views));
  }

  void ControlLoop() {
    for (;;) {
      std::int64_t id = 0;
      {
        MutexLock lock(&control_mutex);
        while (!stopping_control && control.empty()) control_cv.Wait(lock);
        if (stopping_control) return;
        id = control.front();
        control.pop_front();
      }
      Reload(id);
    }
  }

  void Queue(std::int64_t id) {
    {
      MutexLock lock(&control_mutex);
      if (std::find(control.begin(), control.end(), id) == control.end()) control.push_back(id);
    }
    control_cv.NotifyOne();
  }

  void StopControl() {
    {
      MutexLock lock(&control_mutex);
      stopping_control = true;
    }
    control_cv.NotifyAll();
    if (control_thread.joinable()) control_thread.join();
  }

  std::shared_ptr<LiveCamera> Find(std::int64_t id) const {
    MutexLock lock(&cameras_mutex);
    auto it = running.find(id);
    return it == running.end() ? nullptr : it->second;
  }

  std::vector<std::shared_ptr<LiveCamera>> Running() const {
    std::vector<std::shared_ptr<LiveCamera>> cams;
    MutexLock lock(&cameras_mutex);
    for (const auto& [id, cam] : running) cams.push_back(cam);
    return cams;
  }

  const LiveServiceOptions options;
  api::CameraRepository* const cameras_repo;
  api::CalibrationRepository* const calibrations;
  const LiveSinks sinks;
  const Logger* const logger;

  std::atomic<std::uint64_t> frame_serials{0};  // the last frame serial given (CameraStage)
  std::atomic<std::int64_t> live_encodes{0};

  // The stages, in the order the data flows; destroyed (stopped) in reverse.
  InProcessScanBus bus;
  CameraScheduler scheduler;
  FusionStage fusion;

  mutable Mutex cameras_mutex;
  std::map<std::int64_t, std::shared_ptr<LiveCamera>> running GUARDED_BY(cameras_mutex);

  Mutex control_mutex;
  CondVar control_cv;
  std::deque<std::int64_t> control GUARDED_BY(control_mutex);
  bool stopping_control GUARDED_BY(control_mutex) = false;
  std::thread control_thread;

  std::once_flag start_once;
  std::once_flag stop_once;
};

LiveService::LiveService(LiveServiceOptions options, api::CameraRepository* cameras,
                         api::CalibrationRepository* calibrations, LiveSinks sinks,
                         const Logger* logger)
    : impl_(std::make_unique<Impl>(std::move(options), cameras, calibrations, sinks, logger)) {}

LiveService::~LiveService() { Stop(); }

void LiveService::Start() {
  std::call_once(impl_->start_once, [this] {
    Impl& s = *impl_;
    int n = s.options.workers > 0
                ? s.options.workers
                : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
    s.scheduler.Start(n);
    s.fusion.Start();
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
    s.StopControl();
    for (auto& cam : s.Running()) {
      if (cam->capture) cam->capture->Stop();
    }
    s.scheduler.Stop();
    s.fusion.Stop();  // closes the bus: fusion takes the last scans and publishes once more
  });
}

void LiveService::CameraChanged(std::int64_t camera_id) { impl_->Queue(camera_id); }
void LiveService::CameraDeleted(std::int64_t camera_id) { impl_->Queue(camera_id); }

std::vector<std::string> LiveService::CameraStateMessages() const {
  std::vector<std::string> out;
  for (const auto& cam : impl_->Running()) out.push_back(api::ToJson(cam->stage->StateMessage()));
  return out;
}

engine::Result<api::CameraStatus> LiveService::Status(std::int64_t camera_id) const {
  auto cam = impl_->Find(camera_id);
  if (!cam) return engine::NotFound("camera " + std::to_string(camera_id) + " is not running");
  api::CameraStatus st;
  st.id = camera_id;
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
    st.frames_dropped = cam->capture->frames_dropped();
  }
  cam->stage->FillStatus(capture, &st);
  return st;
}

engine::Result<std::string> LiveService::SnapshotJpeg(std::int64_t camera_id, bool overlay) const {
  auto cam = impl_->Find(camera_id);
  if (!cam) return engine::NotFound("camera " + std::to_string(camera_id) + " is not running");
  return cam->stage->SnapshotJpeg(overlay);
}

engine::Result<api::LiveFrame> LiveService::LiveJpeg(std::int64_t camera_id, bool overlay) const {
  auto cam = impl_->Find(camera_id);
  if (!cam) return engine::NotFound("camera " + std::to_string(camera_id) + " is not running");
  return cam->stage->LiveJpeg(overlay, &impl_->live_encodes);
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
  std::vector<CameraMetrics> cameras;
  for (const auto& cam : s.Running()) {
    auto st = Status(cam->stage->id());
    if (st.ok()) cameras.push_back({cam->stage->id(), cam->stage->name(), *st});
  }
  std::optional<StreamSinkStats> stream;
  if (s.sinks.stream != nullptr) stream = s.sinks.stream->Stats();
  std::optional<store::TrackWriterStats> tracks;
  if (s.sinks.tracks != nullptr) tracks = s.sinks.tracks->Stats();
  return PrometheusText(cameras, s.fusion.Stats(), stream, tracks);
}

}  // namespace campos::server
