// Transport-neutral HTTP request and response: what the server's Beast layer hands to the API and
// gets back. Keeping Beast out of api/ lets the API be tested without sockets (OSRM's split).
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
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
  std::string client;  // the peer's address ("127.0.0.1"), for the audit log; "" when unknown

  // The first header of that name (case-insensitive), or "" when absent.
  std::string_view Header(std::string_view name) const;
};

// A body sent in parts for as long as the client stays: a live picture as
// multipart/x-mixed-replace (RFC 2046 5.1, as browsers read it in an <img>). The transport asks
// for a part parts_per_second() times a second, on the ticks of one clock shared by every client
// (a tick at each multiple of 1 / parts_per_second), so that clients at the same rate ask at the
// same moments and share what the source made for that moment. It skips ticks when the client
// is over its bandwidth or a write is still in flight, and then does not ask. Used by one
// transport strand at a time; the source behind it must be thread-safe.
class PartStream {
 public:
  // Written as head, body, tail. The body is shared by every client sent the same part.
  struct Part {
    std::string head;
    std::shared_ptr<const std::string> body;
    std::string tail;
  };
  enum class Poll { kPart, kNothingNew, kEnd };

  virtual ~PartStream() = default;
  virtual double parts_per_second() const = 0;
  // kPart fills `part`; kNothingNew: nothing since the last part (ask at the next tick); kEnd:
  // the source is gone (a deleted camera): the body ends.
  virtual Poll Next(Part* part) = 0;
};

struct Response {
  int status = 200;
  std::string content_type;  // empty: no body
  std::string body;
  std::vector<std::pair<std::string, std::string>> headers;  // extra headers (Location, Allow, ...)
  // When set (200 only), the body is this stream, after `body` (which may be empty), sent
  // without a Content-Length until the client leaves or the stream ends; the connection then
  // closes. A HEAD request gets the header only.
  std::shared_ptr<PartStream> stream;
};

// ASCII case-insensitive comparison, for header names and media types.
bool EqualsIgnoreCase(std::string_view a, std::string_view b);

// True when `offered` is the secret `token`. Its time depends on the token's length only, never
// on where the two first differ or on how long the offered one is, so that a client cannot find
// the token a byte at a time by timing the answers.
bool TokenMatches(std::string_view offered, std::string_view token);

// Query strings. Every resource reads its query through SplitQuery and PercentDecode, so that
// one rule holds everywhere: the one of application/x-www-form-urlencoded (the WHATWG URL
// standard), which is what browsers send: '+' is a space and %XX the byte XX. A plus sign itself
// is sent as %2B (encodeURIComponent and URLSearchParams both do so).

// One name=value pair of a query string, as sent: still percent-encoded.
struct QueryParam {
  std::string_view name;
  std::string_view value;  // "" when the pair has no '='
  bool has_value = false;  // the pair has a '=' ("a=" has one, a bare "a" not)
};

// The query string of a target: what follows its first '?', without a fragment; "" when none.
std::string_view QueryOf(std::string_view target);

// The '&'-separated pairs of `query` (without its '?'), in order; empty pairs ("a=1&&b=2") are
// left out. Nothing is decoded.
std::vector<QueryParam> SplitQuery(std::string_view query);

// A query's name or value decoded by the rule above; nothing when an escape is malformed ("%",
// "%4", "%zz").
std::optional<std::string> PercentDecode(std::string_view text);

// `target` with the value of every `token` query parameter replaced by "redacted": what may be
// written to a log (the stream takes the API token as ?token=). The rest stays as sent.
std::string RedactTokens(std::string_view target);

// The value of the target's first well-formed `token` query parameter, percent-decoded; nothing
// when there is none. For what a browser opens without headers (an <img> of the live MJPEG, a
// WebSocket).
std::optional<std::string> TargetToken(std::string_view target);

// Ids in paths and queries (cameras, tracks, calibration versions): positive 63-bit integers in
// decimal digits; anything else names nothing.
std::optional<std::int64_t> ParseId(std::string_view text);

// True when an Authorization header value is "Bearer <token>" (the scheme in any case).
bool BearerMatches(std::string_view authorization, std::string_view token);

}  // namespace campos::api
