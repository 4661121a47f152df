#include "server/store/track_writer.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include "server/store/track_sql.hpp"

namespace campos::server {

using engine::Result;
using engine::Status;
using track_sql::Stmt;

namespace {

// Points deleted per retention transaction: small enough that a chunk takes milliseconds, so
// batches never wait long behind retention.
constexpr int kRetentionChunk = 2000;
constexpr double kMsPerDay = 86'400'000.0;

std::int64_t SystemNowMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

std::string JoinIds(const std::vector<std::int64_t>& ids) {
  std::string out;
  for (std::int64_t id : ids) {
    if (!out.empty()) out += ',';
    out += std::to_string(id);
  }
  return out;
}

bool IsValidPoint(const TrackPoint& p) {
  return p.track_id > 0 && std::isfinite(p.x_m) && std::isfinite(p.y_m) &&
         std::isfinite(p.cov_xx) && std::isfinite(p.cov_xy) && std::isfinite(p.cov_yy) &&
         !std::isinf(p.height_m);
}

// What one batch adds to one track's row.
struct TrackDelta {
  std::int64_t start_ms = 0, last_ms = 0;
  double min_x = 0, min_y = 0, max_x = 0, max_y = 0;
  std::int64_t inserted = 0;
  std::set<std::int64_t> cameras;
};

}  // namespace

bool TrackWriterOptions::IsValid(std::string* error) const {
  if (max_batch_delay.count() <= 0) {
    *error = "max_batch_delay must be positive";
    return false;
  }
  if (max_queue_points < 1) {
    *error = "max_queue_points must be at least 1";
    return false;
  }
  if (!(retention_days >= 0) || !std::isfinite(retention_days)) {
    *error = "retention_days must be a finite number >= 0 (0 keeps points forever)";
    return false;
  }
  if (retention_interval.count() <= 0) {
    *error = "retention_interval must be positive";
    return false;
  }
  if (retry_delay.count() <= 0) {
    *error = "retry_delay must be positive";
    return false;
  }
  return true;
}

// The writer's prepared statements, reused for every batch.
class TrackWriter::Statements {
 public:
  static Result<std::unique_ptr<Statements>> Prepare(Database* db) {
    auto create = Stmt::Prepare(
        db,
        "INSERT INTO tracks (id, start_ms, last_ms, points, min_x, min_y, max_x, max_y)"
        " VALUES (?1, ?2, ?2, 0, ?3, ?4, ?3, ?4) ON CONFLICT (id) DO NOTHING");
    if (!create.ok()) return create.status();
    auto grow =
        Stmt::Prepare(db,
                      "UPDATE tracks SET"
                      " start_ms = min(start_ms, ?2), last_ms = max(last_ms, ?3),"
                      " min_x = min(min_x, ?4), min_y = min(min_y, ?5),"
                      " max_x = max(max_x, ?6), max_y = max(max_y, ?7), points = points + ?8"
                      " WHERE id = ?1");
    if (!grow.ok()) return grow.status();
    auto point = Stmt::Prepare(
        db,
        "INSERT INTO track_points (track_id, t_ms, x, y, cov_xx, cov_xy, cov_yy, height, cameras)"
        " VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9) ON CONFLICT DO NOTHING");
    if (!point.ok()) return point.status();
    auto camera = Stmt::Prepare(
        db, "INSERT OR IGNORE INTO track_cameras (track_id, camera_id) VALUES (?1, ?2)");
    if (!camera.ok()) return camera.status();
    auto end = Stmt::Prepare(db, "UPDATE tracks SET end_ms = ?2 WHERE id = ?1");
    if (!end.ok()) return end.status();
    auto expire = Stmt::Prepare(
        db,
        "DELETE FROM track_points WHERE (track_id, t_ms) IN"
        " (SELECT track_id, t_ms FROM track_points WHERE t_ms < ?1 ORDER BY t_ms LIMIT ?2)");
    if (!expire.ok()) return expire.status();
    // Tracks that had points expire get their counts, start and box from what is left.
    auto refresh = Stmt::Prepare(
        db,
        "UPDATE tracks SET"
        " points = (SELECT count(*) FROM track_points p WHERE p.track_id = tracks.id),"
        " start_ms = coalesce((SELECT min(t_ms) FROM track_points p"
        "                      WHERE p.track_id = tracks.id), start_ms),"
        " min_x = coalesce((SELECT min(x) FROM track_points p WHERE p.track_id = tracks.id), "
        "min_x),"
        " min_y = coalesce((SELECT min(y) FROM track_points p WHERE p.track_id = tracks.id), "
        "min_y),"
        " max_x = coalesce((SELECT max(x) FROM track_points p WHERE p.track_id = tracks.id), "
        "max_x),"
        " max_y = coalesce((SELECT max(y) FROM track_points p WHERE p.track_id = tracks.id), max_y)"
        " WHERE start_ms < ?1");
    if (!refresh.ok()) return refresh.status();
    auto empty = Stmt::Prepare(db, "DELETE FROM tracks WHERE start_ms < ?1 AND points = 0");
    if (!empty.ok()) return empty.status();
    return std::unique_ptr<Statements>(
        new Statements{std::move(create).value(), std::move(point).value(), std::move(grow).value(),
                       std::move(camera).value(), std::move(end).value(), std::move(expire).value(),
                       std::move(refresh).value(), std::move(empty).value()});
  }

