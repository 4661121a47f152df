// TrackWriter: the one thread that writes world tracks and their points to SQLite (the tables of
// migrations/0003_tracks.sql, the class of 0008_track_class.sql), in batched transactions at most
// max_batch_delay apart, and that deletes points older than the retention period.
//
// Ownership and threads: the writer owns its thread and its own connection to the database file
// (WAL mode, so the readers' connection is never blocked by it, and other writers wait for it
// through the busy timeout). Submit, Flush, Stop and Stats are thread-safe.
//
// Durability: each batch is one transaction; WAL with synchronous=NORMAL keeps committed batches
// across a process crash (kill -9), so at most the batch being written is lost.
//
// Failures: a failed batch (disk full, read-only file, a locked database) is logged, counted and
// kept in the queue to be retried; the queue bound still applies, so a long outage drops the
// oldest points (counted) rather than growing memory. Nothing here throws or aborts.
#pragma once

#include <chrono>
#include <cstdint>
#include <deque>
#include <functional>
#include <limits>
#include <memory>
#include <string>
#include <thread>
#include <vector>
#include "engine/thread_annotations.hpp"

#include "engine/object_class.hpp"
#include "engine/status.hpp"
#include "engine/thread_annotations.hpp"
#include "server/log.hpp"
#include "server/store/sqlite.hpp"

namespace campos::server::store {

// One position of a world track. Metres in the world frame; Unix milliseconds.
struct TrackPoint {
  std::int64_t track_id = 0;  // > 0
  std::int64_t time_ms = 0;   // a track has at most one point per millisecond; a repeat is ignored
  double x_m = 0, y_m = 0;
  double cov_xx = 0, cov_xy = 0, cov_yy = 0;                   // m^2
  double height_m = std::numeric_limits<double>::quiet_NaN();  // NaN: unknown
  std::vector<std::int64_t> cameras;                           // cameras behind this position
  // The world track's class now (engine::fuse::WorldTrack::cls). The stored track keeps the
  // class of its latest point that has one: kUnknown never replaces a known class.
  engine::ObjectClass cls = engine::ObjectClass::kUnknown;
};

// A world track ended at time_ms. An end for a track with no stored point is ignored.
struct TrackEnd {
  std::int64_t track_id = 0;
  std::int64_t time_ms = 0;
};

struct TrackWriterOptions {
  // A point waits at most this long before its batch commits (> 0).
  std::chrono::milliseconds max_batch_delay{250};
  // Points held in memory (queued or waiting for a retry), >= 1. When full, the oldest go.
  std::size_t max_queue_points = 200000;
  // Points older than this many days are deleted, with tracks left without points. 0: keep all.
  double retention_days = 30;
  // How often retention runs (> 0); it deletes in small chunks between batches.
  std::chrono::seconds retention_interval{60};
  // How long to wait before retrying a failed batch (> 0).
  std::chrono::milliseconds retry_delay{1000};

  bool IsValid(std::string* error) const;
};

struct TrackWriterStats {
  long points_written = 0;  // rows inserted into track_points
  long batches = 0;         // transactions committed
  long points_dropped = 0;  // the queue was full: oldest points discarded
  long points_invalid = 0;  // refused by Submit: a non-positive track id or a non-finite value
  long write_errors = 0;    // failed batch attempts
  std::size_t queue_depth = 0;
  double last_write_ms = 0;  // duration of the last committed batch
  double p50_write_ms = 0;   // over the last kLatencyWindow batches
  double p99_write_ms = 0;
  long points_deleted_by_retention = 0;
  std::string last_error;  // empty when the last attempt succeeded
};

class TrackWriter {
 public:
  static constexpr std::size_t kLatencyWindow = 256;

  // Opens its own connection to `db_path` (which must be migrated: the tables of
  // 0003_tracks.sql must exist) and starts the thread. `logger` may be null and must outlive the
  // writer.
  static engine::Result<std::unique_ptr<TrackWriter>> Open(const std::string& db_path,
                                                           TrackWriterOptions options,
                                                           const Logger* logger);
  ~TrackWriter();  // Stop()
  TrackWriter(const TrackWriter&) = delete;
  TrackWriter& operator=(const TrackWriter&) = delete;

  // Queues points and ends. Never blocks on the database; when the queue is over its bound the
  // oldest points are dropped and counted. Ignored after Stop.
  void Submit(std::vector<TrackPoint> points, std::vector<TrackEnd> ends = {}) EXCLUDES(mutex_);

  // Blocks until everything submitted before the call is committed (or dropped by the queue
  // bound). When a write fails meanwhile it returns after that failure, so that a broken disk
  // cannot hang the caller: Stats().last_error then says why.
  void Flush() EXCLUDES(mutex_);

  // Flushes, then ends the thread (the SIGTERM path). Idempotent.
  void Stop() EXCLUDES(mutex_);

