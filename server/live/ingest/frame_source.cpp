#include "server/live/ingest/frame_source.hpp"

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <thread>

#include <opencv2/videoio.hpp>

#include "api/scene_json.hpp"
#include "engine/thread_annotations.hpp"
#include "server/live/ingest/ffmpeg_log.hpp"

namespace campos::server::ingest {
namespace {

using engine::InvalidArgument;
using engine::NotFound;
using engine::OutOfRange;
using engine::Result;
using engine::Status;
using engine::Unavailable;
using Clock = std::chrono::steady_clock;

constexpr double kDefaultFileFps = 25;  // for files that do not say their rate
constexpr double kDemoSeconds = 120;
constexpr double kDemoFps = 10;
constexpr int kDemoWidth = 768;
constexpr int kDemoHeight = 576;
constexpr std::uint32_t kDemoSeed = 1;

double UnixNow() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

std::string Seconds(double s) {
  char text[32];
  std::snprintf(text, sizeof text, "%g s", s);
  return text;
}

// Paces reads to `fps`: the n-th call returns at start + n / fps. A reader that falls more than a
// second behind (a slow consumer, a debugger) starts a new schedule instead of racing to catch up.
class Pacer {
 public:
  void Reset() { started_ = false; }
  void Wait(double fps) {
    Clock::time_point now = Clock::now();
    if (!started_) {
      started_ = true;
      start_ = now;
      n_ = 0;
    }
    auto due = start_ + std::chrono::duration_cast<Clock::duration>(
                            std::chrono::duration<double>(static_cast<double>(n_) / fps));
    if (now > due + std::chrono::seconds(1)) {
      start_ = now;
      n_ = 0;
      due = now;
    }
    std::this_thread::sleep_until(due);
    ++n_;
  }

 private:
  bool started_ = false;
  Clock::time_point start_;
  long n_ = 0;
};

// A frame's image must not share memory with the capture: OpenCV copies into a Mat it
// allocates, but a backend may hand out a header on its own buffer (no allocator, `u` null).
cv::Mat Owned(cv::Mat image) {
  if (image.u == nullptr && !image.empty()) return image.clone();
  return image;
}

// RTSP, HTTP, files and V4L2 through cv::VideoCapture.
class OpenCvSource final : public FrameSource {
 public:
  OpenCvSource(SourceSpec spec, SourceOptions options)
      : spec_(std::move(spec)), options_(options) {}
  ~OpenCvSource() override { Close(); }

  Status Open() override {
    Close();
    failure_ = StreamFailure::kOther;
    Status s = OpenCapture();
    if (!s.ok()) return s;
    fps_ = spec_.kind == SourceKind::kImageSequence ? spec_.fps : kDefaultFileFps;
    if (spec_.kind == SourceKind::kFile) {
      double rate = capture_.get(cv::CAP_PROP_FPS);
      if (std::isfinite(rate) && rate > 0 && rate <= 1000) fps_ = rate;
    }
    seq_ = 0;
    frames_this_pass_ = 0;
    pacer_.Reset();
    return Status::Ok();
  }

  Result<Frame> Read() override {
    if (!capture_.isOpened()) return engine::FailedPrecondition(Describe() + " is not open");
    bool paced = spec_.kind == SourceKind::kImageSequence ||
                 (spec_.kind == SourceKind::kFile && spec_.realtime);
    if (paced) pacer_.Wait(fps_);
    cv::Mat image;
    bool ok = false;
    Status failed;
    {
      FfmpegLineCapture lines;
      const Clock::time_point start = Clock::now();
      ok = capture_.read(image) && !image.empty();
      if (!ok && !(IsFinite() && spec_.loop && frames_this_pass_ > 0)) {
        failed = ReadFailure(lines.lines(), Elapsed(start));
      }
    }
    if (!ok && IsFinite() && spec_.loop && frames_this_pass_ > 0) {
      // Start again from the first frame. Reopening is the one rewind every backend supports.
      capture_.release();
      Status s = OpenCapture();
      if (!s.ok()) return Unavailable("cannot loop " + Describe() + ": " + s.message());
      frames_this_pass_ = 0;
      FfmpegLineCapture lines;
      ok = capture_.read(image) && !image.empty();
      if (!ok) failed = ReadFailure(lines.lines(), 0);
    }
    if (!ok) return failed;
    Frame frame;
    frame.image = Owned(std::move(image));
    frame.seq = seq_++;
    frame.capture_unix_s = UnixNow();
    frame.captured = Clock::now();
    if (spec_.kind != SourceKind::kImageSequence) {
      double ms = capture_.get(cv::CAP_PROP_POS_MSEC);
      if (std::isfinite(ms) && ms >= 0) frame.stream_time_s = ms / 1000;
    }
    ++frames_this_pass_;
    return frame;
  }

