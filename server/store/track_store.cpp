#include "server/store/track_store.hpp"

#include <algorithm>
#include <charconv>
#include <limits>

namespace campos::server::store {

using api::TrackDetail;
using api::TrackPage;
using api::TrackQuery;
using api::TrackSample;
using api::TrackSummary;
using engine::Result;
using engine::Status;

namespace {

constexpr const char* kSummaryColumns =
    "t.id, t.start_ms, t.end_ms, t.last_ms, t.points, t.min_x, t.min_y, t.max_x, t.max_y,"
    " (SELECT group_concat(c.camera_id) FROM track_cameras c WHERE c.track_id = t.id), t.class";

// "1,3" -> {1, 3}, ascending. Text that is not ours yields what parses.
std::vector<std::int64_t> ParseIds(const std::string& text) {
  std::vector<std::int64_t> ids;
  const char* p = text.data();
  const char* end = p + text.size();
  while (p < end) {
    std::int64_t id = 0;
    auto [next, ec] = std::from_chars(p, end, id);
    if (ec == std::errc()) ids.push_back(id);
    p = std::find(next, end, ',');
    if (p < end) ++p;
  }
  std::sort(ids.begin(), ids.end());
  return ids;
}

TrackSummary ReadSummary(const Statement& row) {
  return {
      .id = row.ColumnInt(0),
      .start_ms = row.ColumnInt(1),
      .end_ms = row.ColumnOptionalInt(2),
      .last_ms = row.ColumnInt(3),
      .points = row.ColumnInt(4),
      .cameras = ParseIds(row.ColumnText(9)),
      .bbox = {row.ColumnDouble(5), row.ColumnDouble(6), row.ColumnDouble(7), row.ColumnDouble(8)},
      // (the column's CHECK admits only ClassName's names)
      .cls = engine::ParseClass(row.ColumnText(10)).value_or(engine::ObjectClass::kUnknown)};
}

// The statement that selects the tracks of a list or of a points query: only the filters
// present go into it, so that SQLite can plan each shape well. Parameters: ?1 the first id (with
// `inclusive`, else the id to start after), ?2 from, ?3 to, ?4 camera, ?5-?8 the box, ?9 the limit,
// ?10 on the class names, one each.
std::string SelectTracksSql(const std::optional<std::int64_t>& from_ms,
                            const std::optional<std::int64_t>& to_ms,
                            const std::optional<std::array<double, 4>>& bbox,
                            const std::optional<std::int64_t>& camera,
                            const std::optional<api::ClassFilter>& classes, bool inclusive) {
  std::string sql = std::string("SELECT ") + kSummaryColumns + " FROM tracks t WHERE t.id " +
                    (inclusive ? ">=" : ">") + " ?1";
  if (from_ms) sql += " AND max(coalesce(t.end_ms, t.last_ms), t.last_ms) >= ?2";
  if (to_ms) sql += " AND t.start_ms <= ?3";
  if (camera) {
    sql +=
        " AND EXISTS (SELECT 1 FROM track_cameras c WHERE c.track_id = t.id"
        " AND c.camera_id = ?4)";
  }
  if (classes) {
    sql += " AND t.class IN (";
    for (std::size_t i = 0; i < classes->size(); ++i) {
      sql += (i ? ", ?" : "?") + std::to_string(10 + i);
    }
    sql += ")";
  }
  if (bbox) {
    // The stored box prunes; a point inside the query box (and the window) decides.
    sql +=
        " AND t.max_x >= ?5 AND t.min_x <= ?7 AND t.max_y >= ?6 AND t.min_y <= ?8"
        " AND EXISTS (SELECT 1 FROM track_points p WHERE p.track_id = t.id"
        " AND p.x BETWEEN ?5 AND ?7 AND p.y BETWEEN ?6 AND ?8";
    if (from_ms) sql += " AND p.t_ms >= ?2";
    if (to_ms) sql += " AND p.t_ms <= ?3";
    sql += ")";
  }
  sql += " ORDER BY t.id LIMIT ?9";
  return sql;
}

void BindTrackFilters(Statement* stmt, std::int64_t first_id,
                      const std::optional<std::int64_t>& from_ms,
                      const std::optional<std::int64_t>& to_ms,
                      const std::optional<std::array<double, 4>>& bbox,
                      const std::optional<std::int64_t>& camera,
                      const std::optional<api::ClassFilter>& classes, std::int64_t limit) {
  stmt->Bind(1, first_id);
  if (classes) {
    for (std::size_t i = 0; i < classes->size(); ++i) {
      stmt->Bind(static_cast<int>(10 + i), engine::ClassName((*classes)[i]));
    }
  }
  if (from_ms) stmt->Bind(2, *from_ms);
  if (to_ms) stmt->Bind(3, *to_ms);
  if (camera) stmt->Bind(4, *camera);
  if (bbox) {
    for (int i = 0; i < 4; ++i) stmt->Bind(5 + i, (*bbox)[static_cast<std::size_t>(i)]);
  }
  stmt->Bind(9, limit);
}

constexpr const char* kPointColumns = "t_ms, x, y, cov_xx, cov_xy, cov_yy, height, cameras";

TrackSample ReadSample(const Statement& row) {
  return {.time_ms = row.ColumnInt(0),
          .x_m = row.ColumnDouble(1),
          .y_m = row.ColumnDouble(2),
          .cov_xx = row.ColumnDouble(3),
          .cov_xy = row.ColumnDouble(4),
          .cov_yy = row.ColumnDouble(5),
          .height_m = row.ColumnOptionalDouble(6),
          .cameras = ParseIds(row.ColumnText(7))};
}

// Collects a points page: at most `limit` points; the point after them says that another page
// follows. Add returns false once the page is full.
class PageBuilder {
 public:
  explicit PageBuilder(int limit) : limit_(limit) {}
  bool Add(const TrackSummary& track, TrackSample sample) {
    if (page_.points == limit_) {
      more_ = true;
      return false;
    }
    if (page_.tracks.empty() || page_.tracks.back().track.id != track.id) {
      page_.tracks.push_back({track, {}});
    }
    page_.tracks.back().points.push_back(std::move(sample));
    ++page_.points;
    return true;
  }
  bool full() const { return more_; }
  api::PointsPage Finish() && {
    if (more_) {
      const api::TrackPoints& last = page_.tracks.back();
      page_.next_cursor = api::EncodePointsCursor({last.track.id, last.points.back().time_ms});
    }
    return std::move(page_);
  }

