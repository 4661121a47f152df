#include "api/site.hpp"

#include <cmath>

#include <nlohmann/json.hpp>

#include "api/camera.hpp"

namespace campos::api {
namespace {

bool ValidName(const std::string& name) {
  if (name.empty() || name.size() > 128) return false;
  for (char c : name) {
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) return false;
  }
  return name.front() != ' ' && name.back() != ' ';
}

bool Coordinate(const nlohmann::json& v, double* out) {
  if (!v.is_number()) return false;
  *out = v.get<double>();
  return std::isfinite(*out) && std::abs(*out) <= kMaxSiteCoordinateM;
}

}  // namespace

std::optional<std::vector<SiteArea>> ParseSiteAreas(const nlohmann::json& body,
                                                    std::vector<FieldError>* errors) {
  if (!body.is_object()) {
    errors->push_back({"", "the body must be a JSON object: {\"areas\": [...]}"});
    return std::nullopt;
  }
  for (const auto& [key, value] : body.items()) {
    if (key != "areas") errors->push_back({"/" + key, "unknown field '" + key + "'"});
  }
  auto it = body.find("areas");
  if (it == body.end() || !it->is_array()) {
    errors->push_back({"/areas", "areas must be an array of {name, outline}"});
    return std::nullopt;
  }
  if (it->size() > static_cast<std::size_t>(kMaxSiteAreas)) {
    errors->push_back({"/areas", "at most " + std::to_string(kMaxSiteAreas) + " areas"});
    return std::nullopt;
  }
  std::vector<SiteArea> areas;
  for (std::size_t i = 0; i < it->size(); ++i) {
    const nlohmann::json& a = (*it)[i];
    const std::string at = "/areas/" + std::to_string(i);
    if (!a.is_object()) {
      errors->push_back({at, "an area is an object {name, outline}"});
      continue;
    }
    for (const auto& [key, value] : a.items()) {
      if (key != "name" && key != "outline") {
        errors->push_back({at + "/" + key, "unknown field '" + key + "'"});
      }
    }
    SiteArea area;
    auto name = a.find("name");
    if (name == a.end() || !name->is_string() || !ValidName(name->get<std::string>())) {
      errors->push_back({at + "/name",
                         "name must be 1-128 characters, without control characters or "
                         "leading/trailing spaces"});
    } else {
      area.name = name->get<std::string>();
      for (const SiteArea& other : areas) {
        if (other.name == area.name) {
          errors->push_back({at + "/name", "two areas are named '" + area.name + "'"});
        }
      }
    }
    auto outline = a.find("outline");
    if (outline == a.end() || !outline->is_array() || outline->size() < 3 ||
        outline->size() > static_cast<std::size_t>(kMaxAreaPoints)) {
      errors->push_back({at + "/outline", "outline must be an array of 3 to " +
                                              std::to_string(kMaxAreaPoints) +
                                              " [x, y] points, metres"});
    } else {
      for (std::size_t k = 0; k < outline->size(); ++k) {
        const nlohmann::json& p = (*outline)[k];
        std::array<double, 2> xy{};
        if (!p.is_array() || p.size() != 2 || !Coordinate(p[0], &xy[0]) ||
            !Coordinate(p[1], &xy[1])) {
          errors->push_back({at + "/outline/" + std::to_string(k),
                             "a point is [x, y], finite metres within 1000 km of the origin"});
          break;
        }
        area.outline_m.push_back(xy);
      }
      // A polygon that encloses nothing (its vertices on one line) outlines no ground.
      double twice_area = 0;
      for (std::size_t k = 0; k < area.outline_m.size(); ++k) {
        const auto& p = area.outline_m[k];
        const auto& q = area.outline_m[(k + 1) % area.outline_m.size()];
        twice_area += p[0] * q[1] - q[0] * p[1];
      }
      if (area.outline_m.size() == outline->size() && std::abs(twice_area) < 1e-6) {
        errors->push_back({at + "/outline", "the outline encloses no area"});
      }
    }
    areas.push_back(std::move(area));
  }
  if (!errors->empty()) return std::nullopt;
  return areas;
}

nlohmann::ordered_json SiteAreasToJson(const std::vector<SiteArea>& areas) {
  nlohmann::ordered_json out = nlohmann::ordered_json::array();
  for (const SiteArea& a : areas) {
    nlohmann::ordered_json outline = nlohmann::ordered_json::array();
    for (const auto& p : a.outline_m) outline.push_back({p[0], p[1]});
    out.push_back({{"name", a.name}, {"outline", std::move(outline)}});
  }
  return out;
}

std::vector<SiteArea> SiteAreasFromJson(const nlohmann::json& areas) {
  std::vector<SiteArea> out;
  if (!areas.is_array()) return out;
  for (const auto& a : areas) {
    SiteArea area;
    area.name = a.value("name", "");
    for (const auto& p : a.value("outline", nlohmann::json::array())) {
      area.outline_m.push_back({p[0].get<double>(), p[1].get<double>()});
    }
    out.push_back(std::move(area));
  }
  return out;
}

nlohmann::ordered_json SitePlanToJson(const SitePlan& plan) {
  return {{"metres_per_px", plan.metres_per_px},
          {"anchor_px", {plan.anchor_px[0], plan.anchor_px[1]}},
          {"anchor_world", {plan.anchor_m[0], plan.anchor_m[1]}},
          {"width_px", plan.width_px},
          {"height_px", plan.height_px},
          {"source", plan.source}};
}

std::optional<SitePlan> SitePlanFromJson(const nlohmann::json& j) {
  if (!j.is_object()) return std::nullopt;
  SitePlan plan;
  plan.metres_per_px = j.value("metres_per_px", 0.0);
  plan.anchor_px = {j.at("anchor_px")[0].get<double>(), j.at("anchor_px")[1].get<double>()};
  plan.anchor_m = {j.at("anchor_world")[0].get<double>(), j.at("anchor_world")[1].get<double>()};
  plan.width_px = j.value("width_px", 0);
  plan.height_px = j.value("height_px", 0);
  plan.source = j.value("source", "");
  return plan;
}

nlohmann::ordered_json SiteToJson(const Site& site, const SiteCoverage& coverage) {
  nlohmann::ordered_json j;
  j["areas"] = SiteAreasToJson(site.areas);
  if (site.plan) {
    nlohmann::ordered_json plan = SitePlanToJson(*site.plan);
    plan["image"] = "/api/v1/site/plan.png";
    j["plan"] = std::move(plan);
  } else {
    j["plan"] = nullptr;
  }
  j["coverage"] = {{"person_height_m", coverage.person_height_m},
                   {"min_person_px", coverage.min_person_px}};
  j["updated_at"] = site.updated_at_ms > 0
                        ? nlohmann::ordered_json(FormatTimestamp(site.updated_at_ms))
                        : nlohmann::ordered_json(nullptr);
  return j;
}

}  // namespace campos::api
