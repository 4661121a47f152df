-- What a stored track is (engine/object_class.hpp's names: api/track_repository.hpp,
-- TrackSummary::cls), one per track: the class of its latest point that had one. A class is kept
-- per track, not per point: a track's class settles within its first detections (the tracker
-- votes), the API filters and the dashboard colours whole tracks, and a column on every point
-- would grow the largest table for a value that almost never changes. 'unknown' (the motion
-- detector cannot tell) never replaces a known class (server/store/track_writer.cpp). Tracks
-- stored before this migration read as 'unknown'.
ALTER TABLE tracks ADD COLUMN class TEXT NOT NULL DEFAULT 'unknown'
  CHECK (class IN ('unknown', 'person', 'bicycle', 'car', 'motorcycle', 'bus', 'truck'));
