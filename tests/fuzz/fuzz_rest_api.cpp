// libFuzzer target: the REST API's request parsing and validation through the real handler
// (api::Api::Handle) with the unit tests' in-memory repositories and live view.
//
// Input layout:
//   byte 0   the request, kRequests[byte % size]: method and path template
//   byte 1   its variations: bits 0-1 the camera id in the path ("1", "2", "999", "x1"), bits 2-3
//            the Content-Type (application/json, merge-patch+json with a charset, none,
//            text/plain), bit 4 the API has tokens (the operator's and the viewer's), bits 5-6
//            the request's: none, the operator's, a wrong one, the viewer's; for kAny bits 0-1
//            and 7 choose the method
//   rest     the body; for the query requests the query string; for the activate request the
//            version segment (without '/', '?' and '#'); for kAny the first line is the target,
//            then header lines ("Name: value", up to an empty line or one without ':'), then
//            the body
//
// Every input gets fresh repositories, so runs do not depend on each other and memory stays
// bounded: camera 1 "lobby" (running, 1280x720 frames, calibration version 1 active), camera 2
// "yard" (running, no frame yet, no calibration), track 1 with three points.
//
// Invariants (a broken one prints the request and the answer, then traps):
//   - the status is one the OpenAPI document lists for the operation (for kAny, whose path may
//     miss every route: any status the document lists, or 404 or 405), and never 5xx;
//   - an error (4xx) is application/problem+json: an object with "type", "title", "detail"
//     (strings) and "status" (the HTTP status);
//   - a JSON answer (2xx) is valid JSON;
//   - roles: with tokens, no token or a wrong one is 401 on every operation but /healthz and
//     /readyz (and on every path that names none), the viewer's is 403 exactly on the operations
//     whose x-role is "operator", and the operator's is never 401 nor 403;
//   - every mutating request (POST, PUT, PATCH, DELETE) is one entry of the audit log, with the
//     answer's status and the caller's role, and no token in it;
//   - what a successful mutation wrote reads back: the created or patched camera is what GET
//     returns; an uploaded, solved-and-applied or activated calibration is the active one; a
//     calibration campos answers with can be uploaded again (its JSON writer and reader agree).
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "api/api.hpp"
#include "api/calibration_repository.hpp"
#include "engine/calib/camera_model.hpp"
#include "tests/support/fake_live_view.hpp"
#include "tests/support/memory_audit_log.hpp"
#include "tests/support/memory_calibration_repository.hpp"
#include "tests/support/memory_camera_repository.hpp"
#include "tests/support/memory_track_repository.hpp"

