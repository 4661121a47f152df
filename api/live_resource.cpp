// The running cameras: GET /api/v1/cameras/{id}/status, GET /api/v1/cameras/{id}/snapshot.jpg,
// GET /api/v1/cameras/{id}/live.mjpeg and GET /metrics (Prometheus). A status's errors are
// scrubbed of the camera's password (api/source_url.hpp).
#include <cmath>
#include <cstdlib>
#include <functional>

#include <nlohmann/json.hpp>

#include "api/api.hpp"
#include "api/camera.hpp"
#include "api/camera_repository.hpp"
#include "api/live_view.hpp"
#include "api/problem.hpp"
#include "api/source_url.hpp"

namespace campos::api {

const char* CameraStateName(CameraState state) {
  switch (state) {
    case CameraState::kConnecting:
      return "connecting";
    case CameraState::kStreaming:
      return "streaming";
    case CameraState::kStalled:
      return "stalled";
    case CameraState::kReconnecting:
      return "reconnecting";
    case CameraState::kFailed:
      return "failed";
    case CameraState::kDisabled:
      return "disabled";
  }
  return "unknown";
}

engine::Result<LiveFrame> LiveView::LiveJpeg(std::int64_t camera_id, bool overlay) const {
  engine::Result<std::string> jpeg = SnapshotJpeg(camera_id, overlay);
  if (!jpeg.ok()) return jpeg.status();
  const std::uint64_t serial = std::hash<std::string>{}(*jpeg) | 1;  // never 0: "none"
  return LiveFrame{serial, std::make_shared<const std::string>(std::move(*jpeg))};
}

namespace {

// The value of the query's first `name` parameter, percent-decoded ("" for a bare "name");
// nothing when absent. A value with a malformed escape is kept as sent, and then refused as any
// other value the parameter does not take.
std::optional<std::string> QueryValue(std::string_view target, std::string_view name) {
  for (const QueryParam& param : SplitQuery(QueryOf(target))) {
    if (param.name == name) return PercentDecode(param.value).value_or(std::string(param.value));
  }
  return std::nullopt;
}

// overlay=true|false|1|0 (bare "overlay" is true); `fallback` when absent.
std::optional<bool> ParseOverlay(std::string_view target, bool fallback, Response* error) {
  auto v = QueryValue(target, "overlay");
  if (!v) return fallback;
  if (*v == "true" || *v == "1" || v->empty()) return true;
  if (*v == "false" || *v == "0") return false;
  *error =
      Problem(ProblemKind::kBadRequest,
              "query parameter 'overlay': must be true or false, not '" + v->substr(0, 32) + "'",
              {{"overlay", "must be true or false"}});
  return std::nullopt;
}

// The live MJPEG: each part one JPEG of the camera's latest processed frame, sent when the
// frame is new at the transport's tick. Parts end with the next boundary line, so that a
// browser shows each frame as soon as it has it (it shows a part once the next boundary comes).
class MjpegStream final : public PartStream {
 public:
  MjpegStream(const LiveView* live, CameraRepository* cameras, std::int64_t camera_id, bool overlay,
              double fps)
      : live_(live), cameras_(cameras), camera_id_(camera_id), overlay_(overlay), fps_(fps) {}

  double parts_per_second() const override { return fps_; }

  Poll Next(Part* part) override {
    engine::Result<LiveFrame> frame = live_->LiveJpeg(camera_id_, overlay_);
    if (!frame.ok()) {
      // Not running: deleted (the body ends), or restarting after a change (a moment without
      // it). No frame for now (stalled, reconnecting): wait, the picture stays as it was.
      if (frame.status().code() == engine::StatusCode::kNotFound &&
          !cameras_->Get(camera_id_).ok()) {
        return Poll::kEnd;
      }
      return Poll::kNothingNew;
    }
    if (frame->serial == last_serial_ || !frame->jpeg) return Poll::kNothingNew;
    last_serial_ = frame->serial;
    part->head =
        "Content-Type: image/jpeg\r\nContent-Length: " + std::to_string(frame->jpeg->size()) +
        "\r\n\r\n";
    part->body = std::move(frame->jpeg);
    part->tail = "\r\n--" + std::string(kMjpegBoundary) + "\r\n";
    return Poll::kPart;
  }

