// /healthz (the process answers) and /readyz (it can serve: the database is open and migrated).
#include <nlohmann/json.hpp>

#include "api/api.hpp"
#include "api/problem.hpp"
#include "engine/version.hpp"

namespace campos::api {

void AddHealthRoutes(Router* router, ReadinessCheck readiness) {
  router->Add("GET", "/healthz", Access::kOpen, [](const Request&, const PathParams&) {
    return JsonResponse(200, {{"status", "ok"}, {"version", engine::kVersion}});
  });
  router->Add("GET", "/readyz", Access::kOpen, [readiness](const Request&, const PathParams&) {
    engine::Status status = readiness ? readiness() : engine::Status::Ok();
    if (!status.ok()) return Problem(ProblemKind::kUnavailable, "not ready: " + status.message());
    return JsonResponse(200, {{"status", "ready"}, {"database", "ok"}});
  });
}

}  // namespace campos::api