  void Close() override { capture_.release(); }

  std::string Describe() const override { return MaskCredentials(spec_.url); }

  StreamFailure failure() const override { return failure_; }

 private:
  static double Elapsed(Clock::time_point start) {
    return std::chrono::duration<double>(Clock::now() - start).count();
  }

  // "...: connection refused: nothing accepts ... (FFmpeg: Connection to tcp://... failed: ...)"
  static std::string Explain(StreamFailure failure, const std::string& cause,
                             const std::string& fallback) {
    std::string text = failure == StreamFailure::kOther ? fallback : StreamFailureAdvice(failure);
    if (!cause.empty()) text += " (FFmpeg: " + cause + ")";
    return text;
  }

  bool IsFinite() const {
    return spec_.kind == SourceKind::kFile || spec_.kind == SourceKind::kImageSequence;
  }

  Status OpenCapture() {
    namespace fs = std::filesystem;
    std::error_code ec;
    const std::string& where = spec_.location;
    switch (spec_.kind) {
      case SourceKind::kRtsp:
      case SourceKind::kHttp: {
        PrepareFfmpegEnvironment();
        std::vector<int> params = {
            cv::CAP_PROP_OPEN_TIMEOUT_MSEC, static_cast<int>(options_.open_timeout_s * 1000),
            cv::CAP_PROP_READ_TIMEOUT_MSEC, static_cast<int>(options_.read_timeout_s * 1000)};
        FfmpegLineCapture lines;
        const Clock::time_point start = Clock::now();
        if (!capture_.open(where, cv::CAP_FFMPEG, params)) {
          std::string cause;
          failure_ = ClassifyStreamFailure(lines.lines(), Elapsed(start), options_.open_timeout_s,
                                           StreamFailure::kOther, &cause);
          std::string advice =
              failure_ == StreamFailure::kTimeout && cause.empty()
                  ? "no answer within " + Seconds(options_.open_timeout_s) + " (timeout)"
                  : Explain(failure_, cause, "not a stream FFmpeg can read");
          return Unavailable("cannot open " + Describe() + ": " + advice);
        }
        return Status::Ok();
      }
      case SourceKind::kFile: {
        if (!fs::exists(where, ec)) {
          failure_ = StreamFailure::kNotFound;
          return NotFound("file '" + where + "' does not exist");
        }
        if (fs::is_directory(where, ec)) {
          return engine::InvalidArgument("file '" + where + "' is a directory, not a video");
        }
        PrepareFfmpegEnvironment();
        FfmpegLineCapture lines;
        if (!capture_.open(where, cv::CAP_FFMPEG)) {
          std::string cause;
          failure_ = ClassifyStreamFailure(lines.lines(), 0, 0, StreamFailure::kOther, &cause);
          return Unavailable(
              "cannot open file '" + where +
              "': " + Explain(failure_, cause, "not readable, or not a video FFmpeg can decode"));
        }
        return Status::Ok();
      }
      case SourceKind::kV4l2: {
        if (!fs::exists(where, ec)) {
          failure_ = StreamFailure::kNotFound;
          return NotFound(where + ": no such V4L2 device");
        }
        if (!capture_.open(where, cv::CAP_V4L2)) {
          return Unavailable(where +
                             ": cannot open the V4L2 device (busy, no permission, or not a "
                             "video capture device)");
        }
        // Asked, not guaranteed: a device picks its nearest mode; frames say what it chose.
        if (spec_.width > 0) capture_.set(cv::CAP_PROP_FRAME_WIDTH, spec_.width);
        if (spec_.height > 0) capture_.set(cv::CAP_PROP_FRAME_HEIGHT, spec_.height);
        if (spec_.fps > 0) capture_.set(cv::CAP_PROP_FPS, spec_.fps);
        return Status::Ok();
      }
      case SourceKind::kImageSequence: {
        fs::path dir = fs::path(where).parent_path();
        if (!dir.empty() && !fs::is_directory(dir, ec)) {
          failure_ = StreamFailure::kNotFound;
          return NotFound("image sequence '" + where + "': directory '" + dir.string() +
                          "' does not exist");
        }
        if (!capture_.open(where, cv::CAP_IMAGES)) {
          failure_ = StreamFailure::kNotFound;
          return NotFound("image sequence '" + where + "': no readable image matches it");
        }
        return Status::Ok();
      }
      case SourceKind::kSim:
        break;
    }
    return engine::Internal("OpenCvSource cannot open a " +
                            std::string(SourceKindName(spec_.kind)) + " source");
  }