 private:
  const LiveView* live_;
  CameraRepository* cameras_;
  std::int64_t camera_id_;
  bool overlay_;
  double fps_;
  std::uint64_t last_serial_ = 0;
};

// Only these parameters: a typo ("fsp=2") is told, not ignored.
std::optional<Response> CheckLiveQuery(std::string_view target) {
  for (const QueryParam& param : SplitQuery(QueryOf(target))) {
    const std::string_view name = param.name;
    if (name.empty() || name == "fps" || name == "overlay" || name == "token") continue;
    std::string shown(name.substr(0, 32));
    return Problem(
        ProblemKind::kBadRequest,
        "query parameter '" + shown + "' is not known; live.mjpeg takes fps, overlay and token",
        {{shown, "unknown parameter"}});
  }
  return std::nullopt;
}

nlohmann::ordered_json StatusToJson(const CameraStatus& s) {
  nlohmann::ordered_json j;
  j["id"] = s.id;
  j["state"] = CameraStateName(s.state);
  j["since"] = s.since_ms > 0 ? nlohmann::ordered_json(FormatTimestamp(s.since_ms)) : nullptr;
  j["last_error"] = s.last_error;
  j["failure"] =
      s.failure.empty() ? nlohmann::ordered_json(nullptr) : nlohmann::ordered_json(s.failure);
  nlohmann::ordered_json failures = nlohmann::ordered_json::object();
  for (const auto& [reason, count] : s.failures) failures[reason] = count;
  j["failures"] = std::move(failures);
  j["positioning"] = s.positioning;
  j["positioning_error"] = s.positioning_error;
  if (s.width > 0) {
    j["frame_size"] = {{"width", s.width}, {"height", s.height}};
  } else {
    j["frame_size"] = nullptr;
  }
  j["fps_in"] = std::round(s.fps_in * 100) / 100;
  j["fps_out"] = std::round(s.fps_out * 100) / 100;
  j["frames_in"] = s.frames_in;
  j["frames_processed"] = s.frames_processed;
  j["frames_analysed"] = s.frames_analysed;
  j["frames_dropped"] = s.frames_dropped;
  j["reconnects"] = s.reconnects;
  j["processing_ms"] = std::round(s.processing_ms * 1000) / 1000;
  j["latency_ms"] = std::round(s.latency_ms * 1000) / 1000;
  j["last_frame"] =
      s.last_frame_ms > 0 ? nlohmann::ordered_json(FormatTimestamp(s.last_frame_ms)) : nullptr;
  j["tracks"] = s.tracks;
  j["detector"] = s.detector;
  j["detector_note"] = s.detector_note;
  return j;
}

}  // namespace

void AddLiveRoutes(Router* router, const ApiServices& services) {
  LiveView* live = services.live;
  CameraRepository* cameras = services.cameras;
  if (live == nullptr || cameras == nullptr) return;
  const std::string item = std::string(kApiPrefix) + "/cameras/{id}";

  // A camera the repository has but the service does not run (yet) is 503, not 404.
  auto lookup = [cameras](const PathParams& params, std::int64_t* id) -> std::optional<Response> {
    std::optional<std::int64_t> parsed = ParseId(params.Get("id"));
    if (!parsed || !cameras->Get(*parsed).ok()) {
      return Problem(ProblemKind::kNotFound,
                     "no camera with id " + std::string(params.Get("id").substr(0, 32)));
    }
    *id = *parsed;
    return std::nullopt;
  };

  router->Add("GET", item + "/status",
              [live, cameras, lookup](const Request&, const PathParams& params) {
                std::int64_t id = 0;
                if (auto error = lookup(params, &id)) return *error;
                auto status = live->Status(id);
                // The live service scrubs its errors already; the API, which has the url, makes
                // sure: an error in words is free text that may echo it.
                if (engine::Result<Camera> camera = cameras->Get(id); status.ok() && camera.ok()) {
                  status->last_error = ScrubSecrets(status->last_error, camera->url);
                  status->positioning_error = ScrubSecrets(status->positioning_error, camera->url);
                  status->detector_note = ScrubSecrets(status->detector_note, camera->url);
                }
                if (!status.ok()) {
                  // Stored but not started yet (just added: the live service starts it within
                  // moments). A dashboard polls this right after adding a camera: that is normal
                  // use, not an error.
                  CameraStatus starting;
                  starting.id = id;
                  starting.state = CameraState::kConnecting;
                  starting.positioning_error = "the camera is starting";
                  // What it will try to run; whether the model loads is known once it runs.
                  if (engine::Result<Camera> camera = cameras->Get(id); camera.ok()) {
                    starting.detector = camera->options.detector;
                  }
                  return JsonResponse(200, StatusToJson(starting));
                }
                return JsonResponse(200, StatusToJson(*status));
              });

  // A picture of the site: it needs the token, as the writes do.
  router->Add("GET", item + "/snapshot.jpg", Access::kViewer,
              [live, lookup](const Request& request, const PathParams& params) {
                std::int64_t id = 0;
                if (auto error = lookup(params, &id)) return *error;
                Response error;
                std::optional<bool> overlay = ParseOverlay(request.target, false, &error);
                if (!overlay) return error;
                auto jpeg = live->SnapshotJpeg(id, *overlay);
                if (!jpeg.ok()) {
                  if (jpeg.status().code() == engine::StatusCode::kNotFound) {
                    return Problem(ProblemKind::kUnavailable,
                                   "camera " + std::to_string(id) + " is not running yet");
                  }
                  return ProblemFromStatus(jpeg.status());
                }
                Response r;
                r.content_type = "image/jpeg";
                r.body = std::move(*jpeg);
                r.headers.emplace_back("Cache-Control", "no-store");
                return r;
              });

  // The same picture, live. The token (when one is set) is checked by Api::Handle, from the
  // header or ?token= (an <img> cannot send a header); the transport caps each client's
  // bandwidth and the number of clients.
  router->Add("GET", item + "/live.mjpeg", Access::kViewerOrQuery,
              [live, cameras, lookup](const Request& request, const PathParams& params) {
                std::int64_t id = 0;
                if (auto error = lookup(params, &id)) return *error;
                if (auto error = CheckLiveQuery(request.target)) return *error;
                Response error;
                std::optional<bool> overlay = ParseOverlay(request.target, false, &error);
                if (!overlay) return error;
                double fps = kMjpegDefaultFps;
                if (auto v = QueryValue(request.target, "fps")) {
                  char* end = nullptr;
                  std::string text = v->substr(0, 32);
                  fps = std::strtod(text.c_str(), &end);
                  if (text.empty() || end != text.c_str() + text.size() ||
                      !(fps >= kMjpegMinFps && fps <= kMjpegMaxFps)) {
                    return Problem(ProblemKind::kBadRequest,
                                   "query parameter 'fps': must be a number of frames per second "
                                   "from 0.1 to 10, not '" +
                                       text + "'",
                                   {{"fps", "must be from 0.1 to 10"}});
                  }
                }
                // A camera the service does not run is 503 as for the snapshot; one without a
                // frame yet is streamed: its first part comes with its first frame.
                auto status = live->Status(id);
                if (!status.ok()) {
                  Response r = Problem(ProblemKind::kUnavailable,
                                       "camera " + std::to_string(id) + " is not running yet");
                  r.headers.emplace_back("Retry-After", "2");
                  return r;
                }
                Response r;
                r.content_type =
                    "multipart/x-mixed-replace; boundary=" + std::string(kMjpegBoundary);
                r.body = "--" + std::string(kMjpegBoundary) + "\r\n";
                r.headers.emplace_back("Cache-Control", "no-store");
                r.stream = std::make_shared<MjpegStream>(live, cameras, id, *overlay, fps);
                return r;
              });

  router->Add("GET", "/metrics", [live](const Request&, const PathParams&) {
    Response r;
    r.content_type = "text/plain; version=0.0.4; charset=utf-8";
    r.body = live->PrometheusMetrics();
    return r;
  });
}

}  // namespace campos::api
