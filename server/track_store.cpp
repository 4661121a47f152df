#include "server/track_store.hpp"

#include <algorithm>
#include <charconv>
#include <limits>

#include "server/track_sql.hpp"

namespace campos::server {

using api::TrackDetail;
using api::TrackPage;
using api::TrackQuery;
using api::TrackSample;
using api::TrackSummary;
using engine::Result;
using engine::Status;
using track_sql::Stmt;

namespace {

constexpr const char* kSummaryColumns =
    "t.id, t.start_ms, t.end_ms, t.last_ms, t.points, t.min_x, t.min_y, t.max_x, t.max_y,"
    " (SELECT group_concat(c.camera_id) FROM track_cameras c WHERE c.track_id = t.id)";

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

TrackSummary ReadSummary(const Stmt& row) {
  TrackSummary t;
  t.id = row.Int(0);
  t.start_ms = row.Int(1);
  t.end_ms = row.OptionalInt(2);
  t.last_ms = row.Int(3);
  t.points = row.Int(4);
  t.bbox = {row.Double(5), row.Double(6), row.Double(7), row.Double(8)};
  t.cameras = ParseIds(row.Text(9));
  return t;
}

}  // namespace

Result<TrackPage> SqliteTrackStore::List(const TrackQuery& query) {
  std::string error;
  if (!query.IsValid(&error)) return engine::InvalidArgument(error);
  const std::int64_t after = query.cursor ? *api::DecodeTrackCursor(*query.cursor) : 0;

  // Only the filters present go into the statement, so that SQLite can plan each shape well.
  std::string sql = std::string("SELECT ") + kSummaryColumns + " FROM tracks t WHERE t.id > ?1";
  if (query.from_ms) sql += " AND max(coalesce(t.end_ms, t.last_ms), t.last_ms) >= ?2";
  if (query.to_ms) sql += " AND t.start_ms <= ?3";
  if (query.camera) {
    sql +=
        " AND EXISTS (SELECT 1 FROM track_cameras c WHERE c.track_id = t.id"
        " AND c.camera_id = ?4)";
  }
  if (query.bbox) {
    // The stored box prunes; a point inside the query box (and the window) decides.
    sql +=
        " AND t.max_x >= ?5 AND t.min_x <= ?7 AND t.max_y >= ?6 AND t.min_y <= ?8"
        " AND EXISTS (SELECT 1 FROM track_points p WHERE p.track_id = t.id"
        " AND p.x BETWEEN ?5 AND ?7 AND p.y BETWEEN ?6 AND ?8";
    if (query.from_ms) sql += " AND p.t_ms >= ?2";
    if (query.to_ms) sql += " AND p.t_ms <= ?3";
    sql += ")";
  }
  sql += " ORDER BY t.id LIMIT ?9";

  std::lock_guard lock(*mutex_);
  auto stmt = Stmt::Prepare(db_, sql);
  if (!stmt.ok()) return stmt.status();
  stmt->Bind(1, after);
  if (query.from_ms) stmt->Bind(2, *query.from_ms);
  if (query.to_ms) stmt->Bind(3, *query.to_ms);
  if (query.camera) stmt->Bind(4, *query.camera);
  if (query.bbox) {
    for (int i = 0; i < 4; ++i) stmt->Bind(5 + i, (*query.bbox)[static_cast<std::size_t>(i)]);
  }
  // One more than asked says whether another page follows.
  stmt->Bind(9, static_cast<std::int64_t>(query.limit) + 1);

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

Result<TrackDetail> SqliteTrackStore::Get(std::int64_t id, std::optional<std::int64_t> from_ms,
                                          std::optional<std::int64_t> to_ms, int max_points) {
  if (max_points < 1) return engine::InvalidArgument("max_points must be at least 1");
  std::lock_guard lock(*mutex_);
  auto track = Stmt::Prepare(
      db_, std::string("SELECT ") + kSummaryColumns + " FROM tracks t WHERE t.id = ?1");
  if (!track.ok()) return track.status();
  track->Bind(1, id);
  Result<bool> found = track->Step();
  if (!found.ok()) return found.status();
  if (!*found) return engine::NotFound("no track with id " + std::to_string(id));

  TrackDetail detail;
  detail.track = ReadSummary(*track);
  auto points =
      Stmt::Prepare(db_,
                    "SELECT t_ms, x, y, cov_xx, cov_xy, cov_yy, height, cameras FROM track_points"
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
    TrackSample s;
    s.time_ms = points->Int(0);
    s.x_m = points->Double(1);
    s.y_m = points->Double(2);
    s.cov_xx = points->Double(3);
    s.cov_xy = points->Double(4);
    s.cov_yy = points->Double(5);
    s.height_m = points->OptionalDouble(6);
    s.cameras = ParseIds(points->Text(7));
    detail.points.push_back(std::move(s));
  }
  return detail;
}

}  // namespace campos::server
