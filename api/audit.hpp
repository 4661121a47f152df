// The audit log: every mutating request (POST, PUT, PATCH, DELETE), allowed or not, as one entry
// with who sent it (role, client address), what (method, path, a redacted summary of the body)
// and how it ended (status, and the problem's detail when it failed). Api::Handle appends them;
// GET /api/v1/audit (operator only) answers them. The summary never holds a secret: camera
// passwords are masked and fields named like a secret are dropped (RedactedSummary).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "engine/status.hpp"

namespace campos::api {

struct AuditEntry {
  std::int64_t id = 0;    // given by the log, increasing
  std::int64_t t_ms = 0;  // Unix ms, when the answer was made
  std::string role;       // "none", "viewer" or "operator" (api/auth.hpp RoleName)
  std::string client;     // the peer's address, "" when the transport does not say
  std::string method;
  std::string target;  // path and query, tokens redacted (RedactTokens)
  int status = 0;
  std::string detail;   // the problem's detail when status >= 400, else ""
  std::string summary;  // RedactedSummary of the body
};

struct AuditQuery {
  std::optional<std::int64_t> from_ms;  // t_ms >= from
  std::optional<std::int64_t> to_ms;    // t_ms <= to
  std::int64_t after_id = 0;            // the cursor: entries with a larger id
  int limit = 100;
};

// Implementations must be thread-safe.
class AuditLog {
 public:
  virtual ~AuditLog() = default;
  // Keeps `entry` (its id is ignored).
  virtual engine::Status Append(const AuditEntry& entry) = 0;
  // The entries in the window after the cursor, by increasing id, at most limit + 1 (one more
  // says that there is a next page).
  virtual engine::Result<std::vector<AuditEntry>> Query(const AuditQuery& query) const = 0;
};

// At most this many bytes of summary are kept; a longer one ends with "…".
inline constexpr std::size_t kAuditSummaryBytes = 512;

// The body of a mutating request, as the audit log keeps it: a JSON body compacted, with every
// string that holds URL credentials masked (scheme://user:***@host), and the values of fields
// named token, password, secret or key (any case, as a part of the name) replaced by "***"; a body
// that is not JSON is summarised by its size only. Cut at kAuditSummaryBytes.
std::string RedactedSummary(std::string_view body);

}  // namespace campos::api