  TrackWriterStats Stats() const EXCLUDES(mutex_);

  // Runs `fn` on the writer's thread with its connection, between batches, and waits for it.
  // A maintenance and test seam (for example PRAGMA max_page_count to simulate a full disk).
  void RunOnConnection(const std::function<void(Database*)>& fn) EXCLUDES(mutex_);

  // The largest track id stored (0 when none): the service numbers new tracks after it so ids
  // stay unique across restarts. Uses `db` only for this query (the caller holds its mutex).
  static engine::Result<std::int64_t> MaxTrackId(Database* db);

 private:
  class Statements;
  struct TrackDelta;
  using Clock = std::chrono::steady_clock;

  // What the writer thread does next (NextWork decides it under the lock).
  struct Work {
    enum Kind { kTask, kBatch, kRetention, kStop };
    explicit Work(Kind k, const std::function<void(Database*)>* t = nullptr) : kind(k), task(t) {}
    Kind kind;
    const std::function<void(Database*)>* task = nullptr;  // kTask: RunOnConnection's
    std::vector<TrackPoint> points;                        // kBatch: taken from the queue
    std::vector<TrackEnd> ends;
    std::uint64_t taken = 0;  // kBatch: submitted_ when they were taken
  };
  // The writer thread's own timing; only that thread touches it.
  struct Schedule {
    Clock::time_point next_retention{};
    bool retention_more = false;  // the last chunk was full: more may be expired
    Clock::time_point retry_at{};
    bool failing = false;  // the last attempt failed: wait retry_delay before the next
  };

  TrackWriter(std::unique_ptr<Database> db, std::unique_ptr<Statements> statements,
              TrackWriterOptions options, const Logger* logger);
  void Run() EXCLUDES(mutex_);
  // Waits until there is something to do; a batch takes the queued items with it.
  Work NextWork(Schedule* schedule) EXCLUDES(mutex_);
  void FinishTask() EXCLUDES(mutex_);
  // Records a batch's outcome; a failed one goes back into the queue. False: the thread ends
  // (the batch failed while stopping).
  bool FinishBatch(Work* work, const engine::Status& status, long inserted, double ms,
                   Schedule* schedule) EXCLUDES(mutex_);
  void FinishRetention(const engine::Status& status, long deleted, bool more, Schedule* schedule)
      EXCLUDES(mutex_);
  // Writes one batch in one transaction; on failure nothing of it is stored. Writer thread only.
  engine::Status WriteBatch(const std::vector<TrackPoint>& points,
                            const std::vector<TrackEnd>& ends, long* inserted);
  // A track's row grown by what this batch inserted, and its cameras. Inside WriteBatch's
  // transaction.
  engine::Status GrowTrack(std::int64_t id, const TrackDelta& delta);
  // Deletes one chunk of expired points; sets *more when a full chunk went (more may remain).
  engine::Status RetentionChunk(long* deleted, bool* more);
  void DropOldestLocked() REQUIRES(mutex_);
  void RecordLatencyLocked(double ms) REQUIRES(mutex_);

  std::unique_ptr<Database> db_;  // used only by the writer thread (and RunOnConnection's fn)
  std::unique_ptr<Statements> statements_;  // db_'s; writer thread only
  const TrackWriterOptions options_;
  const Logger* logger_;

  mutable Mutex mutex_;
  CondVar wake_;                                      // the writer waits on it for work
  CondVar done_;                                      // Flush and RunOnConnection wait on it
  std::deque<TrackPoint> points_ GUARDED_BY(mutex_);  // oldest first; retried ones at the front
  std::vector<TrackEnd> ends_ GUARDED_BY(mutex_);
  Clock::time_point first_queued_ GUARDED_BY(mutex_){};  // when the oldest queued item arrived
  std::uint64_t submitted_ GUARDED_BY(mutex_) = 0;       // Submit calls so far
  std::uint64_t committed_ GUARDED_BY(mutex_) =
      0;  // Submit calls whose items are written or dropped
  std::uint64_t failures_ GUARDED_BY(mutex_) = 0;  // failed attempts so far
  int flush_waiters_ GUARDED_BY(mutex_) = 0;
  bool stopping_ GUARDED_BY(mutex_) = false;
  bool finished_ GUARDED_BY(mutex_) = false;  // the thread has left its loop
  // RunOnConnection's, while pending.
  const std::function<void(Database*)>* task_ GUARDED_BY(mutex_) = nullptr;
  std::uint64_t tasks_done_ GUARDED_BY(mutex_) = 0;
  TrackWriterStats stats_ GUARDED_BY(mutex_);
  std::vector<double> latencies_ GUARDED_BY(mutex_);  // the last kLatencyWindow batch durations
  std::size_t latency_next_ GUARDED_BY(mutex_) = 0;

  std::once_flag stop_once_;
  std::thread thread_;
};

}  // namespace campos::server::store
