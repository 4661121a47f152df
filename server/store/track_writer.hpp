// TrackWriter: the one thread that writes world tracks and their points to SQLite (the tables of
// migrations/0003_tracks.sql), in batched transactions at most max_batch_delay apart, and that
// deletes points older than the retention period.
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
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <limits>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "engine/status.hpp"
#include "server/log.hpp"
#include "server/store/sqlite.hpp"

namespace campos::server {

// One position of a world track. Metres in the world frame; Unix milliseconds.
struct TrackPoint {
  std::int64_t track_id = 0;  // > 0
  std::int64_t time_ms = 0;   // a track has at most one point per millisecond; a repeat is ignored
  double x_m = 0, y_m = 0;
  double cov_xx = 0, cov_xy = 0, cov_yy = 0;                   // m^2
  double height_m = std::numeric_limits<double>::quiet_NaN();  // NaN: unknown
  std::vector<std::int64_t> cameras;                           // cameras behind this position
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
  void Submit(std::vector<TrackPoint> points, std::vector<TrackEnd> ends = {});

  // Blocks until everything submitted before the call is committed (or dropped by the queue
  // bound). When a write fails meanwhile it returns after that failure, so that a broken disk
  // cannot hang the caller: Stats().last_error then says why.
  void Flush();

  // Flushes, then ends the thread (the SIGTERM path). Idempotent.
  void Stop();

  TrackWriterStats Stats() const;

  // Runs `fn` on the writer's thread with its connection, between batches, and waits for it.
  // A maintenance and test seam (for example PRAGMA max_page_count to simulate a full disk).
  void RunOnConnection(const std::function<void(Database*)>& fn);

  // The largest track id stored (0 when none): the service numbers new tracks after it so ids
  // stay unique across restarts. Uses `db` only for this query (the caller holds its mutex).
  static engine::Result<std::int64_t> MaxTrackId(Database* db);

 private:
  class Statements;
  using Clock = std::chrono::steady_clock;

  TrackWriter(std::unique_ptr<Database> db, std::unique_ptr<Statements> statements,
              TrackWriterOptions options, const Logger* logger);
  void Run();
  // Writes one batch in one transaction; on failure nothing of it is stored.
  engine::Status WriteBatch(const std::vector<TrackPoint>& points,
                            const std::vector<TrackEnd>& ends, long* inserted);
  // Deletes one chunk of expired points; sets *more when a full chunk went (more may remain).
  engine::Status RetentionChunk(long* deleted, bool* more);
  void DropOldestLocked();
  void RecordLatencyLocked(double ms);

  std::unique_ptr<Database> db_;  // used only by the writer thread (and RunOnConnection's fn)
  std::unique_ptr<Statements> statements_;
  const TrackWriterOptions options_;
  const Logger* logger_;

  mutable std::mutex mutex_;
  std::condition_variable wake_;  // the writer waits on it for work
  std::condition_variable done_;  // Flush and RunOnConnection wait on it
  // Guarded by mutex_:
  std::deque<TrackPoint> points_;  // oldest first; retried points go back at the front
  std::vector<TrackEnd> ends_;
  Clock::time_point first_queued_{};  // when the oldest queued item arrived
  std::uint64_t submitted_ = 0;       // Submit calls so far
  std::uint64_t committed_ = 0;       // Submit calls whose items are committed or dropped
  std::uint64_t failures_ = 0;        // failed attempts so far
  int flush_waiters_ = 0;
  bool stopping_ = false;
  bool finished_ = false;                                 // the thread has left its loop
  const std::function<void(Database*)>* task_ = nullptr;  // RunOnConnection's, while pending
  std::uint64_t tasks_done_ = 0;
  TrackWriterStats stats_;
  std::vector<double> latencies_;  // ring of the last kLatencyWindow batch durations
  std::size_t latency_next_ = 0;

  std::once_flag stop_once_;
  std::thread thread_;
};

}  // namespace campos::server
