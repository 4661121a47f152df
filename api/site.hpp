// The site: what the map draws under the targets. Named areas (the outlines of the ground the
// cameras watch: a yard, a hall, a car park) in the world frame, and an optional floor-plan image
// placed in it. Kept by a SiteRepository (server/site_store.hpp on SQLite; an in-memory one in
// tests). Units: metres in the world frame; image pixels x right, y down from the top-left.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "api/problem.hpp"
#include "engine/status.hpp"

namespace campos::api {

inline constexpr int kMaxSiteAreas = 64;
inline constexpr int kMaxAreaPoints = 1000;
inline constexpr double kMaxSiteCoordinateM = 1e6;

struct SiteArea {
  std::string name;                              // 1-128 characters, no control characters
  std::vector<std::array<double, 2>> outline_m;  // 3..kMaxAreaPoints vertices, not closed

  friend bool operator==(const SiteArea&, const SiteArea&) = default;
};

// Where a plan image lies: pixel anchor_px shows world point anchor_m; metres_per_px its scale;
// image x runs along world +X and image y along world -Y (north up on the map).
struct SitePlan {
  double metres_per_px = 0.05;
  std::array<double, 2> anchor_px{0, 0};
  std::array<double, 2> anchor_m{0, 0};
  int width_px = 0;
  int height_px = 0;
  std::string source;  // who made it, in words ("the simulator's plan of sim://demo")

  friend bool operator==(const SitePlan&, const SitePlan&) = default;
};

struct Site {
  std::vector<SiteArea> areas;
  std::optional<SitePlan> plan;  // its image is kept beside it (SiteRepository::PlanPng)
  std::int64_t updated_at_ms = 0;
};

// Implementations must be thread-safe; every mutating call applies in full or not at all.
class SiteRepository {
 public:
  virtual ~SiteRepository() = default;
  // The site; an empty one (no areas, no plan) until something is stored.
  virtual engine::Result<Site> Get() = 0;
  // Replaces the areas; the plan stays.
  virtual engine::Result<Site> PutAreas(const std::vector<SiteArea>& areas) = 0;
  // Replaces the plan and its PNG image (`png` not empty, width/height as in `plan`).
  virtual engine::Result<Site> PutPlan(const SitePlan& plan, const std::string& png) = 0;
  // The plan's PNG bytes; kNotFound when the site has no plan.
  virtual engine::Result<std::string> PlanPng() = 0;
};

// {"areas": [{"name": ..., "outline": [[x, y], ...]}, ...]}: the body of PUT /api/v1/site.
// Empty with every field at fault in `errors` (JSON pointers) when it is not valid.
std::optional<std::vector<SiteArea>> ParseSiteAreas(const nlohmann::json& body,
                                                    std::vector<FieldError>* errors);

// The fusion coverage rule the map's camera footprints follow (engine/fuse/coverage.hpp).
struct SiteCoverage {
  double person_height_m = 1.7;
  double min_person_px = 30;
};

// The site as GET /api/v1/site answers: areas, the plan (with the URL of its image), the
// coverage rule and the time of the last change.
nlohmann::ordered_json SiteToJson(const Site& site, const SiteCoverage& coverage);
std::vector<SiteArea> SiteAreasFromJson(const nlohmann::json& areas);  // stored text, trusted
nlohmann::ordered_json SiteAreasToJson(const std::vector<SiteArea>& areas);
nlohmann::ordered_json SitePlanToJson(const SitePlan& plan);
std::optional<SitePlan> SitePlanFromJson(const nlohmann::json& plan);  // stored text

}  // namespace campos::api
