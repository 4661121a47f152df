#include "server/http/origin.hpp"

#include <arpa/inet.h>

#include <algorithm>
#include <cctype>
#include <charconv>

namespace campos::server {
namespace {

std::string Lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

// A DNS name (an IPv4 address is one too): dot-separated labels of letters, digits and '-',
// none empty and none longer than 63 characters, 253 in all.
bool IsHostName(std::string_view host) {
  if (host.empty() || host.size() > 253) return false;
  std::size_t label = 0;
  for (char c : host) {
    if (c == '.') {
      if (label == 0) return false;
      label = 0;
      continue;
    }
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '-') return false;
    if (++label > 63) return false;
  }
  return label > 0;
}

struct HostPort {
  std::string_view host;  // with the brackets of an IPv6 address
  std::optional<int> port;
};

// "host", "host:port", "[v6]" or "[v6]:port", the port from 1 to 65535.
std::optional<HostPort> ParseHostPort(std::string_view text) {
  HostPort out;
  std::string_view rest;
  if (!text.empty() && text.front() == '[') {
    std::size_t close = text.find(']');
    if (close == std::string_view::npos) return std::nullopt;
    std::string address(text.substr(1, close - 1));
    in6_addr parsed{};
    if (address.find(':') == std::string::npos ||
        inet_pton(AF_INET6, address.c_str(), &parsed) != 1) {
      return std::nullopt;
    }
    out.host = text.substr(0, close + 1);
    rest = text.substr(close + 1);
  } else {
    std::size_t colon = text.find(':');
    out.host = text.substr(0, colon);
    if (!IsHostName(out.host)) return std::nullopt;
    rest = colon == std::string_view::npos ? std::string_view() : text.substr(colon);
  }
  if (rest.empty()) return out;
  if (rest.front() != ':' || rest.size() < 2 || rest.size() > 6) return std::nullopt;
  int port = 0;
  auto [end, ec] = std::from_chars(rest.data() + 1, rest.data() + rest.size(), port);
  if (ec != std::errc() || end != rest.data() + rest.size() || port < 1 || port > 65535) {
    return std::nullopt;
  }
  out.port = port;
  return out;
}

std::string_view TrimSpaces(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

}  // namespace

std::optional<std::string> NormaliseOrigin(std::string_view text, std::string* error) {
  const std::string quoted = "'" + std::string(text) + "'";
  std::size_t sep = text.find("://");
  if (sep == std::string_view::npos) {
    *error = quoted + " is not an origin: write scheme://host[:port], e.g. https://site.example";
    return std::nullopt;
  }
  const std::string scheme = Lower(text.substr(0, sep));
  if (scheme != "http" && scheme != "https") {
    *error = quoted + " is not an origin: the scheme must be http or https";
    return std::nullopt;
  }
  std::string_view authority = text.substr(sep + 3);
  if (authority.find_first_of("/?#") != std::string_view::npos) {
    *error = quoted + " is not an origin: an origin has no path, query or fragment (not even '/')";
    return std::nullopt;
  }
  if (authority.find('@') != std::string_view::npos) {
    *error = quoted + " is not an origin: an origin has no user name or password";
    return std::nullopt;
  }
  std::optional<HostPort> host = ParseHostPort(authority);
  if (!host) {
    *error = quoted +
             " is not an origin: the host must be a DNS name, an IPv4 address or an [IPv6] one, "
             "and the port a number from 1 to 65535";
    return std::nullopt;
  }
  std::string origin = scheme + "://" + Lower(host->host);
  const int default_port = scheme == "https" ? 443 : 80;
  if (host->port && *host->port != default_port) origin += ":" + std::to_string(*host->port);
  return origin;
}

engine::Result<std::vector<std::string>> ParseOriginList(std::string_view text) {
  std::vector<std::string> origins;
  std::size_t start = 0;
  while (start <= text.size()) {
    std::size_t comma = text.find(',', start);
    std::string_view item = TrimSpaces(text.substr(
        start, comma == std::string_view::npos ? std::string_view::npos : comma - start));
    if (item.empty()) {
      return engine::InvalidArgument(
          "the list of origins has an empty item: write origins separated by commas, e.g. "
          "https://a.example,https://b.example:8443");
    }
    std::string error;
    std::optional<std::string> origin = NormaliseOrigin(item, &error);
    if (!origin) return engine::InvalidArgument(error);
    if (std::find(origins.begin(), origins.end(), *origin) == origins.end()) {
      origins.push_back(std::move(*origin));
    }
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  return origins;
}

bool CorsPolicy::Allows(std::string_view origin) const {
  if (origin.empty()) return false;
  return std::any_of(origins_.begin(), origins_.end(),
                     [origin](const std::string& o) { return api::EqualsIgnoreCase(o, origin); });
}

std::vector<std::pair<std::string, std::string>> CorsPolicy::ResponseHeaders(
    std::string_view origin) const {
  std::vector<std::pair<std::string, std::string>> headers;
  if (!enabled()) return headers;
  if (Allows(origin)) headers.emplace_back("Access-Control-Allow-Origin", std::string(origin));
  headers.emplace_back("Vary", "Origin");
  return headers;
}

std::optional<api::Response> CorsPolicy::Preflight(const api::Request& request) const {
  if (request.method != "OPTIONS" || request.Header("Access-Control-Request-Method").empty()) {
    return std::nullopt;
  }
  std::string_view origin = request.Header("Origin");
  if (!Allows(origin)) return std::nullopt;
  api::Response r;
  r.status = 204;
  r.headers = ResponseHeaders(origin);
  r.headers.emplace_back("Access-Control-Allow-Methods", "GET, HEAD, POST, PUT, PATCH, DELETE");
  r.headers.emplace_back("Access-Control-Allow-Headers", "Authorization, Content-Type");
  r.headers.emplace_back("Access-Control-Max-Age", "600");
  return r;
}

std::optional<std::string> HttpsRedirectLocation(std::optional<std::string_view> host_header,
                                                 std::string_view fallback_host,
                                                 std::string_view target, std::string* error) {
  std::string_view host = host_header ? *host_header : fallback_host;
  if (!ParseHostPort(host)) {
    *error = "the Host header '" + std::string(host.substr(0, 256)) +
             "' is not a host name or address with an optional port";
    return std::nullopt;
  }
  if (target.empty() || target.front() != '/') {
    *error = "the request target must be a path starting with '/'";
    return std::nullopt;
  }
  return "https://" + std::string(host) + std::string(target);
}

}  // namespace campos::server
