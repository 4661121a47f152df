// GET /api/v1/audit?from&to&limit&cursor: the audit log (api/audit.hpp), oldest first, a page at a
// time (the next page's cursor in "next_cursor" and in a Link header). Operator only: the log
// says who changed what, and from where. And GET /api/v1/session: the role of the caller's token
// and the settings the dashboard takes from the server.
#include <nlohmann/json.hpp>

#include "api/api.hpp"
#include "api/audit.hpp"
#include "api/camera.hpp"
#include "api/problem.hpp"
#include "api/track_query.hpp"

namespace campos::api {
namespace {

using nlohmann::ordered_json;

constexpr int kMaxAuditPage = 1000;

ordered_json EntryJson(const AuditEntry& e) {
  return {{"id", e.id},          {"time", FormatTimestamp(e.t_ms)},
          {"role", e.role},      {"client", e.client},
          {"method", e.method},  {"target", e.target},
          {"status", e.status},  {"detail", e.detail},
          {"summary", e.summary}};
}

std::optional<AuditQuery> ParseAuditQuery(const Request& request, Response* error) {
  std::optional<TrackParams> params =
      ParseTrackParams(request.target, {"from", "to", "limit", "cursor"}, error);
  if (!params) return std::nullopt;
  AuditQuery q;
  if (!ParseWindow(*params, &q.from_ms, &q.to_ms, error)) return std::nullopt;
  if (auto it = params->values.find("limit"); it != params->values.end()) {
    std::optional<std::int64_t> limit = ParseInt(it->second);
    if (!limit || *limit < 1 || *limit > kMaxAuditPage) {
      *error =
          BadParameter("limit", "must be an integer from 1 to " + std::to_string(kMaxAuditPage));
      return std::nullopt;
    }
    q.limit = static_cast<int>(*limit);
  }
  if (auto it = params->values.find("cursor"); it != params->values.end()) {
    std::optional<std::int64_t> after = ParseId(it->second);
    if (!after) {
      *error = BadParameter("cursor", "must be the next_cursor of an earlier page");
      return std::nullopt;
    }
    q.after_id = *after;
  }
  return q;
}

// The same query with the next cursor (RFC 8288).
std::string NextLink(const Request& request, std::int64_t cursor) {
  std::string link = std::string(kApiPrefix) + "/audit?";
  for (const QueryParam& p : SplitQuery(QueryOf(request.target))) {
    if (p.name == "cursor") continue;
    link += std::string(p.name) + (p.has_value ? "=" + std::string(p.value) : "") + "&";
  }
  return "<" + link + "cursor=" + std::to_string(cursor) + ">; rel=\"next\"";
}

}  // namespace

void AddAuditRoutes(Router* router, const AuditLog* audit) {
  router->Add("GET", std::string(kApiPrefix) + "/audit", Access::kOperator,
              [audit](const Request& request, const PathParams&) {
                Response error;
                std::optional<AuditQuery> query = ParseAuditQuery(request, &error);
                if (!query) return error;
                engine::Result<std::vector<AuditEntry>> entries = audit->Query(*query);
                if (!entries.ok()) return ProblemFromStatus(entries.status());
                const bool more = entries->size() > static_cast<std::size_t>(query->limit);
                if (more) entries->resize(static_cast<std::size_t>(query->limit));
                ordered_json list = ordered_json::array();
                for (const AuditEntry& e : *entries) list.push_back(EntryJson(e));
                std::optional<std::int64_t> next;
                if (more) next = entries->back().id;
                Response r =
                    JsonResponse(200, {{"entries", std::move(list)},
                                       {"next_cursor", next ? ordered_json(std::to_string(*next))
                                                            : ordered_json(nullptr)}});
                if (next) r.headers.emplace_back("Link", NextLink(request, *next));
                return r;
              });
}

void AddSessionRoute(Router* router, std::shared_ptr<const TokenStore> tokens,
                     std::string map_tiles) {
  router->Add("GET", std::string(kApiPrefix) + "/session", Access::kViewer,
              [tokens = std::move(tokens), map_tiles = std::move(map_tiles)](const Request& request,
                                                                             const PathParams&) {
                std::shared_ptr<const Tokens> current =
                    tokens ? tokens->Current() : std::make_shared<const Tokens>();
                const Role role = RoleOf(request, *current, /*query_allowed=*/false);
                return JsonResponse(200, {{"role", RoleName(role)},
                                          {"token_required", current->any()},
                                          {"map_tiles", map_tiles}});
              });
}

}  // namespace campos::api
