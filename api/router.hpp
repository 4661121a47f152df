// Matches a request's method and path against path templates ("/api/v1/cameras/{id}") and calls
// the handler. Answers 404 for an unknown path and 405 (with Allow) for a known path with another
// method. Each route says who may call it (Access), so that the token check asks the route, not
// its path. Built once, then read-only: Match and Routes are thread-safe.
#pragma once

#include <functional>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "api/auth.hpp"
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

// A route added without an Access: writes (POST, PUT, PATCH, DELETE) are the operator's, reads
// the viewer's.
Access DefaultAccess(std::string_view method);

struct RouteInfo {
  std::string path;                  // the template, as in the OpenAPI document
  std::vector<std::string> methods;  // sorted
  std::vector<Access> access;        // each method's, in the order of `methods`
};

class Router {
 public:
  void Add(std::string method, std::string path_template, Handler handler);
  void Add(std::string method, std::string path_template, Access access, Handler handler);

  struct Match {
    const Handler* handler = nullptr;  // null: `error` holds the 404 or 405 answer
    Access access = Access::kOpen;     // the matched route's
    PathParams params;
    Response error;
  };
  // `path` is the target without its query string.
  Match Find(std::string_view method, std::string_view path) const;

  std::vector<RouteInfo> Routes() const;

 private:
  struct Method {
    Handler handler;
    Access access = Access::kOpen;
  };
  struct Route {
    std::string path_template;
    std::vector<std::string> segments;      // "{id}" marks a parameter
    std::map<std::string, Method> methods;  // by method
  };
  std::vector<Route> routes_;
};

// The target's path without query or fragment, with one trailing slash dropped ("/a/" -> "/a").
std::string_view PathOf(std::string_view target);

}  // namespace campos::api
