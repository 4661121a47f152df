// Who a request is: the roles of the API and the tokens that carry them. Two tokens at most, one
// per role: the operator's (--api-token) may do everything, the viewer's (--viewer-token) every
// read (the API's GETs, the stream, the snapshots and the live MJPEG). With no token configured the
// service is open and every client is an operator, which serve warns about beyond loopback.
// Tokens can be replaced while the service runs (SIGHUP re-reads their files): TokenStore holds
// the current pair, and each request is checked against one snapshot of it.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <string_view>

#include "api/http.hpp"
#include "engine/thread_annotations.hpp"

namespace campos::api {

enum class Role {
  kNone,      // no token, or a wrong one, on a service that has tokens
  kViewer,    // reads only
  kOperator,  // everything
};

// "none", "viewer", "operator": as the audit log and GET /api/v1/session say them.
std::string_view RoleName(Role role);

// Who may call a route. The OpenAPI document says the same in each operation's "x-role" (a test
// holds them together), from which its "security" and its 401 and 403 answers are written.
enum class Access {
  kOpen,      // anyone, token or not: /healthz, /readyz
  kViewer,    // the viewer's or the operator's token: every read
  kOperator,  // the operator's token: every write, and the audit log
  // kViewer, with the token also taken as ?token=: what a browser opens without headers (an
  // <img> of the live MJPEG, a WebSocket).
  kViewerOrQuery,
};

// The tokens of a service. Empty strings: no such token.
struct Tokens {
  std::string operator_token;
  std::string viewer_token;

  bool any() const { return !operator_token.empty() || !viewer_token.empty(); }
  // Why this pair cannot serve: a token with a space or a control character, a viewer token
  // without an operator token (writes would need nothing), or the same token for both roles.
  // Nothing when it can.
  std::optional<std::string> Problem() const;
};

// The role `request` has on a service with `tokens`: the operator's when no token is configured;
// else the role whose token it carries as "Authorization: Bearer <token>", or as ?token= when
// `query_allowed`. Both tokens are compared, each in constant time (api/http.hpp TokenMatches),
// so that the answer's time does not say which one nearly matched.
Role RoleOf(const Request& request, const Tokens& tokens, bool query_allowed);

// Whether a role may call a route of `access`.
bool Allows(Access access, Role role);

// The refusal when `role` may not call a route of `access`: 401 (with WWW-Authenticate) for no
// token or a wrong one, 403 for a viewer on an operator's route. Nothing when allowed.
std::optional<Response> Refusal(const Request& request, Access access, Role role);

// The current tokens, replaceable while requests are served. Thread-safe.
class TokenStore {
 public:
  explicit TokenStore(Tokens tokens = {});
  // Callers checked tokens.Problem() first.
  void Replace(Tokens tokens);
  std::shared_ptr<const Tokens> Current() const;

 private:
  mutable Mutex mutex_;
  std::shared_ptr<const Tokens> tokens_ GUARDED_BY(mutex_);
};

}  // namespace campos::api
