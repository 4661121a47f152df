#include "api/api.hpp"

#include <chrono>

#include <nlohmann/json.hpp>

#include "api/problem.hpp"

namespace campos::api {
namespace {

bool IsMutating(std::string_view method) {
  return method == "POST" || method == "PUT" || method == "PATCH" || method == "DELETE";
}

bool HasBody(std::string_view method) {
  return method == "POST" || method == "PUT" || method == "PATCH";
}

// "application/json; charset=utf-8" -> true. PATCH also takes JSON merge patch (RFC 7396).
bool IsJsonMediaType(std::string_view content_type) {
  std::string_view type = content_type.substr(0, content_type.find(';'));
  while (!type.empty() && type.back() == ' ') type.remove_suffix(1);
  while (!type.empty() && type.front() == ' ') type.remove_prefix(1);
  return EqualsIgnoreCase(type, "application/json") ||
         EqualsIgnoreCase(type, "application/merge-patch+json");
}

// Deepest nesting of arrays and objects, outside strings. Stops counting past `limit`.
int NestingDepth(std::string_view text, int limit) {
  int depth = 0;
  int deepest = 0;
  bool in_string = false;
  for (std::size_t i = 0; i < text.size(); ++i) {
    char c = text[i];
    if (in_string) {
      if (c == '\\') {
        ++i;
      } else if (c == '"') {
        in_string = false;
      }
    } else if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      deepest = std::max(deepest, ++depth);
      if (deepest > limit) return deepest;
    } else if (c == ']' || c == '}') {
      --depth;
    }
  }
  return deepest;
}

}  // namespace

ApiOptions ApiOptions::WithTokens(Tokens tokens) {
  ApiOptions options;
  options.tokens = std::make_shared<const TokenStore>(std::move(tokens));
  return options;
}

Api::Api(CameraRepository* cameras, ReadinessCheck readiness, ApiOptions options)
    : Api(
          [&] {
            ApiServices services;
            services.cameras = cameras;
            services.readiness = std::move(readiness);
            return services;
          }(),
          std::move(options)) {}

Api::Api(const ApiServices& services, ApiOptions options) : options_(std::move(options)) {
  AddHealthRoutes(&router_, services.readiness);
  AddOpenApiRoute(&router_);
  if (services.cameras != nullptr) {
    AddCameraRoutes(&router_, services.cameras, services.calibrations, services.sources);
  }
  AddCalibrationRoutes(&router_, services);
  AddTrackRoutes(&router_, services);
  AddLiveRoutes(&router_, services);
  AddSiteRoutes(&router_, services);
  AddSessionRoute(&router_, options_.tokens, options_.map_tiles);
  if (options_.audit != nullptr) AddAuditRoutes(&router_, options_.audit);
}

Response Api::Handle(const Request& request) const {
  Role role = Role::kNone;
  Response response = Answer(request, &role);
  if (IsMutating(request.method) && options_.audit != nullptr) Audit(request, role, response);
  return response;
}

Response Api::Answer(const Request& request, Role* role) const {
  Router::Match match = router_.Find(request.method, PathOf(request.target));
  const std::shared_ptr<const Tokens> tokens =
      options_.tokens ? options_.tokens->Current() : std::make_shared<const Tokens>();
  *role =
      RoleOf(request, *tokens, match.handler != nullptr && match.access == Access::kViewerOrQuery);
  if (match.handler == nullptr) {
    // Without a token a caller learns nothing of the routes, not even which paths exist.
    if (tokens->any() && *role == Role::kNone) {
      if (auto refused = Refusal(request, Access::kViewer, *role)) return std::move(*refused);
    }
    return std::move(match.error);
  }
  if (auto refused = Refusal(request, match.access, *role)) return std::move(*refused);
  // A POST without a body (an action such as .../activate) needs no media type.
  if (HasBody(request.method) &&
      !(request.body.empty() && request.Header("Content-Type").empty()) &&
      !IsJsonMediaType(request.Header("Content-Type"))) {
    std::string_view got = request.Header("Content-Type");
    return Problem(ProblemKind::kUnsupportedMedia,
                   "the body must be application/json, not " +
                       (got.empty() ? std::string("(no Content-Type)") : std::string(got)));
  }
  return (*match.handler)(request, match.params);
}

void Api::Audit(const Request& request, Role role, const Response& response) const {
  AuditEntry entry;
  entry.t_ms = options_.clock ? options_.clock()
                              : std::chrono::duration_cast<std::chrono::milliseconds>(
                                    std::chrono::system_clock::now().time_since_epoch())
                                    .count();
  entry.role = std::string(RoleName(role));
  entry.client = request.client;
  entry.method = request.method;
  entry.target = RedactTokens(request.target);
  entry.status = response.status;
  if (response.status >= 400 && response.content_type == kProblemJson) {
    nlohmann::json problem = nlohmann::json::parse(response.body, nullptr, false);
    if (problem.is_object() && problem.contains("detail") && problem["detail"].is_string()) {
      entry.detail = problem["detail"].get<std::string>();
    }
  }
  entry.summary = RedactedSummary(request.body);
  if (engine::Status s = options_.audit->Append(entry); !s.ok() && options_.on_audit_failure) {
    options_.on_audit_failure(s);
  }
}

std::optional<nlohmann::json> ParseJsonBody(const Request& request, Response* error) {
  if (request.body.empty()) {
    *error = Problem(ProblemKind::kMalformedJson, "the body is empty; send a JSON object");
    return std::nullopt;
  }
  if (NestingDepth(request.body, kMaxJsonDepth) > kMaxJsonDepth) {
    *error = Problem(ProblemKind::kMalformedJson,
                     "the JSON nests deeper than " + std::to_string(kMaxJsonDepth) + " levels");
    return std::nullopt;
  }
  try {
    return nlohmann::json::parse(request.body);
  } catch (const nlohmann::json::exception& e) {
    // e.what() reads "[json.exception.parse_error.101] parse error at line 1, column 9: ...".
    std::string what = e.what();
    std::size_t start = what.find("] ");
    *error = Problem(ProblemKind::kMalformedJson,
                     "the body is not valid JSON: " +
                         (start == std::string::npos ? what : what.substr(start + 2)));
    return std::nullopt;
  }
}

Response JsonResponse(int status, const nlohmann::ordered_json& body) {
  Response response;
  response.status = status;
  response.content_type = std::string(kJson);
  response.body = body.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  return response;
}

}  // namespace campos::api
