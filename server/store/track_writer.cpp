#include "server/store/track_writer.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>

namespace campos::server::store {

using engine::Result;
using engine::Status;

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

// `column` set to `aggregate` over the track's points that are left, or kept when none is left.
std::string FromPointsLeft(const std::string& column, const std::string& aggregate) {
  return " " + column + " = coalesce((SELECT " + aggregate +
         " FROM track_points p WHERE p.track_id = tracks.id), " + column + ")";
}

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

// What one batch adds to one track's row.
struct TrackWriter::TrackDelta {
  std::int64_t start_ms = 0, last_ms = 0;
  double min_x = 0, min_y = 0, max_x = 0, max_y = 0;
  std::int64_t inserted = 0;
  std::set<std::int64_t> cameras;
  // The class of the latest inserted point that has one, and that point's time; kUnknown when
  // none has (the stored class then stays).
  engine::ObjectClass cls = engine::ObjectClass::kUnknown;
  std::int64_t cls_ms = 0;

  // Widens the delta by a point that was inserted.
  void Add(const TrackPoint& p) {
    if (inserted++ == 0) {
      start_ms = last_ms = p.time_ms;
      min_x = max_x = p.x_m;
      min_y = max_y = p.y_m;
    } else {
      start_ms = std::min(start_ms, p.time_ms);
      last_ms = std::max(last_ms, p.time_ms);
      min_x = std::min(min_x, p.x_m);
      max_x = std::max(max_x, p.x_m);
      min_y = std::min(min_y, p.y_m);
      max_y = std::max(max_y, p.y_m);
    }
    cameras.insert(p.cameras.begin(), p.cameras.end());
    if (p.cls != engine::ObjectClass::kUnknown &&
        (cls == engine::ObjectClass::kUnknown || p.time_ms >= cls_ms)) {
      cls = p.cls;
      cls_ms = p.time_ms;
    }
  }
};

// The writer's prepared statements, reused for every batch; indexed by Sql.
class TrackWriter::Statements {
 public:
  enum Sql {
    kCreateTrack,
    kGrowTrack,
    kInsertPoint,
    kInsertCamera,
    kEndTrack,
    kExpirePoints,
    kRefreshTracks,
    kDeleteEmpty,
    kCount
  };

  static Result<std::unique_ptr<Statements>> Prepare(Database* db) {
    const std::string sql[kCount] = {
        // kCreateTrack
        "INSERT INTO tracks (id, start_ms, last_ms, points, min_x, min_y, max_x, max_y)"
        " VALUES (?1, ?2, ?2, 0, ?3, ?4, ?3, ?4) ON CONFLICT (id) DO NOTHING",
        // kGrowTrack
        "UPDATE tracks SET"
        " start_ms = min(start_ms, ?2), last_ms = max(last_ms, ?3),"
        " min_x = min(min_x, ?4), min_y = min(min_y, ?5),"
        " max_x = max(max_x, ?6), max_y = max(max_y, ?7), points = points + ?8,"
        " class = coalesce(?9, class)"
        " WHERE id = ?1",
        // kInsertPoint
        "INSERT INTO track_points (track_id, t_ms, x, y, cov_xx, cov_xy, cov_yy, height, cameras)"
        " VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9) ON CONFLICT DO NOTHING",
        // kInsertCamera
        "INSERT OR IGNORE INTO track_cameras (track_id, camera_id) VALUES (?1, ?2)",
        // kEndTrack
        "UPDATE tracks SET end_ms = ?2 WHERE id = ?1",
        // kExpirePoints
        "DELETE FROM track_points WHERE (track_id, t_ms) IN"
        " (SELECT track_id, t_ms FROM track_points WHERE t_ms < ?1 ORDER BY t_ms LIMIT ?2)",
        // kRefreshTracks: tracks that had points expire get their counts, start and box from what
        // is left.
        "UPDATE tracks SET"
        " points = (SELECT count(*) FROM track_points p WHERE p.track_id = tracks.id)," +
            FromPointsLeft("start_ms", "min(t_ms)") + "," + FromPointsLeft("min_x", "min(x)") +
            "," + FromPointsLeft("min_y", "min(y)") + "," + FromPointsLeft("max_x", "max(x)") +
            "," + FromPointsLeft("max_y", "max(y)") + " WHERE start_ms < ?1",
        // kDeleteEmpty
        "DELETE FROM tracks WHERE start_ms < ?1 AND points = 0",
    };
    auto statements = std::unique_ptr<Statements>(new Statements);
    for (const std::string& text : sql) {
      auto statement = db->Prepare(text);
      if (!statement.ok()) return statement.status();
      statements->statements_.push_back(std::move(statement).value());
    }
    return statements;
  }

  Statement& operator[](Sql sql) { return statements_[static_cast<std::size_t>(sql)]; }

