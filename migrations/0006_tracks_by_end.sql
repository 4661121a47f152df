-- The bulk points query (GET /api/v1/tracks/points) starts at the first track whose span reaches
-- the window's start: the smallest id with last_ms >= from (tracks_by_last) or end_ms >= from
-- (this index), so that a window at the end of a long history does not read every older track.
CREATE INDEX tracks_by_end ON tracks (end_ms);