 private:
  std::int64_t limit_;
  bool more_ = false;
  api::PointsPage page_;
};

// A track's rows per bucket above which the bucket's first row is found by a seek of the
// primary key (track_id, t_ms) rather than by reading every row: a seek costs about as much as
// reading a few rows.
constexpr double kSeekRowsPerBucket = 8;

// Reads the points of one track after another into a points page: for each, every row in the
// window (decimated to the first of each bucket and the last), or, when the track has many rows
// per bucket, one seek per bucket. The statements are the query's forward and backward reads.
struct TrackPointsReader {
  std::int64_t from, to, step;
  const std::optional<api::PointsCursor>& cursor;
  Statement* forward;
  Statement* backward;
  PageBuilder* page;

  Status Read(const TrackSummary& track) {
    // Where this track starts: after the cursor's point when the page before ended inside it.
    const bool resumed = cursor && cursor->track_id == track.id;
    const std::int64_t lo = resumed ? std::max(from, cursor->time_ms + 1) : from;
    if (lo > to) return Status::Ok();
    if (step == 0 ||
        static_cast<double>(track.points) * static_cast<double>(step) <
            kSeekRowsPerBucket * static_cast<double>(track.last_ms - track.start_ms + 1)) {
      return ReadEveryRow(track, lo, resumed);
    }
    return SeekBuckets(track, lo, resumed);
  }

