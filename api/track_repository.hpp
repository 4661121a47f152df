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

#include "engine/status.hpp"

namespace campos::api {

inline constexpr int kMaxTrackPageSize = 1000;
inline constexpr int kDefaultTrackPageSize = 100;

// A stored track, without its points.
struct TrackSummary {
  std::int64_t id = 0;                 // the world track id
  std::int64_t start_ms = 0;           // first stored point
  std::optional<std::int64_t> end_ms;  // empty while the track is live
  std::int64_t last_ms = 0;            // last stored point
  std::int64_t points = 0;             // number of stored points
  std::vector<std::int64_t> cameras;   // every camera that saw it, ascending
  std::array<double, 4> bbox{};        // min_x, min_y, max_x, max_y of its points, metres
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

inline bool TrackQuery::IsValid(std::string* error) const {
  if (limit < 1 || limit > kMaxTrackPageSize) {
    *error = "limit must be between 1 and " + std::to_string(kMaxTrackPageSize);
    return false;
  }
  if (from_ms && to_ms && *from_ms > *to_ms) {
    *error = "from must not be after to";
    return false;
  }
  if (bbox) {
    const auto& b = *bbox;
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
  }
  if (cursor && !DecodeTrackCursor(*cursor)) {
    *error = "cursor is not one this server gave; pass the next_cursor of a previous page";
    return false;
  }
  return true;
}

}  // namespace campos::api
