#include "server/http/web_assets.hpp"

#include <string>
#include <string_view>

namespace campos::server {

// Generated from the dashboard's build (cmake/embed_dir.cmake).
std::optional<std::string_view> WebFile(std::string_view path);

namespace {

std::string_view ContentType(std::string_view path) {
  auto ends = [&](std::string_view suffix) {
    return path.size() >= suffix.size() && path.substr(path.size() - suffix.size()) == suffix;
  };
  if (ends(".html")) return "text/html; charset=utf-8";
  if (ends(".js") || ends(".mjs")) return "text/javascript; charset=utf-8";
  if (ends(".css")) return "text/css; charset=utf-8";
  if (ends(".svg")) return "image/svg+xml";
  if (ends(".json") || ends(".map")) return "application/json";
  if (ends(".webmanifest")) return "application/manifest+json";
  return "text/plain; charset=utf-8";
}

}  // namespace

std::optional<api::Response> ServeWebAsset(const api::Request& request) {
  if (request.method != "GET") return std::nullopt;
  std::string_view path = api::PathOf(request.target);
  if (path == "/" || path == "/index.html") path = "/index.html";
  if (path.size() < 2 || path.front() != '/' || path.substr(0, 5) == "/api/") return std::nullopt;
  std::string_view name = path.substr(1);
  std::optional<std::string_view> file = WebFile(name);
  if (!file) return std::nullopt;
  api::Response r;
  r.content_type = std::string(ContentType(name));
  r.body = std::string(*file);
  const bool hashed = name.substr(0, 7) == "assets/";
  r.headers.emplace_back("Cache-Control",
                         hashed ? "public, max-age=31536000, immutable" : "no-cache");
  r.headers.emplace_back("X-Content-Type-Options", "nosniff");
  return r;
}

}  // namespace campos::server
