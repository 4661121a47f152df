// The running cameras: GET /api/v1/cameras/{id}/status, GET /api/v1/cameras/{id}/snapshot.jpg
// and GET /metrics (Prometheus).
#include <charconv>
#include <cmath>

#include <nlohmann/json.hpp>

#include "api/api.hpp"
#include "api/camera.hpp"
#include "api/camera_repository.hpp"
#include "api/live_view.hpp"
#include "api/problem.hpp"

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

namespace {

std::optional<std::int64_t> ParseCameraId(std::string_view text) {
  std::int64_t id = 0;
  auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), id);
  if (ec != std::errc() || end != text.data() + text.size() || id <= 0) return std::nullopt;
  return id;
}

// The value of `name` in the target's query string ("" when absent; no percent-decoding: the
// values read here are plain words).
std::optional<std::string> QueryValue(std::string_view target, std::string_view name) {
  std::size_t q = target.find('?');
  if (q == std::string_view::npos) return std::nullopt;
  std::string_view query = target.substr(q + 1);
  while (!query.empty()) {
    std::size_t amp = query.find('&');
    std::string_view pair = query.substr(0, amp);
    std::size_t eq = pair.find('=');
    if (pair.substr(0, eq) == name) {
      return std::string(eq == std::string_view::npos ? "" : pair.substr(eq + 1));
    }
    if (amp == std::string_view::npos) break;
    query.remove_prefix(amp + 1);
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
  j["frames_dropped"] = s.frames_dropped;
  j["reconnects"] = s.reconnects;
  j["processing_ms"] = std::round(s.processing_ms * 1000) / 1000;
  j["latency_ms"] = std::round(s.latency_ms * 1000) / 1000;
  j["last_frame"] =
      s.last_frame_ms > 0 ? nlohmann::ordered_json(FormatTimestamp(s.last_frame_ms)) : nullptr;
  j["tracks"] = s.tracks;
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
    std::optional<std::int64_t> parsed = ParseCameraId(params.Get("id"));
    if (!parsed || !cameras->Get(*parsed).ok()) {
      return Problem(ProblemKind::kNotFound,
                     "no camera with id " + std::string(params.Get("id").substr(0, 32)));
    }
    *id = *parsed;
    return std::nullopt;
  };

  router->Add("GET", item + "/status", [live, lookup](const Request&, const PathParams& params) {
    std::int64_t id = 0;
    if (auto error = lookup(params, &id)) return *error;
    auto status = live->Status(id);
    if (!status.ok()) {
      return Problem(ProblemKind::kUnavailable,
                     "camera " + std::to_string(id) + " is not running yet; try again");
    }
    return JsonResponse(200, StatusToJson(*status));
  });

  router->Add("GET", item + "/snapshot.jpg",
              [live, lookup](const Request& request, const PathParams& params) {
                std::int64_t id = 0;
                if (auto error = lookup(params, &id)) return *error;
                bool overlay = false;
                if (auto v = QueryValue(request.target, "overlay")) {
                  if (*v == "true" || *v == "1" || v->empty()) {
                    overlay = true;
                  } else if (*v != "false" && *v != "0") {
                    return Problem(ProblemKind::kBadRequest,
                                   "overlay must be true or false, not '" + v->substr(0, 32) + "'");
                  }
                }
                auto jpeg = live->SnapshotJpeg(id, overlay);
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

  router->Add("GET", "/metrics", [live](const Request&, const PathParams&) {
    Response r;
    r.content_type = "text/plain; version=0.0.4; charset=utf-8";
    r.body = live->PrometheusMetrics();
    return r;
  });
}

}  // namespace campos::api
