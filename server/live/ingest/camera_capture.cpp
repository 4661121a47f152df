#include "server/live/ingest/camera_capture.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "server/live/ingest/ffmpeg_log.hpp"

namespace campos::server::ingest {
namespace {

using api::CameraState;
using engine::StatusCode;
using Clock = std::chrono::steady_clock;

constexpr auto kFpsWindow = std::chrono::seconds(5);

std::int64_t UnixNowMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

std::string Seconds(double s) {
  char text[32];
  std::snprintf(text, sizeof text, "%g s", s);
  return text;
}

// The class of a failed open or read: what the source says, else what the status code says.
StreamFailure ClassOf(const engine::Status& status, const FrameSource* source) {
  StreamFailure failure = source != nullptr ? source->failure() : StreamFailure::kOther;
  if (failure != StreamFailure::kOther) return failure;
  if (status.code() == StatusCode::kNotFound) return StreamFailure::kNotFound;
  if (status.code() == StatusCode::kOutOfRange) return StreamFailure::kClosed;
  return StreamFailure::kOther;
}

}  // namespace

bool CaptureOptions::IsValid(std::string* error) const {
  auto fail = [error](const std::string& message) {
    if (error) *error = message;
    return false;
  };
  if (!(backoff_initial_s > 0 && backoff_initial_s <= 600)) {
    return fail("backoff_initial_s must be in (0, 600] seconds");
  }
  if (!(backoff_max_s >= backoff_initial_s && backoff_max_s <= 3600)) {
    return fail("backoff_max_s must be in [backoff_initial_s, 3600] seconds");
  }
  if (!(stall_timeout_s > 0 && stall_timeout_s <= 600)) {
    return fail("stall_timeout_s must be in (0, 600] seconds");
  }
  std::string source_error;
  if (!source.IsValid(&source_error)) return fail("source." + source_error);
  return true;
}

engine::Result<std::unique_ptr<FrameSource>> MakeFrameSourceForUrl(const std::string& url,
                                                                   const SourceOptions& options) {
  auto spec = ParseSourceUrl(url);
  if (!spec.ok()) return spec.status();
  return MakeFrameSource(*spec, options);
}

CameraCapture::CameraCapture(std::string url, CaptureOptions options, FrameSink on_frame,
                             StateSink on_state, const Logger* logger, SourceFactory factory,
                             LogCamera camera)
    : url_(std::move(url)),
      masked_url_(MaskCredentials(url_)),
      options_(std::move(options)),
      on_frame_(std::move(on_frame)),
      on_state_(std::move(on_state)),
      logger_(logger),
      factory_(factory ? std::move(factory) : SourceFactory(MakeFrameSourceForUrl)),
      camera_(std::move(camera)),
      since_ms_(UnixNowMs()) {}

CameraCapture::~CameraCapture() { Stop(); }

void CameraCapture::Start() {
  MutexLock lock(&stop_mutex_);
  if (started_) return;
  started_ = true;
  capture_thread_ = std::thread([this] { Run(); });
  watchdog_thread_ = std::thread([this] { Watch(); });
}

void CameraCapture::Stop() {
  MutexLock lock(&stop_mutex_);
  {
    MutexLock state_lock(&mutex_);
    stop_ = true;
  }
  wake_.NotifyAll();
  if (capture_thread_.joinable()) capture_thread_.join();
  if (watchdog_thread_.joinable()) watchdog_thread_.join();
}

bool CameraCapture::stopping() const {
  MutexLock lock(&mutex_);
  return stop_;
}

CaptureSnapshot CameraCapture::Snapshot() const {
  MutexLock lock(&mutex_);
  CaptureSnapshot s;
  s.state = state_;
  s.last_error = last_error_;
  s.since_ms = since_ms_;
  s.frames_in = frames_in_;
  s.reconnects = reconnects_;
  s.width = width_;
  s.height = height_;
  s.last_frame_ms = last_frame_ms_;
  s.failure = failure_;
  s.failures = failures_;
  // Frames of the last 5 s: (n - 1) intervals over the time they span.
  Clock::time_point cutoff = Clock::now() - kFpsWindow;
  auto first = std::lower_bound(recent_frames_.begin(), recent_frames_.end(), cutoff);
  auto n = std::distance(first, recent_frames_.end());
  if (n >= 2) {
    double span = std::chrono::duration<double>(recent_frames_.back() - *first).count();
    if (span > 0) s.fps_in = static_cast<double>(n - 1) / span;
  }
  return s;
}

void CameraCapture::Log(LogLevel level, std::string_view event, nlohmann::json fields) const {
  if (logger_ == nullptr || !logger_->Enabled(level)) return;
  for (auto& [name, value] : fields.items()) {
    if (value.is_string()) value = ScrubSecrets(value.get_ref<const std::string&>(), url_);
  }
  fields["url"] = masked_url_;
  logger_->Log(level, event, fields);
}

void CameraCapture::CountFailure(StreamFailure failure) {
  MutexLock lock(&mutex_);
  failure_ = failure;
  ++failures_[static_cast<std::size_t>(failure)];
}

void CameraCapture::SetState(CameraState state, const std::string& raw_error) {
  const std::string error = raw_error.empty() ? raw_error : ScrubSecrets(raw_error, url_);
  MutexLock sink_lock(&sink_mutex_);
  {
    MutexLock lock(&mutex_);
    if (state_ == state && (error.empty() || error == last_error_)) return;
    if (state_ != state) since_ms_ = UnixNowMs();
    state_ = state;
    if (!error.empty()) last_error_ = error;
  }
  if (on_state_) on_state_(state, error);
}

void CameraCapture::Fail(const std::string& error, StreamFailure failure) {
  {
    MutexLock lock(&mutex_);
    open_ = false;
  }
  CountFailure(failure);
  SetState(CameraState::kFailed, error);
  Log(LogLevel::kError, "camera_failed",
      {{"error", error}, {"failure", StreamFailureName(failure)}});
}

void CameraCapture::Run() {
  // This thread's lines, and FFmpeg's while it opens and reads, name the camera.
  ScopedLogCamera log_camera(camera_);
  ScopedFfmpegSecret ffmpeg_secret(url_);
  {
    std::string error;
    if (!options_.IsValid(&error)) {
      Fail("capture options: " + error, StreamFailure::kOther);
      return;
    }
  }
  if (on_state_) {
    MutexLock sink_lock(&sink_mutex_);
    on_state_(CameraState::kConnecting, "");
  }
  Log(LogLevel::kInfo, "camera_connecting",
      {{"state", api::CameraStateName(CameraState::kConnecting)}});
  double backoff_s = options_.backoff_initial_s;
  std::unique_ptr<FrameSource> source;
  while (!stopping()) {
    if (source == nullptr) {
      auto made = factory_(url_, options_.source);
      if (!made.ok()) {
        StreamFailure failure = ClassOf(made.status(), nullptr);
        if (made.status().code() == StatusCode::kInvalidArgument) {
          Fail(made.status().message(), failure);
          return;
        }
        if (!Backoff(made.status().message(), failure, &backoff_s)) return;
        continue;
      }
      source = std::move(made).value();
    }
    engine::Status opened = source->Open();
    if (!opened.ok()) {
      StreamFailure failure = ClassOf(opened, source.get());
      source->Close();
      if (opened.code() == StatusCode::kInvalidArgument) {
        Fail(opened.message(), failure);
        return;
      }
      if (!Backoff(opened.message(), failure, &backoff_s)) return;
      continue;
    }
    {
      MutexLock lock(&mutex_);
      open_ = true;
      stalled_ = false;
      last_activity_ = Clock::now();
    }
    StreamFailure failure = StreamFailure::kOther;
    std::optional<std::string> reason = ReadUntilFailure(source.get(), &backoff_s, &failure);
    source->Close();
    {
      MutexLock lock(&mutex_);
      open_ = false;
    }
    if (!reason) return;
    if (!Backoff(*reason, failure, &backoff_s)) return;
  }
}

std::optional<std::string> CameraCapture::ReadUntilFailure(FrameSource* source, double* backoff_s,
                                                           StreamFailure* failure) {
  while (true) {
    engine::Result<Frame> read = source->Read();
    bool stalled = false;
    bool became_streaming = false;
    {
      MutexLock lock(&mutex_);
      if (stop_) return std::nullopt;
      stalled = stalled_;
      if (!stalled && read.ok()) {
        Frame& frame = *read;
        frame.seq = frames_in_++;
        width_ = frame.image.cols;
        height_ = frame.image.rows;
        last_frame_ms_ = std::llround(frame.capture_unix_s * 1000);
        last_activity_ = Clock::now();
        recent_frames_.push_back(last_activity_);
        while (!recent_frames_.empty() && recent_frames_.front() < last_activity_ - kFpsWindow) {
          recent_frames_.pop_front();
        }
        became_streaming = state_ != CameraState::kStreaming;
      }
    }
    if (stalled) {
      *failure = StreamFailure::kTimeout;
      return "stalled: no frame for " + Seconds(options_.stall_timeout_s) +
             (read.ok() ? std::string() : " (" + read.status().message() + ")");
    }
    if (!read.ok()) {
      *failure = ClassOf(read.status(), source);
      if (read.status().code() == StatusCode::kOutOfRange ||
          read.status().code() == StatusCode::kInvalidArgument) {
        Fail(read.status().message(), *failure);
        return std::nullopt;
      }
      return read.status().message();
    }
    *backoff_s = options_.backoff_initial_s;  // a frame read: the next failure waits the least
    if (became_streaming) {
      SetState(CameraState::kStreaming, "");
      Log(LogLevel::kInfo, "camera_streaming",
          {{"width", read->image.cols}, {"height", read->image.rows}});
    }
    if (on_frame_) on_frame_(std::move(read).value());
  }
}

bool CameraCapture::Backoff(const std::string& reason, StreamFailure failure, double* backoff_s) {
  double wait_s = *backoff_s;
  {
    MutexLock lock(&mutex_);
    ++reconnects_;
  }
  CountFailure(failure);
  SetState(CameraState::kReconnecting, reason + "; next try in " + Seconds(wait_s));
  Log(LogLevel::kWarn, "camera_reconnecting",
      {{"error", reason}, {"failure", StreamFailureName(failure)}, {"retry_in_s", wait_s}});
  *backoff_s = std::min(wait_s * 2, options_.backoff_max_s);
  const auto deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                           std::chrono::duration<double>(wait_s));
  MutexLock lock(&mutex_);
  while (!stop_ && wake_.WaitUntil(lock, deadline)) {
  }
  return !stop_;
}