 private:
  Statements() = default;
  std::vector<Statement> statements_;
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
  MutexLock lock(&mutex_);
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
  wake_.NotifyOne();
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
  MutexLock lock(&mutex_);
  if (finished_) return;
  const std::uint64_t target = submitted_;
  const std::uint64_t failures = failures_;
  ++flush_waiters_;
  wake_.NotifyOne();
  while (committed_ < target && failures_ <= failures && !finished_) done_.Wait(lock);
  --flush_waiters_;
}

void TrackWriter::Stop() {
  std::call_once(stop_once_, [this] {
    {
      MutexLock lock(&mutex_);
      stopping_ = true;
      wake_.NotifyOne();
    }
    thread_.join();
  });
}

void TrackWriter::RunOnConnection(const std::function<void(Database*)>& fn) {
  MutexLock lock(&mutex_);
  // One task at a time.
  while (task_ != nullptr && !finished_) done_.Wait(lock);
  if (finished_) return;
  task_ = &fn;
  const std::uint64_t ticket = tasks_done_ + 1;
  wake_.NotifyOne();
  while (tasks_done_ < ticket && !finished_) done_.Wait(lock);
}

TrackWriterStats TrackWriter::Stats() const {
  MutexLock lock(&mutex_);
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
  Statement& create = s[Statements::kCreateTrack];
  Statement& insert = s[Statements::kInsertPoint];
  // Each track's row must exist before its points (their foreign key); a new one starts as its
  // first point in this batch (which is then inserted: a new track has no point to repeat).
  std::map<std::int64_t, TrackDelta> deltas;
  for (const TrackPoint& p : points) {
    if (!deltas.try_emplace(p.track_id).second) continue;
    create.Reset().Bind(1, p.track_id).Bind(2, p.time_ms).Bind(3, p.x_m).Bind(4, p.y_m);
    if (Status st = create.Run(); !st.ok()) return st;
  }
  for (const TrackPoint& p : points) {
    insert.Reset()
        .BindAll(p.track_id, p.time_ms, p.x_m, p.y_m, p.cov_xx, p.cov_xy, p.cov_yy)
        .Bind(9, JoinIds(p.cameras));
    if (!std::isnan(p.height_m)) insert.Bind(8, p.height_m);  // else NULL: unknown
    if (Status st = insert.Run(); !st.ok()) return st;
    // 0 when this track already has a point at this millisecond (a repeat is ignored): it
    // changes neither the count nor the box.
    if (db_->Changes() == 0) continue;
    ++*inserted;
    deltas[p.track_id].Add(p);
  }
  for (const auto& [id, d] : deltas) {
    if (Status st = GrowTrack(id, d); !st.ok()) return st;
  }
  Statement& end = s[Statements::kEndTrack];
  for (const TrackEnd& e : ends) {
    end.Reset().Bind(1, e.track_id).Bind(2, e.time_ms);
    if (Status st = end.Run(); !st.ok()) return st;
  }
  return tx.Commit();
}

Status TrackWriter::GrowTrack(std::int64_t id, const TrackDelta& d) {
  Statements& s = *statements_;
  if (d.inserted > 0) {
    Statement& grow = s[Statements::kGrowTrack];
    grow.Reset().BindAll(id, d.start_ms, d.last_ms, d.min_x, d.min_y, d.max_x, d.max_y, d.inserted);
    // NULL (the stored class stays) unless the batch has a point with a class.
    if (d.cls != engine::ObjectClass::kUnknown) grow.Bind(9, engine::ClassName(d.cls));
    if (Status st = grow.Run(); !st.ok()) return st;
  }
  Statement& camera = s[Statements::kInsertCamera];
  for (std::int64_t c : d.cameras) {
    camera.Reset().Bind(1, id).Bind(2, c);
    if (Status st = camera.Run(); !st.ok()) return st;
  }
  return Status::Ok();
}

Status TrackWriter::RetentionChunk(long* deleted, bool* more) {
  *deleted = 0;
  *more = false;
  auto cutoff = SystemNowMs() - static_cast<std::int64_t>(options_.retention_days * kMsPerDay);
  Transaction tx(db_.get());
  if (!tx.begin_status().ok()) return tx.begin_status();
  Statements& s = *statements_;
  Statement& expire = s[Statements::kExpirePoints];
  expire.Reset().Bind(1, cutoff).Bind(2, std::int64_t{kRetentionChunk});
  if (Status st = expire.Run(); !st.ok()) return st;
  int gone = db_->Changes();
  if (gone > 0) {
    for (Statements::Sql sql : {Statements::kRefreshTracks, Statements::kDeleteEmpty}) {
      s[sql].Reset().Bind(1, cutoff);
      if (Status st = s[sql].Run(); !st.ok()) return st;
    }
  }
  if (Status st = tx.Commit(); !st.ok()) return st;
  *deleted = gone;
  *more = gone == kRetentionChunk;
  return Status::Ok();
}

// The writer thread: NextWork decides under the lock, the work runs without it, and a Finish
// records its outcome under the lock again.
void TrackWriter::Run() {
  Schedule schedule;
  schedule.next_retention = Clock::now();  // once at start, then every interval
  while (true) {
    Work work = NextWork(&schedule);
    if (work.kind == Work::kStop) break;
    if (work.kind == Work::kTask) {
      (*work.task)(db_.get());
      FinishTask();
    } else if (work.kind == Work::kBatch) {
      long inserted = 0;
      const auto started = Clock::now();
      Status status = WriteBatch(work.points, work.ends, &inserted);
      const double ms = std::chrono::duration<double, std::milli>(Clock::now() - started).count();
      if (!FinishBatch(&work, status, inserted, ms, &schedule)) break;
    } else {
      long deleted = 0;
      bool more = false;
      Status status = RetentionChunk(&deleted, &more);
      FinishRetention(status, deleted, more, &schedule);
    }
  }
  MutexLock lock(&mutex_);
  finished_ = true;
  done_.NotifyAll();
}

TrackWriter::Work TrackWriter::NextWork(Schedule* schedule) {
  const bool retention = options_.retention_days > 0;
  MutexLock lock(&mutex_);
  while (true) {
    if (task_ != nullptr) return Work(Work::kTask, task_);

    const Clock::time_point now = Clock::now();
    const bool have = !points_.empty() || !ends_.empty();
    if (!have) {
      committed_ = submitted_;  // nothing left: every Submit so far is written or dropped
      done_.NotifyAll();
      if (stopping_) return Work(Work::kStop);
    }
    // A Flush hurries a batch, but not a retry: a failing disk gets retry_delay between tries.
    const bool urgent = stopping_ || (flush_waiters_ > 0 && !schedule->failing);
    // After a failure the kept points are overdue: the retry comes after retry_delay.
    const Clock::time_point batch_at =
        schedule->failing ? schedule->retry_at : first_queued_ + options_.max_batch_delay;

    if (have && (urgent || now >= batch_at)) {
      Work work(Work::kBatch);
      work.points.assign(std::make_move_iterator(points_.begin()),
                         std::make_move_iterator(points_.end()));
      points_.clear();
      work.ends = std::move(ends_);
      ends_.clear();
      work.taken = submitted_;
      return work;
    }
    if (retention && !stopping_ && (schedule->retention_more || now >= schedule->next_retention)) {
      return Work(Work::kRetention);
    }

    Clock::time_point wake_at = Clock::time_point::max();
    if (have) wake_at = batch_at;
    if (retention) wake_at = std::min(wake_at, schedule->next_retention);
    if (wake_at == Clock::time_point::max()) {
      wake_.Wait(lock);
    } else {
      wake_.WaitUntil(lock, wake_at);
    }
  }
}

void TrackWriter::FinishTask() {
  MutexLock lock(&mutex_);
  task_ = nullptr;
  ++tasks_done_;
  done_.NotifyAll();
}

bool TrackWriter::FinishBatch(Work* work, const Status& status, long inserted, double ms,
                              Schedule* schedule) {
  MutexLock lock(&mutex_);
  if (status.ok()) {
    schedule->failing = false;
    ++stats_.batches;
    stats_.points_written += inserted;
    stats_.last_error.clear();
    RecordLatencyLocked(ms);
    committed_ = std::max(committed_, work->taken);
    // Items that arrived during the write start their own delay now.
    if (!points_.empty() || !ends_.empty()) first_queued_ = Clock::now();
    done_.NotifyAll();
    return true;
  }
  schedule->failing = true;
  ++failures_;
  ++stats_.write_errors;
  stats_.last_error = status.message();
  schedule->retry_at = Clock::now() + options_.retry_delay;
  if (logger_ != nullptr) {
    logger_->Error("track_write_failed", {{"error", status.message()},
                                          {"points", work->points.size()},
                                          {"ends", work->ends.size()},
                                          {"retry_ms", options_.retry_delay.count()}});
  }
  if (stopping_) {
    // The last chance has gone: say what is lost rather than hang the shutdown.
    if (logger_ != nullptr) {
      logger_->Error("track_points_lost_at_stop",
                     {{"points", work->points.size() + points_.size()}});
    }
    points_.clear();
    ends_.clear();
    committed_ = submitted_;
    done_.NotifyAll();
    return false;
  }
  // Back at the front, oldest first; the bound then drops the oldest.
  points_.insert(points_.begin(), std::make_move_iterator(work->points.begin()),
                 std::make_move_iterator(work->points.end()));
  ends_.insert(ends_.begin(), work->ends.begin(), work->ends.end());
  DropOldestLocked();
  first_queued_ = Clock::now();
  done_.NotifyAll();
  return true;
}

void TrackWriter::FinishRetention(const Status& status, long deleted, bool more,
                                  Schedule* schedule) {
  MutexLock lock(&mutex_);
  if (status.ok()) {
    stats_.points_deleted_by_retention += deleted;
    schedule->retention_more = more;
    if (deleted > 0 && logger_ != nullptr) {
      logger_->Debug("track_retention", {{"points_deleted", deleted}});
    }
  } else {
    schedule->retention_more = false;
    stats_.last_error = status.message();
    if (logger_ != nullptr) {
      logger_->Warn("track_retention_failed", {{"error", status.message()}});
    }
  }
  if (!schedule->retention_more)
    schedule->next_retention = Clock::now() + options_.retention_interval;
}

}  // namespace campos::server::store
