// The API's error model: RFC 9457 problem details, served as application/problem+json.
// Every error answer of the API is built here, so that they all look alike:
//   {"type": "urn:campos:problem:invalid-field", "title": "Invalid field", "status": 400,
//    "detail": "name must not be empty", "field": "/name", "errors": [{"field", "detail"}...]}
// `field` is a JSON pointer (RFC 6901) into the request body; `errors` lists every fault found.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "api/http.hpp"
#include "engine/status.hpp"

namespace campos::api {

inline constexpr std::string_view kProblemJson = "application/problem+json";
inline constexpr std::string_view kJson = "application/json";

struct FieldError {
  std::string field;   // JSON pointer: "/name", "" for the whole body
  std::string detail;  // what is wrong, in words a person can act on
};

enum class ProblemKind {
  kMalformedJson,     // 400
  kInvalidField,      // 400
  kBadRequest,        // 400, anything else about the request
  kUnauthorized,      // 401
  kForbidden,         // 403: a token whose role may not do this
  kNotFound,          // 404
  kMethodNotAllowed,  // 405
  kConflict,          // 409
  kPayloadTooLarge,   // 413
  kUnsupportedMedia,  // 415
  kTooManyRequests,   // 429
  kHeaderTooLarge,    // 431
  kInternal,          // 500
  kUnavailable,       // 503
};

// The HTTP status, the `type` URI and the `title` of a kind.
int ProblemStatus(ProblemKind kind);
std::string ProblemType(ProblemKind kind);
std::string_view ProblemTitle(ProblemKind kind);

// A problem+json response. With field errors, `field` names the first and `errors` lists all.
Response Problem(ProblemKind kind, std::string detail, std::vector<FieldError> errors = {});

// The problem that answers a failed engine Status (not_found -> 404, already_exists -> 409, ...).
Response ProblemFromStatus(const engine::Status& status);

}  // namespace campos::api
