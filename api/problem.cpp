#include "api/problem.hpp"

#include <iterator>

#include <nlohmann/json.hpp>

namespace campos::api {

namespace {

struct ProblemInfo {
  ProblemKind kind;
  int status;
  std::string_view slug;  // the end of the `type` URI
  std::string_view title;
};

// One row per kind, in the order of the enum.
constexpr ProblemInfo kProblems[] = {
    {ProblemKind::kMalformedJson, 400, "malformed-json", "Malformed JSON"},
    {ProblemKind::kInvalidField, 400, "invalid-field", "Invalid field"},
    {ProblemKind::kBadRequest, 400, "bad-request", "Bad request"},
    {ProblemKind::kUnauthorized, 401, "unauthorized", "Unauthorized"},
    {ProblemKind::kForbidden, 403, "forbidden", "Forbidden"},
    {ProblemKind::kNotFound, 404, "not-found", "Not found"},
    {ProblemKind::kMethodNotAllowed, 405, "method-not-allowed", "Method not allowed"},
    {ProblemKind::kConflict, 409, "conflict", "Conflict"},
    {ProblemKind::kPayloadTooLarge, 413, "payload-too-large", "Payload too large"},
    {ProblemKind::kUnsupportedMedia, 415, "unsupported-media-type", "Unsupported media type"},
    {ProblemKind::kTooManyRequests, 429, "too-many-requests", "Too many requests"},
    {ProblemKind::kHeaderTooLarge, 431, "header-too-large", "Request header fields too large"},
    {ProblemKind::kInternal, 500, "internal", "Internal error"},
    {ProblemKind::kUnavailable, 503, "unavailable", "Service unavailable"},
};

constexpr bool TableMatchesEnum() {
  for (std::size_t i = 0; i < std::size(kProblems); ++i) {
    if (static_cast<std::size_t>(kProblems[i].kind) != i) return false;
  }
  return true;
}
static_assert(TableMatchesEnum() &&
                  std::size(kProblems) == static_cast<std::size_t>(ProblemKind::kUnavailable) + 1,
              "kProblems must list every ProblemKind in enum order");

const ProblemInfo& Info(ProblemKind kind) { return kProblems[static_cast<std::size_t>(kind)]; }

}  // namespace

int ProblemStatus(ProblemKind kind) { return Info(kind).status; }

std::string ProblemType(ProblemKind kind) {
  return "urn:campos:problem:" + std::string(Info(kind).slug);
}

std::string_view ProblemTitle(ProblemKind kind) { return Info(kind).title; }

Response Problem(ProblemKind kind, std::string detail, std::vector<FieldError> errors) {
  nlohmann::ordered_json body = {
      {"type", ProblemType(kind)},
      {"title", ProblemTitle(kind)},
      {"status", ProblemStatus(kind)},
      {"detail", detail},
  };
  if (!errors.empty()) {
    body["field"] = errors.front().field;
    nlohmann::ordered_json list = nlohmann::ordered_json::array();
    for (const FieldError& e : errors) list.push_back({{"field", e.field}, {"detail", e.detail}});
    body["errors"] = std::move(list);
  }
  Response response;
  response.status = ProblemStatus(kind);
  response.content_type = std::string(kProblemJson);
  // `replace`: a detail quoting the client's invalid UTF-8 must not make the error answer fail.
  response.body = body.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  return response;
}

Response ProblemFromStatus(const engine::Status& status) {
  using engine::StatusCode;
  switch (status.code()) {
    case StatusCode::kInvalidArgument:
    case StatusCode::kOutOfRange:
      return Problem(ProblemKind::kInvalidField, status.message());
    case StatusCode::kNotFound:
      return Problem(ProblemKind::kNotFound, status.message());
    case StatusCode::kAlreadyExists:
    case StatusCode::kFailedPrecondition:
      return Problem(ProblemKind::kConflict, status.message());
    case StatusCode::kUnavailable:
    case StatusCode::kResourceExhausted:
      return Problem(ProblemKind::kUnavailable, status.message());
    case StatusCode::kOk:
    case StatusCode::kDataLoss:
    case StatusCode::kInternal:
      break;
  }
  return Problem(ProblemKind::kInternal, status.message());
}

}  // namespace campos::api