  // A read that gave no frame, `elapsed_s` after it started, with FFmpeg's `lines` meanwhile.
  Status ReadFailure(const std::vector<std::string>& lines, double elapsed_s) {
    long n = seq_;
    std::string cause;
    switch (spec_.kind) {
      case SourceKind::kFile:
        if (frames_this_pass_ == 0) {
          failure_ = ClassifyStreamFailure(lines, 0, 0, StreamFailure::kCodec, &cause);
          return Unavailable("file '" + spec_.location + "': no frame could be decoded" +
                             (cause.empty() ? "" : " (FFmpeg: " + cause + ")"));
        }
        failure_ = StreamFailure::kClosed;
        return OutOfRange("end of file after " + std::to_string(n) + " frames");
      case SourceKind::kImageSequence:
        if (frames_this_pass_ == 0) {
          failure_ = StreamFailure::kCodec;
          return Unavailable("image sequence '" + spec_.location + "': no image could be read");
        }
        failure_ = StreamFailure::kClosed;
        return OutOfRange("end of image sequence after " + std::to_string(n) + " images");
      case SourceKind::kV4l2:
        failure_ = StreamFailure::kClosed;
        return Unavailable(spec_.location + ": the device stopped giving frames");
      default: {
        // OpenCV's read timeout interrupts FFmpeg without a word; a dropped connection makes the
        // read fail at once, also without one.
        failure_ = ClassifyStreamFailure(lines, elapsed_s, options_.read_timeout_s,
                                         StreamFailure::kClosed, &cause);
        std::string advice = failure_ == StreamFailure::kTimeout && cause.empty()
                                 ? "no data for " + Seconds(options_.read_timeout_s) + " (timeout)"
                                 : Explain(failure_, cause, "the stream failed");
        return Unavailable("lost " + Describe() + ": " + advice);
      }
    }
  }

  const SourceSpec spec_;
  const SourceOptions options_;
  cv::VideoCapture capture_;
  double fps_ = kDefaultFileFps;
  long seq_ = 0;
  long frames_this_pass_ = 0;
  Pacer pacer_;
  StreamFailure failure_ = StreamFailure::kOther;
};

// sim://: frame floor(unix_now x fps) of a shared LiveScene, rendered when its time comes.
class SimSource final : public FrameSource {
 public:
  explicit SimSource(SourceSpec spec) : spec_(std::move(spec)) {}

  Status Open() override {
    auto scene = SharedLiveScene(spec_);
    if (!scene.ok()) return scene.status();
    auto index = SimCameraIndex(**scene, spec_);
    // The scene is there, the camera is not: retrying cannot help.
    if (!index.ok()) {
      failure_ = StreamFailure::kNotFound;
      return InvalidArgument(Describe() + ": " + index.status().message());
    }
    scene_ = std::move(scene).value();
    camera_ = *index;
    last_frame_ = -1;
    seq_ = 0;
    return Status::Ok();
  }

  Result<Frame> Read() override {
    if (scene_ == nullptr) return engine::FailedPrecondition(Describe() + " is not open");
    double fps = scene_->fps();
    auto frame_number = static_cast<long>(std::floor(UnixNow() * fps));
    // The next frame, never one already given: wait for its time when it is ahead of the clock.
    if (frame_number <= last_frame_) frame_number = last_frame_ + 1;
    double due = static_cast<double>(frame_number) / fps;
    double wait = due - UnixNow();
    if (wait > 0) std::this_thread::sleep_for(std::chrono::duration<double>(wait));
    auto rendered = scene_->Render(camera_, frame_number);
    if (!rendered.ok())
      return Unavailable("cannot render " + Describe() + ": " + rendered.status().message());
    last_frame_ = frame_number;
    Frame frame;
    frame.image = std::move(rendered->image);
    frame.seq = seq_++;
    frame.capture_unix_s = due;
    frame.stream_time_s = static_cast<double>(frame_number % scene_->frame_count()) / fps;
    frame.captured = Clock::now();
    return frame;
  }

  void Close() override { scene_.reset(); }

  std::string Describe() const override { return spec_.url; }

  StreamFailure failure() const override { return failure_; }

