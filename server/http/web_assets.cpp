#include "server/http/web_assets.hpp"

#include <optional>
#include <string>
#include <string_view>

#include "api/router.hpp"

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

bool IsAsciiLetterOrDigit(char c) {
  return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9');
}

// Checks the host and port of a tile template (its {s}. taken off the front). Labels of
// letters, digits and '-', not starting or ending with '-', joined by single dots.
engine::Status CheckHost(std::string_view host, std::optional<std::string_view> port) {
  using engine::InvalidArgument;
  if (host.empty()) return InvalidArgument("the URL has no host");
  std::size_t start = 0;
  while (start <= host.size()) {
    std::size_t dot = host.find('.', start);
    std::string_view label = host.substr(start, dot == std::string_view::npos ? dot : dot - start);
    if (label.empty() || label.front() == '-' || label.back() == '-') {
      return InvalidArgument("'" + std::string(host) +
                             "' is not a host name (letters, digits, '-' and '.')");
    }
    for (char c : label) {
      if (!IsAsciiLetterOrDigit(c) && c != '-') {
        return InvalidArgument("'" + std::string(host) +
                               "' is not a host name (letters, digits, '-' and '.'; {s} only as "
                               "its first label)");
      }
    }
    if (dot == std::string_view::npos) break;
    start = dot + 1;
  }
  if (port) {
    int value = 0;
    for (char c : *port) {
      if (c < '0' || c > '9' || value > 65535) {
        value = -1;
        break;
      }
      value = value * 10 + (c - '0');
    }
    if (port->empty() || value < 1 || value > 65535) {
      return InvalidArgument("the port must be a number from 1 to 65535, not '" +
                             std::string(*port) + "'");
    }
  }
  return engine::Status::Ok();
}

// The policy of the page and its files: see WebAssets. `tiles` is a source MapTilesSource gave,
// or empty.
std::string ContentSecurityPolicy(const std::string& tiles) {
  std::string images = "img-src 'self' data: blob:";
  if (!tiles.empty()) images += " " + tiles;
  return "default-src 'none'; script-src 'self'; style-src 'self'; " + images +
         "; connect-src 'self'; font-src 'self'; manifest-src 'self'; base-uri 'none'; "
         "form-action 'self'; object-src 'none'; frame-ancestors 'none'";
}

}  // namespace

engine::Result<std::string> MapTilesSource(std::string_view url_template) {
  using engine::InvalidArgument;
  for (char c : url_template) {
    auto u = static_cast<unsigned char>(c);
    if (u <= 0x20 || u >= 0x7f || c == '"' || c == '\'' || c == '<' || c == '>' || c == '\\' ||
        c == '`') {
      return InvalidArgument(
          "the URL template must be printable ASCII without spaces, quotes, '<', '>', "
          "'\\' or '`'");
    }
  }
  std::string_view scheme;
  for (std::string_view s : {"https", "http"}) {
    if (url_template.substr(0, s.size() + 3) == std::string(s) + "://") {
      scheme = s;
      break;
    }
  }
  if (scheme.empty()) {
    return InvalidArgument("the URL template must start with https:// or http://, not '" +
                           std::string(url_template) + "'");
  }
  std::string_view rest = url_template.substr(scheme.size() + 3);
  std::size_t slash = rest.find('/');
  if (slash == std::string_view::npos) {
    return InvalidArgument("the URL template has no path with {z}, {x} and {y}");
  }
  std::string_view authority = rest.substr(0, slash);
  std::string_view path = rest.substr(slash);
  if (authority.find('@') != std::string_view::npos) {
    return InvalidArgument("the URL template must not carry a user name or password");
  }
  for (std::string_view needed : {"{z}", "{x}", "{y}"}) {
    if (path.find(needed) == std::string_view::npos) {
      return InvalidArgument("the URL template's path must contain {z}, {x} and {y}; '" +
                             std::string(url_template) + "' has no " + std::string(needed));
    }
  }
  std::string_view host = authority;
  std::optional<std::string_view> port;
  if (std::size_t colon = authority.rfind(':'); colon != std::string_view::npos) {
    host = authority.substr(0, colon);
    port = authority.substr(colon + 1);
  }
  constexpr std::string_view kSubdomain = "{s}.";
  const bool wildcard = host.substr(0, kSubdomain.size()) == kSubdomain;
  if (wildcard) host.remove_prefix(kSubdomain.size());
  if (engine::Status s = CheckHost(host, port); !s.ok()) return s;
  std::string source = std::string(scheme) + "://" + (wildcard ? "*." : "") + std::string(host);
  if (port) source += ":" + std::string(*port);
  return source;
}

bool WebAssetOptions::IsValid(std::string* error) const {
  engine::Result<std::string> source = MapTilesSource(map_tiles);
  if (!source.ok() && error != nullptr) *error = source.status().message();
  return source.ok();
}

WebAssets::WebAssets(const WebAssetOptions& options) {
  engine::Result<std::string> tiles = MapTilesSource(options.map_tiles);
  csp_ = ContentSecurityPolicy(tiles.ok() ? *tiles : std::string());
}

std::optional<api::Response> WebAssets::Serve(const api::Request& request) const {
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
  // On every file, not only the page: an SVG or HTML file opened on its own is a document too.
  r.headers.emplace_back("Content-Security-Policy", csp_);
  r.headers.emplace_back("X-Frame-Options", "DENY");
  // A window the dashboard opens, or that opens it, gets no handle on it (window.opener).
  r.headers.emplace_back("Cross-Origin-Opener-Policy", "same-origin");
  return r;
}

}  // namespace campos::server
