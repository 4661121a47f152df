-- World tracks and their points, written by the service's single track writer
-- (server/track_writer.cpp) and read by the REST API (server/track_store.cpp).
--
-- A track's id is the world track id the live service gives; the service numbers new tracks after
-- the largest id stored, so ids are unique across restarts (no AUTOINCREMENT: the id is ours).
-- Coordinates are metres in the site's world frame; times are Unix milliseconds, UTC.
CREATE TABLE tracks (
  id       INTEGER PRIMARY KEY,
  start_ms INTEGER NOT NULL,             -- time of the first point stored
  end_ms   INTEGER,                      -- when the track ended; NULL while it is live
  last_ms  INTEGER NOT NULL,             -- time of the last point stored
  points   INTEGER NOT NULL DEFAULT 0,   -- number of rows in track_points
  min_x    REAL    NOT NULL,             -- bounding box of the points, for region queries
  min_y    REAL    NOT NULL,
  max_x    REAL    NOT NULL,
  max_y    REAL    NOT NULL,
  CHECK (last_ms >= start_ms AND min_x <= max_x AND min_y <= max_y)
);
-- Time-window queries: tracks that started before the window's end and lasted past its start.
CREATE INDEX tracks_by_start ON tracks (start_ms);
CREATE INDEX tracks_by_last ON tracks (last_ms);

-- The cameras that saw a track. Deleting a track deletes these rows; deleting a camera does not
-- (no foreign key to cameras): a deleted camera's history stays.
CREATE TABLE track_cameras (
  track_id  INTEGER NOT NULL REFERENCES tracks (id) ON DELETE CASCADE,
  camera_id INTEGER NOT NULL,
  PRIMARY KEY (track_id, camera_id)
) WITHOUT ROWID;
CREATE INDEX track_cameras_by_camera ON track_cameras (camera_id, track_id);

-- One row per position of a track. (track_id, t_ms) is the key: a batch written twice (a retry
-- after an unclear failure) cannot store a point twice.
CREATE TABLE track_points (
  track_id INTEGER NOT NULL REFERENCES tracks (id) ON DELETE CASCADE,
  t_ms     INTEGER NOT NULL,
  x        REAL    NOT NULL,             -- metres, world frame
  y        REAL    NOT NULL,
  cov_xx   REAL    NOT NULL,             -- position covariance, m^2
  cov_xy   REAL    NOT NULL,
  cov_yy   REAL    NOT NULL,
  height   REAL,                         -- metres; NULL when unknown
  cameras  TEXT    NOT NULL DEFAULT '',  -- ids of the cameras behind this position: "1,3"
  PRIMARY KEY (track_id, t_ms)
) WITHOUT ROWID;
-- Time-window queries over all tracks and retention by age.
CREATE INDEX track_points_by_time ON track_points (t_ms);
