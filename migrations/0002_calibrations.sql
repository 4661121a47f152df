-- A camera's calibrations, versioned: every upload or applied solve adds a version (1, 2, ... per
-- camera); the history is kept and at most one version per camera is active. Deleting a camera
-- deletes its calibrations (the connection runs with PRAGMA foreign_keys=ON).
CREATE TABLE calibrations (
  id            INTEGER PRIMARY KEY AUTOINCREMENT,
  camera_id     INTEGER NOT NULL REFERENCES cameras(id) ON DELETE CASCADE,
  version       INTEGER NOT NULL CHECK (version >= 1),
  calibration   TEXT    NOT NULL,  -- api/calibration_json.hpp's format
  method        TEXT    NOT NULL,  -- "upload", "points", "vanishing", ...
  quality       TEXT,              -- JSON: the solver's summary and quality report; NULL if none
  active        INTEGER NOT NULL DEFAULT 0 CHECK (active IN (0, 1)),
  created_at_ms INTEGER NOT NULL,
  UNIQUE (camera_id, version)
);

-- At most one active calibration per camera.
CREATE UNIQUE INDEX calibrations_one_active ON calibrations (camera_id) WHERE active = 1;
