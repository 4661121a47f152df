#include "api/router.hpp"

#include "api/problem.hpp"

namespace campos::api {
namespace {

std::vector<std::string> SplitPath(std::string_view path) {
  std::vector<std::string> segments;
  std::size_t start = 1;  // paths begin with '/'
  while (start <= path.size()) {
    std::size_t end = path.find('/', start);
    if (end == std::string_view::npos) end = path.size();
    segments.emplace_back(path.substr(start, end - start));
    start = end + 1;
  }
  return segments;
}

bool IsParameter(std::string_view segment) {
  return segment.size() > 2 && segment.front() == '{' && segment.back() == '}';
}

}  // namespace

std::string_view PathParams::Get(std::string_view name) const {
  auto it = values_.find(name);
  return it == values_.end() ? std::string_view() : std::string_view(it->second);
}

std::string_view PathOf(std::string_view target) {
  std::string_view path = target.substr(0, target.find_first_of("?#"));
  if (path.size() > 1 && path.back() == '/') path.remove_suffix(1);
  return path;
}

Access DefaultAccess(std::string_view method) {
  const bool writes =
      method == "POST" || method == "PUT" || method == "PATCH" || method == "DELETE";
  return writes ? Access::kOperator : Access::kViewer;
}

void Router::Add(std::string method, std::string path_template, Handler handler) {
  const Access access = DefaultAccess(method);
  Add(std::move(method), std::move(path_template), access, std::move(handler));
}

void Router::Add(std::string method, std::string path_template, Access access, Handler handler) {
  for (Route& route : routes_) {
    if (route.path_template == path_template) {
      route.methods[std::move(method)] = {std::move(handler), access};
      return;
    }
  }
  Route route;
  route.segments = SplitPath(path_template);
  route.path_template = std::move(path_template);
  route.methods[std::move(method)] = {std::move(handler), access};
  routes_.push_back(std::move(route));
}

Router::Match Router::Find(std::string_view method, std::string_view path) const {
  Match match;
  if (path.empty() || path.front() != '/') {
    match.error = Problem(ProblemKind::kNotFound, "the path must start with '/'");
    return match;
  }
  std::vector<std::string> segments = SplitPath(path);
  for (const Route& route : routes_) {
    if (route.segments.size() != segments.size()) continue;
    PathParams params;
    bool same = true;
    for (std::size_t i = 0; i < segments.size() && same; ++i) {
      const std::string& want = route.segments[i];
      if (IsParameter(want)) {
        if (segments[i].empty()) same = false;
        params.Set(want.substr(1, want.size() - 2), segments[i]);
      } else {
        same = want == segments[i];
      }
    }
    if (!same) continue;
    auto it = route.methods.find(std::string(method));
    if (it == route.methods.end()) {
      std::string allow;
      // The transport answers HEAD wherever there is a GET (server/http_server.cpp).
      for (const auto& [m, entry] : route.methods) {
        allow += (allow.empty() ? "" : ", ") + m;
        if (m == "GET") allow += ", HEAD";
      }
      match.error =
          Problem(ProblemKind::kMethodNotAllowed, std::string(method) + " is not allowed on " +
                                                      route.path_template + "; allowed: " + allow);
      match.error.headers.emplace_back("Allow", allow);
      return match;
    }
    match.handler = &it->second.handler;
    match.access = it->second.access;
    match.params = std::move(params);
    return match;
  }
  match.error = Problem(ProblemKind::kNotFound, "no resource at " + std::string(path));
  return match;
}

std::vector<RouteInfo> Router::Routes() const {
  std::vector<RouteInfo> routes;
  for (const Route& route : routes_) {
    RouteInfo info{route.path_template, {}, {}};
    // std::map: the methods come sorted.
    for (const auto& [name, method] : route.methods) {
      info.methods.push_back(name);
      info.access.push_back(method.access);
    }
    routes.push_back(std::move(info));
  }
  return routes;
}

}  // namespace campos::api
