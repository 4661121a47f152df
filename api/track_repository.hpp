// Where stored world tracks are read from. The API reads tracks only through this interface; the
// server implements it on SQLite (server/track_store.hpp) and tests use an in-memory one
// (tests/support/memory_track_repository.hpp). Writing is the server's job (server/track_writer),
// so the interface only reads.
//
// Units: times are Unix milliseconds (UTC); positions are metres in the site's world frame;
// covariances m^2.
#pragma once

#include <array>
#include <charconv>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "engine/object_class.hpp"
#include "engine/status.hpp"

namespace campos::api {

inline constexpr int kMaxTrackPageSize = 1000;
inline constexpr int kDefaultTrackPageSize = 100;
// Points per page of a bulk points query (PointsQuery::limit).
inline constexpr int kMaxPointsPageSize = 100000;
inline constexpr int kDefaultPointsPageSize = 20000;

// The classes a query keeps: not empty, ascending, each once.
using ClassFilter = std::vector<engine::ObjectClass>;

// A stored track, without its points.
struct TrackSummary {
  std::int64_t id = 0;                 // the world track id
  std::int64_t start_ms = 0;           // first stored point
  std::optional<std::int64_t> end_ms;  // empty while the track is live
  std::int64_t last_ms = 0;            // last stored point
  std::int64_t points = 0;             // number of stored points
  std::vector<std::int64_t> cameras;   // every camera that saw it, ascending
  std::array<double, 4> bbox{};        // min_x, min_y, max_x, max_y of its points, metres
  // What it is: the class of its latest point that had one (a known class is never replaced by
  // kUnknown, which says only that the detector could not tell); kUnknown when none had one,
  // and for tracks stored before classes were (migrations/0008_track_class.sql).
  engine::ObjectClass cls = engine::ObjectClass::kUnknown;
};

// One stored position of a track.
struct TrackSample {
  std::int64_t time_ms = 0;
  double x_m = 0, y_m = 0;
  double cov_xx = 0, cov_xy = 0, cov_yy = 0;
  std::optional<double> height_m;     // empty when unknown
  std::vector<std::int64_t> cameras;  // the cameras behind this position
};

// Filters of a list; every filter present must hold.
struct TrackQuery {
  // The track's time span [start_ms, max(end_ms, last_ms)] overlaps [from_ms, to_ms].
  std::optional<std::int64_t> from_ms, to_ms;
  // min_x, min_y, max_x, max_y (metres): some point of the track (within the time window, when
  // one is given) lies in the box, edges included.
  std::optional<std::array<double, 4>> bbox;
  std::optional<std::int64_t> camera;  // the camera saw the track
  std::optional<ClassFilter> classes;  // the track's class is one of these
  int limit = kDefaultTrackPageSize;   // 1..kMaxTrackPageSize
  std::optional<std::string> cursor;   // from a previous TrackPage: continue after it

  // Checks the ranges (limit, from <= to, a finite box with min <= max, a well-formed cursor).
  bool IsValid(std::string* error) const;
};

struct TrackPage {
  std::vector<TrackSummary> tracks;        // ascending id
  std::optional<std::string> next_cursor;  // empty: this is the last page
};

struct TrackDetail {
  TrackSummary track;
  std::vector<TrackSample> points;  // ascending time, within the window asked for
  bool truncated = false;           // more points matched than max_points
};

// The bulk query: the points of every track of a window, decimated, a page at a time.
//
// Tracks are selected as by TrackQuery (their span overlaps [from_ms, to_ms]; bbox: some point of
// the window in the box; camera: the camera saw the track), and a selected track brings all of
// its points in the window, not only those in the box.
//
// Decimation: the window is cut into buckets of step_ms starting at from_ms (bucket k holds
// from_ms + k * step_ms <= t < from_ms + (k + 1) * step_ms). Of each track's points in the window
// the first of every bucket is kept, and so is its last point in the window (a track's start and
// end in the window always survive). So a track has at most one point per step_ms, plus its last.
// step_ms == 0 keeps every point.
//
// Order and pages: by ascending track id, each track's points by ascending time; a page holds at
// most `limit` points (a track may be cut by a page boundary: it continues first on the next page).
struct PointsQuery {
  std::int64_t from_ms = 0, to_ms = 0;  // required; from_ms <= to_ms
  std::optional<std::array<double, 4>> bbox;
  std::optional<std::int64_t> camera;
  std::optional<ClassFilter> classes;  // the track's class is one of these
  std::int64_t step_ms = 0;            // >= 0; 0: no decimation
  int limit = kDefaultPointsPageSize;  // points per page, 1..kMaxPointsPageSize
  std::optional<std::string> cursor;   // from a previous PointsPage

  // Checks the ranges (limit, step, from <= to, the box, a well-formed cursor).
  bool IsValid(std::string* error) const;
};

// One track's points in a page.
struct TrackPoints {
  TrackSummary track;
  std::vector<TrackSample> points;  // ascending time; never empty
};

struct PointsPage {
  std::vector<TrackPoints> tracks;         // ascending id
  std::int64_t points = 0;                 // points in this page
  std::optional<std::string> next_cursor;  // empty: this is the last page
};

// The bucket of time t (>= from_ms) for PointsQuery's decimation; step_ms > 0.
inline std::int64_t DecimationBucket(std::int64_t t, std::int64_t from_ms, std::int64_t step_ms) {
  return (t - from_ms) / step_ms;
}

// Implementations must be thread-safe: the HTTP server calls them from several threads.
class TrackRepository {
 public:
  virtual ~TrackRepository() = default;

