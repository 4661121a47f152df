// GET and PUT /api/v1/site (the areas the map outlines, the plan's placement, the coverage rule
// of the cameras' footprints) and GET /api/v1/site/plan.png (the plan's image).
#include <nlohmann/json.hpp>

#include "api/api.hpp"
#include "api/problem.hpp"
#include "api/site.hpp"

namespace campos::api {

void AddSiteRoutes(Router* router, const ApiServices& services) {
  SiteRepository* site = services.site;
  if (site == nullptr) return;
  const SiteCoverage coverage = services.site_coverage;
  const std::string path = std::string(kApiPrefix) + "/site";

  router->Add("GET", path, [site, coverage](const Request&, const PathParams&) {
    engine::Result<Site> got = site->Get();
    if (!got.ok()) return ProblemFromStatus(got.status());
    return JsonResponse(200, SiteToJson(*got, coverage));
  });

  router->Add("PUT", path, [site, coverage](const Request& request, const PathParams&) {
    Response error;
    std::optional<nlohmann::json> body = ParseJsonBody(request, &error);
    if (!body) return error;
    std::vector<FieldError> errors;
    std::optional<std::vector<SiteArea>> areas = ParseSiteAreas(*body, &errors);
    if (!areas) {
      std::string detail = errors.front().detail;
      if (errors.size() > 1) detail += " (and " + std::to_string(errors.size() - 1) + " more)";
      return Problem(ProblemKind::kInvalidField, std::move(detail), std::move(errors));
    }
    engine::Result<Site> stored = site->PutAreas(*areas);
    if (!stored.ok()) return ProblemFromStatus(stored.status());
    return JsonResponse(200, SiteToJson(*stored, coverage));
  });

  // An <img> (the map's overlay) sends no header: the token may come as ?token=.
  router->Add("GET", path + "/plan.png", Access::kViewerOrQuery,
              [site](const Request&, const PathParams&) {
                engine::Result<std::string> png = site->PlanPng();
                if (!png.ok()) return ProblemFromStatus(png.status());
                Response r;
                r.content_type = "image/png";
                r.body = std::move(*png);
                r.headers.emplace_back("Cache-Control", "no-cache");
                return r;
              });
}

}  // namespace campos::api
