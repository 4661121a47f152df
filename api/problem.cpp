#include "api/problem.hpp"

#include <nlohmann/json.hpp>

namespace campos::api {

int ProblemStatus(ProblemKind kind) {
  switch (kind) {
    case ProblemKind::kMalformedJson:
    case ProblemKind::kInvalidField:
    case ProblemKind::kBadRequest:
      return 400;
    case ProblemKind::kUnauthorized:
      return 401;
    case ProblemKind::kNotFound:
      return 404;
    case ProblemKind::kMethodNotAllowed:
      return 405;
    case ProblemKind::kConflict:
      return 409;
    case ProblemKind::kPayloadTooLarge:
      return 413;
    case ProblemKind::kUnsupportedMedia:
      return 415;
    case ProblemKind::kHeaderTooLarge:
      return 431;
    case ProblemKind::kInternal:
      return 500;
    case ProblemKind::kUnavailable:
      return 503;
  }
  return 500;
}

namespace {

std::string_view Slug(ProblemKind kind) {
  switch (kind) {
    case ProblemKind::kMalformedJson:
      return "malformed-json";
    case ProblemKind::kInvalidField:
      return "invalid-field";
    case ProblemKind::kBadRequest:
      return "bad-request";
    case ProblemKind::kUnauthorized:
      return "unauthorized";
    case ProblemKind::kNotFound:
      return "not-found";
    case ProblemKind::kMethodNotAllowed:
      return "method-not-allowed";
    case ProblemKind::kConflict:
      return "conflict";
    case ProblemKind::kPayloadTooLarge:
      return "payload-too-large";
    case ProblemKind::kUnsupportedMedia:
      return "unsupported-media-type";
    case ProblemKind::kHeaderTooLarge:
      return "header-too-large";
    case ProblemKind::kInternal:
      return "internal";
    case ProblemKind::kUnavailable:
      return "unavailable";
  }
  return "internal";
}

}  // namespace

std::string ProblemType(ProblemKind kind) {
  return "urn:campos:problem:" + std::string(Slug(kind));
}

std::string_view ProblemTitle(ProblemKind kind) {
  switch (kind) {
    case ProblemKind::kMalformedJson:
      return "Malformed JSON";
    case ProblemKind::kInvalidField:
      return "Invalid field";
    case ProblemKind::kBadRequest:
      return "Bad request";
    case ProblemKind::kUnauthorized:
      return "Unauthorized";
    case ProblemKind::kNotFound:
      return "Not found";
    case ProblemKind::kMethodNotAllowed:
      return "Method not allowed";
    case ProblemKind::kConflict:
      return "Conflict";
    case ProblemKind::kPayloadTooLarge:
      return "Payload too large";
    case ProblemKind::kUnsupportedMedia:
      return "Unsupported media type";
    case ProblemKind::kHeaderTooLarge:
      return "Request header fields too large";
    case ProblemKind::kInternal:
      return "Internal error";
    case ProblemKind::kUnavailable:
      return "Service unavailable";
  }
  return "Internal error";
}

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
