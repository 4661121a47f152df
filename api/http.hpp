// Transport-neutral HTTP request and response: what the server's Beast layer hands to the API and
// gets back. Keeping Beast out of api/ lets the API be tested without sockets (OSRM's split).
#pragma once

#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace campos::api {

struct Request {
  std::string method;  // upper case: "GET", "POST", ...
  std::string target;  // origin form, with the query: "/api/v1/cameras?limit=10"
  std::vector<std::pair<std::string, std::string>> headers;  // as received
  std::string body;

  // The first header of that name (case-insensitive), or "" when absent.
  std::string_view Header(std::string_view name) const;
};

struct Response {
  int status = 200;
  std::string content_type;  // empty: no body
  std::string body;
  std::vector<std::pair<std::string, std::string>> headers;  // extra headers (Location, Allow, ...)
};

// ASCII case-insensitive comparison, for header names and media types.
bool EqualsIgnoreCase(std::string_view a, std::string_view b);

// True when `offered` is the secret `token`. Its time depends on the token's length only, never
// on where the two first differ or on how long the offered one is, so that a client cannot find
// the token a byte at a time by timing the answers.
bool TokenMatches(std::string_view offered, std::string_view token);

// `target` with the value of every `token` query parameter replaced by "redacted": what may be
// written to a log (the stream takes the API token as ?token=).
std::string RedactTokens(std::string_view target);

// True when an Authorization header value is "Bearer <token>" (the scheme in any case).
bool BearerMatches(std::string_view authorization, std::string_view token);

}  // namespace campos::api
