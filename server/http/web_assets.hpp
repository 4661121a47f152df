// The dashboard's files (web/, built by Vite and embedded in the binary by CMake), served at / and
// /assets/..., each with the page's Content-Security-Policy and framing refusal.
#pragma once

#include <optional>
#include <string>
#include <string_view>

#include "api/api.hpp"
#include "api/http.hpp"
#include "engine/status.hpp"

namespace campos::server {

// The Content-Security-Policy source that allows the tiles of a Leaflet tile URL template: its
// scheme, host and port, as "https://tile.openstreetmap.org" or "http://10.0.0.5:8080"; a {s}
// subdomain (Leaflet's a, b, c) becomes a wildcard: "https://{s}.tile.example.org/..." gives
// "https://*.tile.example.org". kInvalidArgument, saying why, unless the template is an http://
// or https:// URL whose host is a DNS name or IPv4 address (letters, digits, '-' and '.', {s}
// only as its first label, no user name), with {z}, {x} and {y}, and no white space, quote,
// '<', '>', '\\' or control character anywhere (it goes into a header and into the page).
engine::Result<std::string> MapTilesSource(std::string_view url_template);

struct WebAssetOptions {
  // The street map's tile URL template: the page may load images from its origin and from no
  // other host (CSP img-src). Must satisfy MapTilesSource.
  std::string map_tiles = std::string(api::kDefaultMapTiles);

  bool IsValid(std::string* error) const;
};

// Serves the embedded dashboard. Every file it answers carries the same headers, computed once at
// construction: a Content-Security-Policy that allows scripts, styles, fonts and connections
// (REST and the WebSocket) from the server itself only, images from the server, data: and blob:
// URLs and the tile host, nothing inline or evaluated, no <base>, no plugins, and no framing
// (with X-Frame-Options: DENY for browsers before frame-ancestors). Thread-safe: immutable after
// construction.
class WebAssets {
 public:
  // Options that are not IsValid give a policy that allows no tile host at all.
  explicit WebAssets(const WebAssetOptions& options);

  // The answer for a GET of the page ("/", "/index.html") or one of its built files, or nullopt
  // when the request is not for the dashboard (the API answers it). The page is never cached;
  // the files under /assets/ carry a content hash in their names and are cached for a year.
  std::optional<api::Response> Serve(const api::Request& request) const;

  // The Content-Security-Policy header's value.
  const std::string& content_security_policy() const { return csp_; }

 private:
  std::string csp_;
};

}  // namespace campos::server
