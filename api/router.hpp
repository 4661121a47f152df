// Matches a request's method and path against path templates ("/api/v1/cameras/{id}") and calls
// the handler. Answers 404 for an unknown path and 405 (with Allow) for a known path with another
// method. Built once, then read-only: Match and Routes are thread-safe.
#pragma once

#include <functional>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "api/http.hpp"

namespace campos::api {

// The values of a template's {name} segments for one request.
class PathParams {
 public:
  void Set(std::string name, std::string value) { values_[std::move(name)] = std::move(value); }
  // "" when the template has no such segment.
  std::string_view Get(std::string_view name) const;

 private:
  std::map<std::string, std::string, std::less<>> values_;
};

using Handler = std::function<Response(const Request&, const PathParams&)>;

struct RouteInfo {
  std::string path;                  // the template, as in the OpenAPI document
  std::vector<std::string> methods;  // sorted
};

class Router {
 public:
  void Add(std::string method, std::string path_template, Handler handler);

  struct Match {
    const Handler* handler = nullptr;  // null: `error` holds the 404 or 405 answer
    PathParams params;
    Response error;
  };
  // `path` is the target without its query string.
  Match Find(std::string_view method, std::string_view path) const;

  std::vector<RouteInfo> Routes() const;

 private:
  struct Route {
    std::string path_template;
    std::vector<std::string> segments;        // "{id}" marks a parameter
    std::map<std::string, Handler> handlers;  // by method
  };
  std::vector<Route> routes_;
};

// The target's path without query or fragment, with one trailing slash dropped ("/a/" -> "/a").
std::string_view PathOf(std::string_view target);

}  // namespace campos::api