  // Tracks matching `query`, by ascending id, at most query.limit of them. kInvalidArgument for an
  // invalid query (see TrackQuery::IsValid).
  virtual engine::Result<TrackPage> List(const TrackQuery& query) = 0;

  // The track and its points with from_ms <= t <= to_ms (a missing bound is open), in time order,
  // at most max_points (>= 1) of them: the earliest ones. kNotFound when there is no such track.
  virtual engine::Result<TrackDetail> Get(std::int64_t id, std::optional<std::int64_t> from_ms,
                                          std::optional<std::int64_t> to_ms, int max_points) = 0;

  // A page of the bulk points query (see PointsQuery). kInvalidArgument for an invalid query.
  virtual engine::Result<PointsPage> Points(const PointsQuery& query) = 0;
};

// The page cursor: opaque to clients ("t" then the last id of the page, in hex); both stores
// use these so that a cursor means the same thing everywhere.
inline std::string EncodeTrackCursor(std::int64_t last_id) {
  char buffer[20];
  auto [end, ec] = std::to_chars(buffer, buffer + sizeof(buffer), last_id, 16);
  (void)ec;
  return "t" + std::string(buffer, end);
}

// The id the next page starts after; empty when `cursor` is not one of ours.
inline std::optional<std::int64_t> DecodeTrackCursor(std::string_view cursor) {
  if (cursor.size() < 2 || cursor.size() > 17 || cursor.front() != 't') return std::nullopt;
  std::int64_t id = 0;
  const char* first = cursor.data() + 1;
  const char* last = cursor.data() + cursor.size();
  auto [end, ec] = std::from_chars(first, last, id, 16);
  if (ec != std::errc() || end != last || id < 0) return std::nullopt;
  return id;
}

// The points cursor: "p" then the track id and the time of the page's last point, in hex,
// separated by '.': the next page continues after that point.
struct PointsCursor {
  std::int64_t track_id = 0;
  std::int64_t time_ms = 0;
};

inline std::string EncodePointsCursor(PointsCursor c) {
  char buffer[40];
  char* p = buffer;
  *p++ = 'p';
  p = std::to_chars(p, buffer + sizeof(buffer), c.track_id, 16).ptr;
  *p++ = '.';
  p = std::to_chars(p, buffer + sizeof(buffer), c.time_ms, 16).ptr;
  return std::string(buffer, p);
}

inline std::optional<PointsCursor> DecodePointsCursor(std::string_view cursor) {
  if (cursor.size() < 4 || cursor.size() > 36 || cursor.front() != 'p') return std::nullopt;
  std::size_t dot = cursor.find('.');
  if (dot == std::string_view::npos) return std::nullopt;
  PointsCursor c;
  std::string_view id = cursor.substr(1, dot - 1), t = cursor.substr(dot + 1);
  auto a = std::from_chars(id.data(), id.data() + id.size(), c.track_id, 16);
  auto b = std::from_chars(t.data(), t.data() + t.size(), c.time_ms, 16);
  if (id.empty() || t.empty() || a.ec != std::errc() || a.ptr != id.data() + id.size() ||
      b.ec != std::errc() || b.ptr != t.data() + t.size() || c.track_id < 0) {
    return std::nullopt;
  }
  return c;
}

namespace detail {
inline bool ClassesAreValid(const ClassFilter& classes, std::string* error) {
  for (std::size_t i = 0; i < classes.size(); ++i) {
    if (static_cast<int>(classes[i]) >= engine::kObjectClassCount ||
        (i > 0 && classes[i - 1] >= classes[i])) {
      *error = "classes must be known classes, ascending, each once";
      return false;
    }
  }
  if (classes.empty()) {
    *error = "classes must not be empty (leave the filter out to keep every class)";
    return false;
  }
  return true;
}

inline bool BoxIsValid(const std::array<double, 4>& b, std::string* error) {
  for (double v : b) {
    if (!(v > -1e300 && v < 1e300)) {
      *error = "bbox must hold finite numbers";
      return false;
    }
  }
  if (b[0] > b[2] || b[1] > b[3]) {
    *error = "bbox must be min_x,min_y,max_x,max_y with min <= max";
    return false;
  }
  return true;
}
}  // namespace detail

inline bool PointsQuery::IsValid(std::string* error) const {
  if (limit < 1 || limit > kMaxPointsPageSize) {
    *error = "limit must be between 1 and " + std::to_string(kMaxPointsPageSize);
    return false;
  }
  if (from_ms > to_ms) {
    *error = "from must not be after to";
    return false;
  }
  if (step_ms < 0) {
    *error = "step_ms must not be negative";
    return false;
  }
  if (bbox && !detail::BoxIsValid(*bbox, error)) return false;
  if (classes && !detail::ClassesAreValid(*classes, error)) return false;
  if (cursor && !DecodePointsCursor(*cursor)) {
    *error = "cursor is not one this server gave; pass the next_cursor of a previous page";
    return false;
  }
  return true;
}

inline bool TrackQuery::IsValid(std::string* error) const {
  if (limit < 1 || limit > kMaxTrackPageSize) {
    *error = "limit must be between 1 and " + std::to_string(kMaxTrackPageSize);
    return false;
  }
  if (from_ms && to_ms && *from_ms > *to_ms) {
    *error = "from must not be after to";
    return false;
  }
  if (bbox && !detail::BoxIsValid(*bbox, error)) return false;
  if (classes && !detail::ClassesAreValid(*classes, error)) return false;
  if (cursor && !DecodeTrackCursor(*cursor)) {
    *error = "cursor is not one this server gave; pass the next_cursor of a previous page";
    return false;
  }
  return true;
}

}  // namespace campos::api
