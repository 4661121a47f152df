// Web origins and hosts as the transport checks them: the origins --cors-origin lists and the
// CORS answers they get (the Fetch standard's protocol), and the https:// address a plain HTTP
// request on the TLS port is redirected to. Plain C++ (no Beast): the rules are tested alone.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "api/http.hpp"
#include "engine/status.hpp"

namespace campos::server {

// `text` as the origin a browser sends (RFC 6454 serialised): "http" or "https", "://", a DNS
// name, an IPv4 address or a bracketed IPv6 one, and a port unless it is the scheme's default;
// in lower case, the default port left out ("https://Site.example:443" is
// "https://site.example"). Nothing, with the reason in `error`, for anything else: a path, a
// query, user info, "*", "null", another scheme.
std::optional<std::string> NormaliseOrigin(std::string_view text, std::string* error);

// A comma-separated list of origins (the --cors-origin value), each normalised, duplicates
// dropped; spaces around the commas are ignored. kInvalidArgument naming the first bad one; an
// empty list is one too.
engine::Result<std::vector<std::string>> ParseOriginList(std::string_view text);

// Which origins' pages may call the API from a browser. Off (no origin listed) by default: then
// no answer carries an Access-Control-* header and a preflight goes to the API like any request
// (which answers OPTIONS with 404 or 405). For a listed origin, answers allow that origin alone
// (never "*") and never credentials: the API's token travels in an Authorization header, which
// the preflight allows. Immutable, so thread-safe.
class CorsPolicy {
 public:
  CorsPolicy() = default;
  // `origins` as NormaliseOrigin gives them.
  explicit CorsPolicy(std::vector<std::string> origins) : origins_(std::move(origins)) {}

  bool enabled() const { return !origins_.empty(); }
  // True when an Origin header's value is a listed origin (compared without regard to case).
  bool Allows(std::string_view origin) const;

  // The headers an answer to a request with this Origin header gets ("" when it had none):
  // Access-Control-Allow-Origin with that origin when it is listed, and, whenever the policy is
  // on, "Vary: Origin" (the answer depends on the Origin, which caches must know). Nothing when
  // the policy is off.
  std::vector<std::pair<std::string, std::string>> ResponseHeaders(std::string_view origin) const;

  // A CORS preflight (OPTIONS with an Access-Control-Request-Method header) from a listed
  // origin: 204 with the methods the API has, the headers Authorization and Content-Type, and
  // how long a browser may keep the answer. Nothing for any other request, which then goes on as
  // usual.
  std::optional<api::Response> Preflight(const api::Request& request) const;

 private:
  std::vector<std::string> origins_;
};

// Where a plain HTTP request that reached the TLS port is sent: "https://" + its Host header +
// its target. Without a Host header (HTTP/1.0) `fallback_host` (the address the connection came
// in on, "127.0.0.1:8443") stands in. Nothing, with the reason in `error`, when the Host header
// is not a host name, an IPv4 address or a bracketed IPv6 one with an optional port, or the
// target is not a path (origin form, starting with '/'): an answer must never send a browser to
// a place the request did not name.
std::optional<std::string> HttpsRedirectLocation(std::optional<std::string_view> host_header,
                                                 std::string_view fallback_host,
                                                 std::string_view target, std::string* error);

}  // namespace campos::server