 private:
  StreamFailure failure_ = StreamFailure::kOther;
  const SourceSpec spec_;
  std::shared_ptr<const engine::sim::LiveScene> scene_;
  int camera_ = 0;
  long last_frame_ = -1;
  long seq_ = 0;
};

struct SceneCacheEntry {
  Mutex mutex;  // held while the scene is built, so that it is built once
  std::weak_ptr<const engine::sim::LiveScene> scene GUARDED_BY(mutex);
};

Result<std::shared_ptr<const engine::sim::LiveScene>> BuildScene(const SourceSpec& spec) {
  auto read = SimScene(spec);
  if (!read.ok()) return read.status();
  const engine::sim::Scene& scene = *read;
  auto live = engine::sim::LiveScene::Create(scene);
  if (!live.ok()) {
    return Status(live.status().code(),
                  "scene '" + spec.location + "': " + live.status().message());
  }
  return std::make_shared<const engine::sim::LiveScene>(std::move(live).value());
}

}  // namespace

bool SourceOptions::IsValid(std::string* error) const {
  for (auto [name, value] :
       {std::pair{"open_timeout_s", open_timeout_s}, std::pair{"read_timeout_s", read_timeout_s}}) {
    if (!(value > 0 && value <= 600)) {
      if (error) *error = std::string(name) + " must be in (0, 600] seconds";
      return false;
    }
  }
  return true;
}

FrameSource::~FrameSource() = default;

void PrepareFfmpegEnvironment() {
  static std::once_flag once;
  std::call_once(once, [] {
    // overwrite = 0: an operator's own setting wins.
    setenv("OPENCV_FFMPEG_CAPTURE_OPTIONS", "rtsp_transport;tcp|analyzeduration;200000", 0);
  });
}

Result<std::unique_ptr<FrameSource>> MakeFrameSource(const SourceSpec& spec,
                                                     const SourceOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) return InvalidArgument("source options: " + error);
  InstallFfmpegLog();  // once per process: FFmpeg's lines explain failures (and reach the log)
  if (spec.kind == SourceKind::kSim) {
    return std::unique_ptr<FrameSource>(std::make_unique<SimSource>(spec));
  }
  return std::unique_ptr<FrameSource>(std::make_unique<OpenCvSource>(spec, options));
}

Result<engine::sim::Scene> SimScene(const SourceSpec& spec) {
  if (spec.kind != SourceKind::kSim) {
    return InvalidArgument("'" + MaskCredentials(spec.url) + "' is not a sim:// source");
  }
  if (spec.location == "demo") {
    return engine::sim::DefaultScene(spec.sim_cameras, spec.sim_targets, kDemoSeconds, kDemoFps,
                                     cv::Size(kDemoWidth, kDemoHeight), kDemoSeed);
  }
  auto read = api::ReadSceneFile(spec.location);
  if (!read.ok()) {
    return Status(read.status().code(),
                  "scene '" + spec.location + "': " + read.status().message());
  }
  return read;
}

Status CheckSimCamera(const engine::sim::Scene& scene, const SourceSpec& spec) {
  if (scene.cameras.empty()) return NotFound("scene '" + spec.location + "' has no camera");
  if (spec.sim_camera.empty()) return Status::Ok();
  std::string names;
  for (const auto& camera : scene.cameras) {
    if (camera.name == spec.sim_camera) return Status::Ok();
    names += (names.empty() ? "" : ", ") + camera.name;
  }
  return NotFound("no camera '" + spec.sim_camera + "' in the scene '" + spec.location +
                  "' (cameras: " + names + ")");
}

Result<std::shared_ptr<const engine::sim::LiveScene>> SharedLiveScene(const SourceSpec& spec) {
  if (spec.kind != SourceKind::kSim) {
    return InvalidArgument("'" + MaskCredentials(spec.url) + "' is not a sim:// source");
  }
  std::string key;
  if (spec.location == "demo") {
    key = "demo?cameras=" + std::to_string(spec.sim_cameras) +
          "&targets=" + std::to_string(spec.sim_targets);
  } else {
    std::error_code ec;
    std::filesystem::path canonical = std::filesystem::weakly_canonical(spec.location, ec);
    key = "file:" + (ec ? spec.location : canonical.string());
  }
  static Mutex cache_mutex;
  static std::map<std::string, std::shared_ptr<SceneCacheEntry>> cache GUARDED_BY(cache_mutex);
  std::shared_ptr<SceneCacheEntry> entry;
  {
    MutexLock lock(&cache_mutex);
    auto& slot = cache[key];
    if (slot == nullptr) slot = std::make_shared<SceneCacheEntry>();
    entry = slot;
  }
  MutexLock lock(&entry->mutex);
  if (auto scene = entry->scene.lock()) return scene;
  auto built = BuildScene(spec);
  if (built.ok()) entry->scene = *built;
  return built;
}

Result<int> SimCameraIndex(const engine::sim::LiveScene& scene, const SourceSpec& spec) {
  if (spec.sim_camera.empty()) {
    if (scene.camera_count() == 0) return NotFound("scene '" + spec.location + "' has no camera");
    return 0;
  }
  return scene.CameraIndex(spec.sim_camera);
}

}  // namespace campos::server::ingest
