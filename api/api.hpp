// The REST API's façade: one object that answers every request of /api/v1 plus /healthz and
// /readyz. It owns the routing, the token check, the content-type check and the JSON error model;
// it reaches storage only through CameraRepository. No sockets here: the server's transport
// turns Beast messages into Request and Response. Handle is thread-safe when the repository is.
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "api/camera_repository.hpp"
#include "api/camera_source_check.hpp"
#include "api/http.hpp"
#include "api/router.hpp"
#include "api/site.hpp"
#include "engine/status.hpp"

namespace campos::api {

inline constexpr std::string_view kApiPrefix = "/api/v1";

struct ApiOptions {
  // When not empty, the routes that say so (router.hpp's Access: every write, a camera's
  // snapshot and live MJPEG, the stream) need "Authorization: Bearer <api_token>" (the live
  // MJPEG and the stream also take ?token=); compared in constant time.
  std::string api_token;

  bool IsValid(std::string* error) const;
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

  Response Handle(const Request& request) const;

  // Every path template and its methods: what the OpenAPI document must describe.
  std::vector<RouteInfo> Routes() const { return router_.Routes(); }

 private:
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