namespace {

using campos::api::Request;
using campos::api::Response;
using nlohmann::json;

enum class Target { kCollection, kCamera, kCalibration, kSolve, kActivate, kTracks, kTrack, kAny };

struct RequestKind {
  const char* method;
  const char* path_template;  // as in the OpenAPI document; "" for kAny
  Target target;
};

constexpr RequestKind kRequests[] = {
    {"POST", "/api/v1/cameras", Target::kCollection},
    {"PATCH", "/api/v1/cameras/{id}", Target::kCamera},
    {"PUT", "/api/v1/cameras/{id}/calibration", Target::kCalibration},
    {"POST", "/api/v1/cameras/{id}/calibration/solve", Target::kSolve},
    {"POST", "/api/v1/cameras/{id}/calibration/{version}/activate", Target::kActivate},
    {"GET", "/api/v1/tracks", Target::kTracks},
    {"GET", "/api/v1/tracks/{id}", Target::kTrack},
    {"", "", Target::kAny},
};
constexpr std::size_t kRequestKinds = sizeof(kRequests) / sizeof(kRequests[0]);

constexpr const char* kCameraIds[] = {"1", "2", "999", "x1"};
constexpr const char* kContentTypes[] = {
    "application/json", "application/merge-patch+json; charset=utf-8", "", "text/plain"};
constexpr const char* kAnyMethods[] = {"GET", "POST", "PUT", "PATCH", "DELETE", "HEAD", "OPTIONS"};
constexpr const char* kToken = "s3cret";
constexpr const char* kViewerToken = "v1ewer";

// The statuses the OpenAPI document lists, by "METHOD template"; and all of them, for kAny.
struct Documented {
  std::map<std::string, std::set<int>> by_operation;
  std::map<std::string, std::string> role;  // x-role, by "METHOD template"
  std::set<int> any;
};

const Documented& DocumentedStatuses() {
  static const Documented documented = [] {
    Documented d;
    const nlohmann::ordered_json& doc = campos::api::OpenApiDocument();
    for (const auto& [path, operations] : doc["paths"].items()) {
      for (const auto& [method, operation] : operations.items()) {
        if (!operation.is_object() || !operation.contains("responses")) continue;
        std::string upper = method;
        for (char& c : upper) c = static_cast<char>(c - 'a' + 'A');
        d.role[upper + " " + path] = operation.value("x-role", "");
        for (const auto& [status, response] : operation["responses"].items()) {
          d.by_operation[upper + " " + path].insert(std::stoi(status));
          d.any.insert(std::stoi(status));
        }
      }
    }
    d.any.insert(404);
    d.any.insert(405);
    return d;
  }();
  return documented;
}

[[noreturn]] void Fail(const std::string& what, const Request& request, const Response& response) {
  std::fprintf(stderr,
               "fuzz_rest_api: %s\n  request: %s %s (Content-Type '%s')\n  body (%zu bytes): "
               "%.2000s\n  answer: %d '%s'\n  body: %.2000s\n",
               what.c_str(), request.method.c_str(), request.target.c_str(),
               std::string(request.Header("Content-Type")).c_str(), request.body.size(),
               request.body.c_str(), response.status, response.content_type.c_str(),
               response.body.c_str());
  __builtin_trap();
}

bool IsJsonMediaType(std::string_view type) {
  return type.starts_with("application/json") || type.starts_with("application/geo+json");
}

// The checks every answer must pass; `allowed` are the documented statuses.
void CheckAnswer(const Request& request, const Response& r, const std::set<int>& allowed) {
  if (r.status >= 500) Fail("a 5xx answer", request, r);
  if (!allowed.count(r.status)) Fail("a status the OpenAPI document does not list", request, r);
  if (r.status >= 400) {
    if (r.content_type != "application/problem+json") {
      Fail("an error that is not application/problem+json", request, r);
    }
    json problem = json::parse(r.body, nullptr, false);
    if (problem.is_discarded() || !problem.is_object()) {
      Fail("a problem body that is not a JSON object", request, r);
    }
    auto status = problem.find("status");
    if (status == problem.end() || !status->is_number_integer() || *status != r.status) {
      Fail("a problem whose \"status\" is not the answer's", request, r);
    }
    for (const char* key : {"type", "title", "detail"}) {
      auto it = problem.find(key);
      if (it == problem.end() || !it->is_string()) {
        Fail(std::string("a problem without a string \"") + key + "\"", request, r);
      }
    }
  } else if (IsJsonMediaType(r.content_type)) {
    if (!json::accept(r.body)) Fail("a JSON answer that is not valid JSON", request, r);
  }
}

// The roles' invariants, for the operations of kRequests (kAny's path may name none). `caller`:
// 0 none, 1 the operator's token, 2 a wrong one, 3 the viewer's.
void CheckRole(const Request& request, const Response& r, const RequestKind& kind, bool with_tokens,
               int caller) {
  if (kind.target == Target::kAny) return;
  const std::string role =
      DocumentedStatuses().role.at(std::string(kind.method) + " " + kind.path_template);
  if (!with_tokens || role == "open") {
    if (r.status == 401 || r.status == 403) Fail("refused on a server without tokens", request, r);
    return;
  }
  if ((caller == 0 || caller == 2) && r.status != 401) {
    Fail("no token or a wrong one, and not 401", request, r);
  }
  if (caller == 1 && (r.status == 401 || r.status == 403)) {
    Fail("the operator's token refused", request, r);
  }
  // A path that matches no route (an empty segment) is 404 for a viewer, whatever its template.
  const bool routed = r.body.find("no resource at") == std::string::npos;
  if (caller == 3 && routed && (r.status == 403) != (role == "operator")) {
    Fail(role == "operator" ? "the viewer's token not refused on an operator's operation"
                            : "the viewer's token refused on a read",
         request, r);
  }
}

// A mutating request is one entry of the audit log; a read none. No token is kept (unless the
// input wrote it into the path or the body itself, outside a ?token= and a field named like a
// secret, where the log keeps what was sent).
void CheckAudited(const campos::testing::MemoryAuditLog& audit, const Request& request,
                  const Response& r) {
  const std::string& m = request.method;
  const bool mutating = m == "POST" || m == "PUT" || m == "PATCH" || m == "DELETE";
  const std::vector<campos::api::AuditEntry> entries = audit.entries();
  if (entries.size() != (mutating ? 1u : 0u)) Fail("not one audit entry per mutation", request, r);
  if (!mutating) return;
  const campos::api::AuditEntry& e = entries.front();
  if (e.status != r.status || e.method != m) Fail("an audit entry unlike its request", request, r);
  for (const char* token : {kToken, kViewerToken}) {
    if (request.target.find(token) != std::string::npos ||
        request.body.find(token) != std::string::npos) {
      continue;
    }
    for (const std::string* text : {&e.target, &e.summary, &e.detail}) {
      if (text->find(token) != std::string::npos) {
        Fail("a token in the audit log: " + *text, request, r);
      }
    }
  }
}

campos::engine::calib::Calibration LobbyCalibration() {
  campos::engine::calib::Calibration c;
  c.camera.image_size = {1280, 720};
  c.camera.intrinsics = {1000, 1000, 639.5, 359.5, 0};
  const Eigen::Vector3d centre(-12, -9, 7);
  c.camera.rotation = campos::engine::calib::LookAtRotation(centre, {3, 6, 0});
  c.camera.translation = -c.camera.rotation * centre;
  c.source = "fuzz";
  return c;
}

// The services of one run, fresh for every input.
struct Site {
  campos::testing::MemoryCameraRepository cameras;
  campos::testing::MemoryCalibrationRepository calibrations{&cameras};
  campos::testing::MemoryTrackRepository tracks;
  campos::testing::FakeLiveView live;
  campos::testing::MemoryAuditLog audit;
  std::unique_ptr<campos::api::Api> api;