  // Keeps the first row of each bucket and the last row.
  Status ReadEveryRow(const TrackSummary& track, std::int64_t lo, bool resumed) {
    forward->Reset().Bind(1, track.id).Bind(2, lo).Bind(3, to).Bind(4, std::int64_t{-1});
    std::optional<std::int64_t> bucket;  // of the row before
    if (resumed && step > 0) bucket = api::DecimationBucket(cursor->time_ms, from, step);
    std::optional<TrackSample> pending;  // a row not first in its bucket: kept if it is last
    while (true) {
      Result<bool> r = forward->Step();
      if (!r.ok()) return r.status();
      if (!*r) break;
      pending.reset();
      TrackSample s = ReadSample(*forward);
      std::int64_t b = step > 0 ? api::DecimationBucket(s.time_ms, from, step) : 0;
      if (step == 0 || !bucket || b != *bucket) {
        if (!page->Add(track, std::move(s))) break;
      } else {
        pending = std::move(s);
      }
      bucket = b;
    }
    if (pending && !page->full()) page->Add(track, std::move(*pending));
    return Status::Ok();
  }

  // The last row of the window first, then the first row of each bucket.
  Status SeekBuckets(const TrackSummary& track, std::int64_t lo, bool resumed) {
    backward->Reset().Bind(1, track.id).Bind(2, lo).Bind(3, to);
    Result<bool> has_last = backward->Step();
    if (!has_last.ok()) return has_last.status();
    if (!*has_last) return Status::Ok();
    TrackSample last = ReadSample(*backward);
    std::int64_t t =
        resumed ? from + (api::DecimationBucket(cursor->time_ms, from, step) + 1) * step : from;
    bool last_added = false;
    while (t <= last.time_ms) {
      forward->Reset().Bind(1, track.id).Bind(2, t).Bind(3, last.time_ms).Bind(4, std::int64_t{1});
      Result<bool> r = forward->Step();
      if (!r.ok()) return r.status();
      if (!*r) break;
      TrackSample s = ReadSample(*forward);
      last_added = s.time_ms == last.time_ms;
      t = from + (api::DecimationBucket(s.time_ms, from, step) + 1) * step;
      if (!page->Add(track, std::move(s))) break;
    }
    if (!last_added && !page->full()) page->Add(track, std::move(last));
    return Status::Ok();
  }
};

}  // namespace

Result<TrackPage> SqliteTrackStore::List(const TrackQuery& query) {
  std::string error;
  if (!query.IsValid(&error)) return engine::InvalidArgument(error);
  const std::int64_t after = query.cursor ? *api::DecodeTrackCursor(*query.cursor) : 0;

  MutexLock lock(mutex_);
  auto stmt = db_->Prepare(
      SelectTracksSql(query.from_ms, query.to_ms, query.bbox, query.camera, query.classes, false));
  if (!stmt.ok()) return stmt.status();
  // One more than asked says whether another page follows.
  BindTrackFilters(&*stmt, after, query.from_ms, query.to_ms, query.bbox, query.camera,
                   query.classes, static_cast<std::int64_t>(query.limit) + 1);

  TrackPage page;
  while (true) {
    Result<bool> row = stmt->Step();
    if (!row.ok()) return row.status();
    if (!*row) break;
    if (page.tracks.size() == static_cast<std::size_t>(query.limit)) {
      page.next_cursor = api::EncodeTrackCursor(page.tracks.back().id);
      break;
    }
    page.tracks.push_back(ReadSummary(*stmt));
  }
  return page;
}

Result<api::PointsPage> SqliteTrackStore::Points(const api::PointsQuery& query) {
  std::string error;
  if (!query.IsValid(&error)) return engine::InvalidArgument(error);
  std::optional<api::PointsCursor> cursor;
  if (query.cursor) cursor = api::DecodePointsCursor(*query.cursor);
  const std::int64_t from = query.from_ms, to = query.to_ms, step = query.step_ms;

  MutexLock lock(mutex_);
  // The first track whose span can reach `from`: the smallest id with last_ms or end_ms at or
  // after it (two index ranges, tracks_by_last and tracks_by_end: about the tracks of the window
  // and after it), so that a recent window does not walk every older track by id. (INDEXED BY:
  // left alone, SQLite answers min(id) by walking the primary key from the oldest track.)
  auto first = db_->Prepare(
      "SELECT min(id) FROM (SELECT min(id) AS id FROM tracks INDEXED BY"
      " tracks_by_last WHERE last_ms >= ?1 UNION ALL SELECT min(id) FROM"
      " tracks INDEXED BY tracks_by_end WHERE end_ms >= ?1)");
  if (!first.ok()) return first.status();
  first->Bind(1, from);
  Result<bool> has_first = first->Step();
  if (!has_first.ok()) return has_first.status();
  if (first->ColumnIsNull(0)) return api::PointsPage{};  // no track reaches the window
  const std::int64_t first_id = std::max(first->ColumnInt(0), cursor ? cursor->track_id : 0);
  auto tracks =
      db_->Prepare(SelectTracksSql(from, to, query.bbox, query.camera, query.classes, true));
  if (!tracks.ok()) return tracks.status();
  BindTrackFilters(&*tracks, first_id, from, to, query.bbox, query.camera, query.classes,
                   -1);  // (a negative LIMIT: no limit; the page stops reading when full)
  // Rows of one track from ?2 to ?3 by time, at most ?4 of them; and its last row in a window.
  auto forward = db_->Prepare(std::string("SELECT ") + kPointColumns +
                              " FROM track_points WHERE track_id = ?1 AND t_ms >= ?2"
                              " AND t_ms <= ?3 ORDER BY t_ms LIMIT ?4");
  if (!forward.ok()) return forward.status();
  auto backward = db_->Prepare(std::string("SELECT ") + kPointColumns +
                               " FROM track_points WHERE track_id = ?1 AND t_ms >= ?2"
                               " AND t_ms <= ?3 ORDER BY t_ms DESC LIMIT 1");
  if (!backward.ok()) return backward.status();

  PageBuilder page(query.limit);
  TrackPointsReader reader{from, to, step, cursor, &*forward, &*backward, &page};
  while (!page.full()) {
    Result<bool> row = tracks->Step();
    if (!row.ok()) return row.status();
    if (!*row) break;
    if (Status s = reader.Read(ReadSummary(*tracks)); !s.ok()) return s;
  }
  return std::move(page).Finish();
}

Result<TrackDetail> SqliteTrackStore::Get(std::int64_t id, std::optional<std::int64_t> from_ms,
                                          std::optional<std::int64_t> to_ms, int max_points) {
  if (max_points < 1) return engine::InvalidArgument("max_points must be at least 1");
  MutexLock lock(mutex_);
  auto track =
      db_->Prepare(std::string("SELECT ") + kSummaryColumns + " FROM tracks t WHERE t.id = ?1");
  if (!track.ok()) return track.status();
  track->Bind(1, id);
  Result<bool> found = track->Step();
  if (!found.ok()) return found.status();
  if (!*found) return engine::NotFound("no track with id " + std::to_string(id));

  TrackDetail detail;
  detail.track = ReadSummary(*track);
  auto points =
      db_->Prepare(std::string("SELECT ") + kPointColumns +
                   " FROM track_points"
                   " WHERE track_id = ?1 AND t_ms >= ?2 AND t_ms <= ?3 ORDER BY t_ms LIMIT ?4");
  if (!points.ok()) return points.status();
  points->Bind(1, id)
      .Bind(2, from_ms.value_or(std::numeric_limits<std::int64_t>::min()))
      .Bind(3, to_ms.value_or(std::numeric_limits<std::int64_t>::max()))
      .Bind(4, static_cast<std::int64_t>(max_points) + 1);
  while (true) {
    Result<bool> row = points->Step();
    if (!row.ok()) return row.status();
    if (!*row) break;
    if (detail.points.size() == static_cast<std::size_t>(max_points)) {
      detail.truncated = true;
      break;
    }
    detail.points.push_back(ReadSample(*points));
  }
  return detail;
}

}  // namespace campos::server::store
