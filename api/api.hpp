// The REST API's façade: one object that answers every request of /api/v1 plus /healthz and
// /readyz. It owns the routing, the roles' check, the audit log, the content-type check and the
// JSON error model; it reaches storage only through the repositories. No sockets here: the
// server's transport turns Beast messages into Request and Response. Handle is thread-safe when the
// repository is.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "api/audit.hpp"
#include "api/auth.hpp"
#include "api/camera_repository.hpp"
#include "api/camera_source_check.hpp"
#include "api/http.hpp"
#include "api/router.hpp"
#include "api/site.hpp"
#include "engine/status.hpp"

namespace campos::api {

inline constexpr std::string_view kApiPrefix = "/api/v1";

// The street map's tiles when the server is not told otherwise (serve --map-tiles).
inline constexpr std::string_view kDefaultMapTiles =
    "https://tile.openstreetmap.org/{z}/{x}/{y}.png";

struct ApiOptions {
  // The tokens and their roles (api/auth.hpp: each route's Access says which role may call it),
  // shared with the transport (the stream is checked before its upgrade) and replaced on SIGHUP.
  // Null or empty: no token; every client is an operator.
  std::shared_ptr<const TokenStore> tokens;
  // Every mutating request is appended here, allowed or not (null: none is kept), and
  // GET /api/v1/audit answers from it. When an append fails, `on_audit_failure` is told (the
  // request itself has been answered).
  AuditLog* audit = nullptr;
  std::function<void(const engine::Status&)> on_audit_failure;
  std::function<std::int64_t()> clock;  // Unix ms of the audit entries; null: the system clock
  std::string map_tiles = std::string(kDefaultMapTiles);  // GET /api/v1/session says it

  // Options whose tokens are `tokens` (a test's shorthand).
  static ApiOptions WithTokens(Tokens tokens);
};

// Says whether the service can serve: the database is open and migrated. Called by /readyz.
using ReadinessCheck = std::function<engine::Status()>;

class CalibrationRepository;  // api/calibration_repository.hpp
class TrackRepository;        // api/track_repository.hpp
class LiveView;               // api/live_view.hpp
class SiteRepository;         // api/site.hpp

// What the API reaches behind its resources. Each must outlive the Api and be thread-safe. A null
// one leaves its routes out (a unit test of one resource needs only that resource's store).
struct ApiServices {
  CameraRepository* cameras = nullptr;
  CalibrationRepository* calibrations = nullptr;
  TrackRepository* tracks = nullptr;
  LiveView* live = nullptr;        // the running cameras: status, snapshots, metrics
  SiteRepository* site = nullptr;  // the areas and the plan the map draws
  SiteCoverage site_coverage;      // what GET /api/v1/site says the footprints follow
  ReadinessCheck readiness;
  // Asked before a camera's url is stored (POST, PATCH); null: no check beyond the URL's form.
  const CameraSourceChecker* sources = nullptr;
};

class Api {
 public:
  // `cameras` must outlive the Api.
  Api(CameraRepository* cameras, ReadinessCheck readiness, ApiOptions options);
  Api(const ApiServices& services, ApiOptions options);

  // Thread-safe. A mutating request is appended to the audit log, whatever its answer.
  Response Handle(const Request& request) const;

  // Every path template and its methods: what the OpenAPI document must describe.
  std::vector<RouteInfo> Routes() const { return router_.Routes(); }

 private:
  // The answer, and the role the request had.
  Response Answer(const Request& request, Role* role) const;
  void Audit(const Request& request, Role role, const Response& response) const;

  Router router_;
  ApiOptions options_;
};

// Route registration, one file per resource.
// With `calibrations` (may be null) each camera says its active calibration's version;
// `sources` may be null (no check of the source at the door).
void AddCameraRoutes(Router* router, CameraRepository* cameras, CalibrationRepository* calibrations,
                     const CameraSourceChecker* sources = nullptr);
void AddHealthRoutes(Router* router, ReadinessCheck readiness);
void AddOpenApiRoute(Router* router);
// Each adds the routes of the services it needs, when they are not null.
void AddCalibrationRoutes(Router* router, const ApiServices& services);  // calibration_resource
void AddTrackRoutes(Router* router, const ApiServices& services);        // tracks_resource
void AddLiveRoutes(Router* router, const ApiServices& services);  // live_resource: status, ...
void AddSiteRoutes(Router* router, const ApiServices& services);  // site_resource
void AddAuditRoutes(Router* router, const AuditLog* audit);       // audit_resource
// GET /api/v1/session: the caller's role, whether tokens are required, the map's tiles.
void AddSessionRoute(Router* router, std::shared_ptr<const TokenStore> tokens,
                     std::string map_tiles);  // audit_resource

// The OpenAPI 3.1 document of every endpoint above.
const nlohmann::ordered_json& OpenApiDocument();

// Parses a request body as JSON. On failure fills `error` with a 400 problem and returns nothing.
// Nesting deeper than kMaxJsonDepth is refused before parsing (a cheap guard against stack use).
inline constexpr int kMaxJsonDepth = 64;
std::optional<nlohmann::json> ParseJsonBody(const Request& request, Response* error);

// A 200 (or other) application/json answer.
// Members keep the order they were written in.
Response JsonResponse(int status, const nlohmann::ordered_json& body);

}  // namespace campos::api