  explicit Site(bool with_tokens) {
    if (!cameras.Create({"lobby", "sim://demo", true, "", {}}).ok() ||
        !cameras.Create({"yard", "rtsp://10.0.0.7/stream1", true, "", {}}).ok() ||
        !calibrations.Add(1, LobbyCalibration(), "upload", "", true).ok()) {
      std::fprintf(stderr, "fuzz_rest_api: the fixed site cannot be set up\n");
      __builtin_trap();
    }
    campos::api::CameraStatus lobby;
    lobby.id = 1;
    lobby.state = campos::api::CameraState::kStreaming;
    lobby.width = 1280;
    lobby.height = 720;
    live.SetStatus(lobby);
    live.SetSnapshot(1, "\xff\xd8\xff\xd9");
    campos::api::CameraStatus yard;
    yard.id = 2;
    live.SetStatus(yard);
    live.SetSnapshot(2, "\xff\xd8\xff\xd9");
    live.SetMetrics("campos_up 1\n");
    tracks.Add(1, {{1'700'000'000'000, 1, 2, 0.01, 0, 0.01, 1.7, {1}},
                   {1'700'000'000'100, 1.5, 2, 0.01, 0, 0.01, std::nullopt, {1, 2}},
                   {1'700'000'000'200, 2, 2.5, 0.01, 0, 0.01, 1.8, {2}}});
    campos::api::ApiServices services;
    services.cameras = &cameras;
    services.calibrations = &calibrations;
    services.tracks = &tracks;
    services.live = &live;
    services.readiness = [] { return campos::engine::Status::Ok(); };
    campos::api::ApiOptions options = campos::api::ApiOptions::WithTokens(
        with_tokens ? campos::api::Tokens{kToken, kViewerToken} : campos::api::Tokens{});
    options.audit = &audit;
    api = std::make_unique<campos::api::Api>(services, std::move(options));
  }