  Stmt create_track;
  Stmt insert_point;
  Stmt grow_track;
  Stmt insert_camera;
  Stmt end_track;
  Stmt expire_points;
  Stmt refresh_tracks;
  Stmt delete_empty;
};

Result<std::unique_ptr<TrackWriter>> TrackWriter::Open(const std::string& db_path,
                                                       TrackWriterOptions options,
                                                       const Logger* logger) {
  std::string error;
  if (!options.IsValid(&error)) return engine::InvalidArgument("track writer: " + error);
  auto db = Database::Open(db_path, Database::Options{.busy_timeout_ms = 5000, .create = false});
  if (!db.ok()) return db.status();
  auto statements = Statements::Prepare(db->get());
  if (!statements.ok()) {
    return engine::FailedPrecondition(
        "cannot write tracks to '" + db_path +
        "' (is the database migrated?): " + statements.status().message());
  }
  return std::unique_ptr<TrackWriter>(new TrackWriter(
      std::move(db).value(), std::move(statements).value(), std::move(options), logger));
}

TrackWriter::TrackWriter(std::unique_ptr<Database> db, std::unique_ptr<Statements> statements,
                         TrackWriterOptions options, const Logger* logger)
    : db_(std::move(db)),
      statements_(std::move(statements)),
      options_(std::move(options)),
      logger_(logger) {
  latencies_.reserve(kLatencyWindow);
  thread_ = std::thread([this] { Run(); });
}

TrackWriter::~TrackWriter() { Stop(); }

void TrackWriter::Submit(std::vector<TrackPoint> points, std::vector<TrackEnd> ends) {
  std::lock_guard lock(mutex_);
  if (stopping_) return;
  if (points_.empty() && ends_.empty()) first_queued_ = Clock::now();
  for (TrackPoint& p : points) {
    if (IsValidPoint(p)) {
      points_.push_back(std::move(p));
    } else {
      ++stats_.points_invalid;
    }
  }
  for (const TrackEnd& e : ends) {
    if (e.track_id > 0) ends_.push_back(e);
  }
  ++submitted_;
  DropOldestLocked();
  wake_.notify_one();
}

void TrackWriter::DropOldestLocked() {
  while (points_.size() > options_.max_queue_points) {
    points_.pop_front();
    ++stats_.points_dropped;
  }
  // Ends are tiny, but a stalled disk must not grow them without bound either.
  if (ends_.size() > options_.max_queue_points) {
    ends_.erase(ends_.begin(), ends_.begin() + static_cast<std::ptrdiff_t>(
                                                   ends_.size() - options_.max_queue_points));
  }
}

void TrackWriter::Flush() {
  std::unique_lock lock(mutex_);
  if (finished_) return;
  std::uint64_t target = submitted_;
  std::uint64_t failures = failures_;
  ++flush_waiters_;
  wake_.notify_one();
  done_.wait(lock, [&] { return committed_ >= target || failures_ > failures || finished_; });
  --flush_waiters_;
}

void TrackWriter::Stop() {
  std::call_once(stop_once_, [this] {
    {
      std::lock_guard lock(mutex_);
      stopping_ = true;
      wake_.notify_one();
    }
    thread_.join();
  });
}

void TrackWriter::RunOnConnection(const std::function<void(Database*)>& fn) {
  std::unique_lock lock(mutex_);
  // One task at a time.
  done_.wait(lock, [&] { return task_ == nullptr || finished_; });
  if (finished_) return;
  task_ = &fn;
  std::uint64_t ticket = tasks_done_ + 1;
  wake_.notify_one();
  done_.wait(lock, [&] { return tasks_done_ >= ticket || finished_; });
}

TrackWriterStats TrackWriter::Stats() const {
  std::lock_guard lock(mutex_);
  TrackWriterStats s = stats_;
  s.queue_depth = points_.size();
  if (!latencies_.empty()) {
    std::vector<double> sorted = latencies_;
    std::sort(sorted.begin(), sorted.end());
    auto at = [&](double q) {
      auto i = static_cast<std::size_t>(q * static_cast<double>(sorted.size() - 1) + 0.5);
      return sorted[std::min(i, sorted.size() - 1)];
    };
    s.p50_write_ms = at(0.50);
    s.p99_write_ms = at(0.99);
  }
  return s;
}

void TrackWriter::RecordLatencyLocked(double ms) {
  stats_.last_write_ms = ms;
  if (latencies_.size() < kLatencyWindow) {
    latencies_.push_back(ms);
  } else {
    latencies_[latency_next_] = ms;
    latency_next_ = (latency_next_ + 1) % kLatencyWindow;
  }
}

Result<std::int64_t> TrackWriter::MaxTrackId(Database* db) {
  auto stmt = db->Prepare("SELECT coalesce(max(id), 0) FROM tracks");
  if (!stmt.ok()) return stmt.status();
  auto row = stmt->Step();
  if (!row.ok()) return row.status();
  return stmt->ColumnInt(0);
}

Status TrackWriter::WriteBatch(const std::vector<TrackPoint>& points,
                               const std::vector<TrackEnd>& ends, long* inserted) {
  *inserted = 0;
  Transaction tx(db_.get());
  if (!tx.begin_status().ok()) return tx.begin_status();
  Statements& s = *statements_;
  // Each track's row must exist before its points (their foreign key); a new one starts as its
  // first point in this batch (which is then inserted: a new track has no point to repeat).
  std::map<std::int64_t, TrackDelta> deltas;
  for (const TrackPoint& p : points) {
    if (!deltas.try_emplace(p.track_id).second) continue;
    s.create_track.Reset().Bind(1, p.track_id).Bind(2, p.time_ms).Bind(3, p.x_m).Bind(4, p.y_m);
    if (Status st = s.create_track.Run(); !st.ok()) return st;
  }
  for (const TrackPoint& p : points) {
    s.insert_point.Reset()
        .Bind(1, p.track_id)
        .Bind(2, p.time_ms)
        .Bind(3, p.x_m)
        .Bind(4, p.y_m)
        .Bind(5, p.cov_xx)
        .Bind(6, p.cov_xy)
        .Bind(7, p.cov_yy)
        .BindOrNull(8, p.height_m)
        .Bind(9, JoinIds(p.cameras));
    if (Status st = s.insert_point.Run(); !st.ok()) return st;
    // 0 when this track already has a point at this millisecond (a repeat is ignored): it
    // changes neither the count nor the box.
    if (db_->Changes() == 0) continue;
    ++*inserted;
    TrackDelta& d = deltas[p.track_id];
    if (d.inserted++ == 0) {
      d.start_ms = d.last_ms = p.time_ms;
      d.min_x = d.max_x = p.x_m;
      d.min_y = d.max_y = p.y_m;
    } else {
      d.start_ms = std::min(d.start_ms, p.time_ms);
      d.last_ms = std::max(d.last_ms, p.time_ms);
      d.min_x = std::min(d.min_x, p.x_m);
      d.max_x = std::max(d.max_x, p.x_m);
      d.min_y = std::min(d.min_y, p.y_m);
      d.max_y = std::max(d.max_y, p.y_m);
    }
    d.cameras.insert(p.cameras.begin(), p.cameras.end());
  }
  for (const auto& [id, d] : deltas) {
    if (d.inserted > 0) {
      s.grow_track.Reset()
          .Bind(1, id)
          .Bind(2, d.start_ms)
          .Bind(3, d.last_ms)
          .Bind(4, d.min_x)
          .Bind(5, d.min_y)
          .Bind(6, d.max_x)
          .Bind(7, d.max_y)
          .Bind(8, d.inserted);
      if (Status st = s.grow_track.Run(); !st.ok()) return st;
    }
    for (std::int64_t camera : d.cameras) {
      s.insert_camera.Reset().Bind(1, id).Bind(2, camera);
      if (Status st = s.insert_camera.Run(); !st.ok()) return st;
    }
  }
  for (const TrackEnd& e : ends) {
    s.end_track.Reset().Bind(1, e.track_id).Bind(2, e.time_ms);
    if (Status st = s.end_track.Run(); !st.ok()) return st;
  }
  return tx.Commit();
}

Status TrackWriter::RetentionChunk(long* deleted, bool* more) {
  *deleted = 0;
  *more = false;
  auto cutoff = SystemNowMs() - static_cast<std::int64_t>(options_.retention_days * kMsPerDay);
  Transaction tx(db_.get());
  if (!tx.begin_status().ok()) return tx.begin_status();
  Statements& s = *statements_;
  s.expire_points.Reset().Bind(1, cutoff).Bind(2, std::int64_t{kRetentionChunk});
  if (Status st = s.expire_points.Run(); !st.ok()) return st;
  int gone = db_->Changes();
  if (gone > 0) {
    s.refresh_tracks.Reset().Bind(1, cutoff);
    if (Status st = s.refresh_tracks.Run(); !st.ok()) return st;
    s.delete_empty.Reset().Bind(1, cutoff);
    if (Status st = s.delete_empty.Run(); !st.ok()) return st;
  }
  if (Status st = tx.Commit(); !st.ok()) return st;
  *deleted = gone;
  *more = gone == kRetentionChunk;
  return Status::Ok();
}

void TrackWriter::Run() {
  const bool retention = options_.retention_days > 0;
  Clock::time_point next_retention = Clock::now();  // once at start, then every interval
  bool retention_more = false;
  Clock::time_point retry_at{};
  bool failing = false;  // the last attempt failed: wait retry_delay before the next

  std::unique_lock lock(mutex_);
  while (true) {
    if (task_ != nullptr) {
      const std::function<void(Database*)>* task = task_;
      lock.unlock();
      (*task)(db_.get());
      lock.lock();
      task_ = nullptr;
      ++tasks_done_;
      done_.notify_all();
      continue;
    }

    const Clock::time_point now = Clock::now();
    const bool have = !points_.empty() || !ends_.empty();
    if (!have) {
      committed_ = submitted_;  // nothing left: every Submit so far is written or dropped
      done_.notify_all();
      if (stopping_) break;
    }
    // A Flush hurries a batch, but not a retry: a failing disk gets retry_delay between tries.
    const bool urgent = stopping_ || (flush_waiters_ > 0 && !failing);
    // After a failure the kept points are overdue: the retry comes after retry_delay.
    const Clock::time_point batch_at =
        failing ? retry_at : first_queued_ + options_.max_batch_delay;

    if (have && (urgent || now >= batch_at)) {
      std::vector<TrackPoint> points(std::make_move_iterator(points_.begin()),
                                     std::make_move_iterator(points_.end()));
      points_.clear();
      std::vector<TrackEnd> ends = std::move(ends_);
      ends_.clear();
      const std::uint64_t taken = submitted_;
      lock.unlock();

      long inserted = 0;
      const auto started = Clock::now();
      Status status = WriteBatch(points, ends, &inserted);
      const double ms = std::chrono::duration<double, std::milli>(Clock::now() - started).count();

      lock.lock();
      if (status.ok()) {
        failing = false;
        ++stats_.batches;
        stats_.points_written += inserted;
        stats_.last_error.clear();
        RecordLatencyLocked(ms);
        committed_ = std::max(committed_, taken);
        // Items that arrived during the write start their own delay now.
        if (!points_.empty() || !ends_.empty()) first_queued_ = Clock::now();
      } else {
        failing = true;
        ++failures_;
        ++stats_.write_errors;
        stats_.last_error = status.message();
        retry_at = Clock::now() + options_.retry_delay;
        if (logger_ != nullptr) {
          logger_->Error("track_write_failed", {{"error", status.message()},
                                                {"points", points.size()},
                                                {"ends", ends.size()},
                                                {"retry_ms", options_.retry_delay.count()}});
        }
        if (stopping_) {
          // The last chance has gone: say what is lost rather than hang the shutdown.
          if (logger_ != nullptr) {
            logger_->Error("track_points_lost_at_stop",
                           {{"points", points.size() + points_.size()}});
          }
          points_.clear();
          ends_.clear();
          committed_ = submitted_;
          done_.notify_all();
          break;
        }
        // Back at the front, oldest first; the bound then drops the oldest.
        points_.insert(points_.begin(), std::make_move_iterator(points.begin()),
                       std::make_move_iterator(points.end()));
        ends_.insert(ends_.begin(), ends.begin(), ends.end());
        DropOldestLocked();
        first_queued_ = Clock::now();
      }
      done_.notify_all();
      continue;
    }

    if (retention && !stopping_ && (retention_more || now >= next_retention)) {
      lock.unlock();
      long deleted = 0;
      bool more = false;
      Status status = RetentionChunk(&deleted, &more);
      lock.lock();
      if (status.ok()) {
        stats_.points_deleted_by_retention += deleted;
        retention_more = more;
        if (deleted > 0 && logger_ != nullptr) {
          logger_->Debug("track_retention", {{"points_deleted", deleted}});
        }
      } else {
        retention_more = false;
        stats_.last_error = status.message();
        if (logger_ != nullptr) {
          logger_->Warn("track_retention_failed", {{"error", status.message()}});
        }
      }
      if (!retention_more) next_retention = Clock::now() + options_.retention_interval;
      continue;
    }

    Clock::time_point wake_at = Clock::time_point::max();
    if (have) wake_at = batch_at;
    if (retention) wake_at = std::min(wake_at, next_retention);
    if (wake_at == Clock::time_point::max()) {
      wake_.wait(lock);
    } else {
      wake_.wait_until(lock, wake_at);
    }
  }
  finished_ = true;
  done_.notify_all();
}

}  // namespace campos::server
