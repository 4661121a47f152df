#include "api/auth.hpp"

#include <utility>

#include "api/problem.hpp"

namespace campos::api {
namespace {

std::optional<std::string> TokenProblem(std::string_view token, std::string_view what) {
  for (char c : token) {
    auto u = static_cast<unsigned char>(c);
    if (u <= 0x20 || u >= 0x7f) {
      return std::string(what) + " must be printable ASCII without spaces";
    }
  }
  return std::nullopt;
}

}  // namespace

std::string_view RoleName(Role role) {
  switch (role) {
    case Role::kViewer:
      return "viewer";
    case Role::kOperator:
      return "operator";
    case Role::kNone:
      break;
  }
  return "none";
}

std::optional<std::string> Tokens::Problem() const {
  if (auto p = TokenProblem(operator_token, "the API token")) return p;
  if (auto p = TokenProblem(viewer_token, "the viewer token")) return p;
  if (!viewer_token.empty() && operator_token.empty()) {
    return "a viewer token needs an API (operator) token too: without one every client could "
           "write";
  }
  if (!viewer_token.empty() && viewer_token == operator_token) {
    return "the viewer token must differ from the API (operator) token";
  }
  return std::nullopt;
}

Role RoleOf(const Request& request, const Tokens& tokens, bool query_allowed) {
  if (!tokens.any()) return Role::kOperator;
  const std::string_view header = request.Header("Authorization");
  std::optional<std::string> query = query_allowed ? TargetToken(request.target) : std::nullopt;
  // Both comparisons run whatever the first says.
  bool as_operator = BearerMatches(header, tokens.operator_token);
  bool as_viewer = !tokens.viewer_token.empty() && BearerMatches(header, tokens.viewer_token);
  if (query) {
    as_operator = TokenMatches(*query, tokens.operator_token) || as_operator;
    as_viewer =
        (!tokens.viewer_token.empty() && TokenMatches(*query, tokens.viewer_token)) || as_viewer;
  }
  if (as_operator && !tokens.operator_token.empty()) return Role::kOperator;
  if (as_viewer) return Role::kViewer;
  return Role::kNone;
}

bool Allows(Access access, Role role) {
  switch (access) {
    case Access::kOpen:
      return true;
    case Access::kViewer:
    case Access::kViewerOrQuery:
      return role != Role::kNone;
    case Access::kOperator:
      return role == Role::kOperator;
  }
  return false;
}

std::optional<Response> Refusal(const Request& request, Access access, Role role) {
  if (Allows(access, role)) return std::nullopt;
  if (role == Role::kViewer) {
    return Problem(ProblemKind::kForbidden,
                   "the viewer's token may only read; this request needs the operator's token");
  }
  const bool in_query = access == Access::kViewerOrQuery;
  const bool offered = !request.Header("Authorization").empty() ||
                       (in_query && TargetToken(request.target).has_value());
  Response r = Problem(ProblemKind::kUnauthorized,
                       offered    ? "the token is wrong"
                       : in_query ? "this request needs a token: ?token=<token> or Authorization: "
                                    "Bearer <token>"
                                  : "this request needs a token: Authorization: Bearer <token>");
  r.headers.emplace_back("WWW-Authenticate", "Bearer realm=\"campos\"");
  return r;
}

TokenStore::TokenStore(Tokens tokens)
    : tokens_(std::make_shared<const Tokens>(std::move(tokens))) {}

void TokenStore::Replace(Tokens tokens) {
  auto next = std::make_shared<const Tokens>(std::move(tokens));
  MutexLock lock(&mutex_);
  tokens_ = std::move(next);
}

std::shared_ptr<const Tokens> TokenStore::Current() const {
  MutexLock lock(&mutex_);
  return tokens_;
}

}  // namespace campos::api