  // A follow-up request made by the harness (authorised, JSON), checked like the first.
  Response Call(const std::string& method, const std::string& target, const std::string& body,
                const std::set<int>& allowed) {
    Request r;
    r.method = method;
    r.target = target;
    r.body = body;
    r.headers.emplace_back("Content-Type", "application/json");
    r.headers.emplace_back("Authorization", std::string("Bearer ") + kToken);
    Response answer = api->Handle(r);
    CheckAnswer(r, answer, allowed);
    return answer;
  }
};

json ParseOrFail(const Request& request, const Response& r) {
  json j = json::parse(r.body, nullptr, false);
  if (!j.is_object()) Fail("a 2xx answer that is not a JSON object", request, r);
  return j;
}

std::string_view HeaderOf(const Response& r, std::string_view name) {
  for (const auto& [key, value] : r.headers) {
    if (campos::api::EqualsIgnoreCase(key, name)) return value;
  }
  return {};
}

// After a successful mutation: what it wrote reads back.
void CheckReadBack(Site* site, const RequestKind& kind, const std::string& camera,
                   const Request& request, const Response& r) {
  const std::set<int> ok = {200};
  const std::set<int> created = {201};
  const std::string base = "/api/v1/cameras/" + camera;
  switch (kind.target) {
    case Target::kCollection: {
      std::string location(HeaderOf(r, "Location"));
      if (r.status != 201 || location.empty()) {
        Fail("a create without 201 and Location", request, r);
      }
      Response got = site->Call("GET", location, "", ok);
      if (got.body != r.body) Fail("GET of the created camera differs: " + got.body, request, r);
      break;
    }
    case Target::kCamera: {
      Response got = site->Call("GET", base, "", ok);
      if (got.body != r.body) Fail("GET of the patched camera differs: " + got.body, request, r);
      break;
    }
    case Target::kCalibration:
    case Target::kSolve:
    case Target::kActivate: {
      json answer = ParseOrFail(request, r);
      if (answer.contains("version")) {
        json active = ParseOrFail(request, site->Call("GET", base + "/calibration", "", ok));
        if (active["version"] != answer["version"] || active["active"] != true) {
          Fail("the calibration written is not the active one: " + active.dump(), request, r);
        }
        site->Call("GET", base + "/calibration/history", "", ok);
      }
      // campos reads the calibration JSON it writes.
      site->Call("PUT", base + "/calibration", answer["calibration"].dump(), created);
      break;
    }
    case Target::kTracks:
    case Target::kTrack:
    case Target::kAny:
      break;
  }
}

// kAny's header lines: "Name: value" lines up to an empty line or one without ':'. Upgrade is
// left out: a WebSocket upgrade is the transport's, which never passes one to the API (the
// stream's route answers one with 503 only to say so).
void ReadHeaders(std::string_view* text, Request* request) {
  while (!text->empty()) {
    const std::size_t end = text->find('\n');
    const std::string_view line = text->substr(0, end);
    const std::size_t colon = line.find(':');
    if (colon == std::string_view::npos) {
      if (line.empty()) text->remove_prefix(std::min(text->size(), std::size_t{1}));
      return;
    }
    std::string_view value = line.substr(colon + 1);
    if (value.starts_with(' ')) value.remove_prefix(1);
    if (!campos::api::EqualsIgnoreCase(line.substr(0, colon), "Upgrade")) {
      request->headers.emplace_back(std::string(line.substr(0, colon)), std::string(value));
    }
    text->remove_prefix(end == std::string_view::npos ? text->size() : end + 1);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 2) return 0;
  const RequestKind& kind = kRequests[data[0] % kRequestKinds];
  const std::uint8_t flags = data[1];
  std::string rest(reinterpret_cast<const char*>(data) + 2, size - 2);

  const std::string camera = kCameraIds[flags & 3];
  const bool with_token = (flags & 0x10) != 0;
  Site site(with_token);

  Request request;
  request.method = kind.method;
  std::set<int> allowed;
  const Documented& documented = DocumentedStatuses();
  if (kind.target != Target::kAny) {
    allowed = documented.by_operation.at(std::string(kind.method) + " " + kind.path_template);
  }
  const std::string cameras = "/api/v1/cameras";
  switch (kind.target) {
    case Target::kCollection:
      request.target = cameras;
      request.body = std::move(rest);
      break;
    case Target::kCamera:
      request.target = cameras + "/" + camera;
      request.body = std::move(rest);
      break;
    case Target::kCalibration:
      request.target = cameras + "/" + camera + "/calibration";
      request.body = std::move(rest);
      break;
    case Target::kSolve:
      request.target = cameras + "/" + camera + "/calibration/solve";
      request.body = std::move(rest);
      break;
    case Target::kActivate: {
      // The version segment only: a '/', '?' or '#' would make it another route's request
      // (kAny fuzzes whole targets).
      std::string version;
      for (char c : rest) {
        if (c != '/' && c != '?' && c != '#') version += c;
      }
      request.target = cameras + "/" + camera + "/calibration/" + version + "/activate";
      break;
    }
    case Target::kTracks:
      request.target = "/api/v1/tracks?" + rest;
      break;
    case Target::kTrack:
      request.target = "/api/v1/tracks/" + std::string(camera == "2" ? "2" : "1") + "?" + rest;
      break;
    case Target::kAny: {
      // The camera bits and bit 7 choose the method (the path is the input's).
      const unsigned method = (flags & 3u) | ((flags >> 5) & 4u);
      request.method = kAnyMethods[method % (sizeof(kAnyMethods) / sizeof(kAnyMethods[0]))];
      std::size_t newline = rest.find('\n');
      request.target = rest.substr(0, newline);
      std::string_view more =
          newline == std::string::npos ? "" : std::string_view(rest).substr(newline + 1);
      ReadHeaders(&more, &request);
      request.body = std::string(more);
      allowed = documented.any;
      break;
    }
  }
  const std::string content_type = kContentTypes[(flags >> 2) & 3];
  if (!content_type.empty()) request.headers.emplace_back("Content-Type", content_type);
  enum class Caller { kNone, kOperator, kWrong, kViewer };
  const auto caller = static_cast<Caller>((flags >> 5) & 3);
  if (caller == Caller::kOperator) {
    request.headers.emplace_back("Authorization", std::string("Bearer ") + kToken);
  } else if (caller == Caller::kWrong) {
    request.headers.emplace_back("Authorization", "Bearer wrong");
  } else if (caller == Caller::kViewer) {
    request.headers.emplace_back("Authorization", std::string("Bearer ") + kViewerToken);
  }

  Response response = site.api->Handle(request);
  CheckAnswer(request, response, allowed);
  CheckRole(request, response, kind, with_token, static_cast<int>(caller));
  CheckAudited(site.audit, request, response);
  if (response.status >= 200 && response.status < 300 && kind.target != Target::kAny) {
    CheckReadBack(&site, kind, camera, request, response);
  }
  return 0;
}