void CameraCapture::Watch() {
  ScopedLogCamera log_camera(camera_);
  // Checks a few times per stall timeout; a stall is noticed within ~1.25 timeouts.
  auto period = std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double>(std::clamp(options_.stall_timeout_s / 4, 0.01, 1.0)));
  auto stall = std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double>(options_.stall_timeout_s));
  while (true) {
    {
      const auto deadline = Clock::now() + period;
      MutexLock lock(&mutex_);
      while (!stop_ && wake_.WaitUntil(lock, deadline)) {
      }
      if (stop_) return;
    }
    MutexLock sink_lock(&sink_mutex_);
    std::string error;
    {
      MutexLock lock(&mutex_);
      if (stop_ || !open_ || stalled_ || Clock::now() - last_activity_ < stall) continue;
      stalled_ = true;
      if (state_ != CameraState::kStalled) since_ms_ = UnixNowMs();
      state_ = CameraState::kStalled;
      error = "no frame for " + Seconds(options_.stall_timeout_s);
      last_error_ = error;
      failure_ = StreamFailure::kTimeout;  // counted once, when the capture reconnects
    }
    if (on_state_) on_state_(CameraState::kStalled, error);
    Log(LogLevel::kWarn, "camera_stalled", {{"error", error}});
  }
}

}  // namespace campos::server::ingest
