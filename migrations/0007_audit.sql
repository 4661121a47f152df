-- The audit log (api/audit.hpp): one row per mutating request, allowed or not. Read by time
-- window and id (GET /api/v1/audit); the oldest rows beyond the store's limit are deleted.
CREATE TABLE audit (
  id INTEGER PRIMARY KEY,
  t_ms INTEGER NOT NULL,
  role TEXT NOT NULL,
  client TEXT NOT NULL,
  method TEXT NOT NULL,
  target TEXT NOT NULL,
  status INTEGER NOT NULL,
  detail TEXT NOT NULL,
  summary TEXT NOT NULL
);
CREATE INDEX audit_by_time ON audit (t_ms, id);
