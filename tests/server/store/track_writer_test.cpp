// The track writer with a real SQLite file, a real second (reader) connection and its real
// thread: batching, Flush and Stop, the queue bound, retention, a full disk, and kill -9.
#include "server/store/track_writer.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <thread>

#include "server/store/migrations.hpp"
#include "tests/support/temp_dir.hpp"
#include "tests/support/wait_for.hpp"

namespace campos::server::store {
namespace {

using ::testing::HasSubstr;
using Ms = std::chrono::milliseconds;

constexpr std::int64_t kDayMs = 86'400'000;

std::int64_t NowMs() {
  return std::chrono::duration_cast<Ms>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

TrackPoint Point(std::int64_t track, std::int64_t t, double x = 1, double y = 2) {
  return {track, t, x, y, 0.1, 0.0, 0.1, 1.8, {1, 3}};
}

using ::campos::testing::WaitFor;

class TrackWriterTest : public ::testing::Test {
 protected:
  void SetUp() override {
    path_ = dir_.File("campos.db");
    auto db = Database::Open(path_);
    ASSERT_TRUE(db.ok()) << db.status().message();
    reader_ = std::move(db).value();
    auto migrated = ApplyMigrations(reader_.get(), BuiltinMigrations());
    ASSERT_TRUE(migrated.ok()) << migrated.status().message();
  }

  std::unique_ptr<TrackWriter> OpenWriter(TrackWriterOptions options) {
    auto writer = TrackWriter::Open(path_, options, nullptr);
    EXPECT_TRUE(writer.ok()) << writer.status().message();
    return writer.ok() ? std::move(writer).value() : nullptr;
  }

  // No batch commits until Flush: every count below is deterministic.
  static TrackWriterOptions Manual() {
    TrackWriterOptions o;
    o.max_batch_delay = Ms(3'600'000);
    o.retention_days = 0;
    o.retry_delay = Ms(20);
    return o;
  }

  std::int64_t Count(const std::string& sql) {
    auto stmt = reader_->Prepare(sql);
    EXPECT_TRUE(stmt.ok()) << stmt.status().message();
    if (!stmt.ok()) return -1;
    auto row = stmt->Step();
    EXPECT_TRUE(row.ok() && *row);
    return stmt->ColumnInt(0);
  }

  testing::TempDir dir_;
  std::string path_;
  std::unique_ptr<Database> reader_;  // another connection, as the REST store's
};

TEST_F(TrackWriterTest, ManySubmitsCommitInOneBatchOnFlush) {
  auto writer = OpenWriter(Manual());
  for (int i = 0; i < 100; ++i) writer->Submit({Point(7, 1000 + i)});
  EXPECT_EQ(Count("SELECT count(*) FROM track_points"), 0);  // nothing before the batch commits
  EXPECT_EQ(writer->Stats().queue_depth, 100u);
  writer->Flush();
  TrackWriterStats stats = writer->Stats();
  EXPECT_EQ(stats.batches, 1);
  EXPECT_EQ(stats.points_written, 100);
  EXPECT_EQ(stats.queue_depth, 0u);
  EXPECT_EQ(stats.write_errors, 0);
  EXPECT_GT(stats.p99_write_ms, 0);
  EXPECT_EQ(Count("SELECT count(*) FROM track_points WHERE track_id = 7"), 100);
  EXPECT_EQ(Count("SELECT points FROM tracks WHERE id = 7"), 100);
  EXPECT_EQ(Count("SELECT start_ms FROM tracks WHERE id = 7"), 1000);
  EXPECT_EQ(Count("SELECT last_ms FROM tracks WHERE id = 7"), 1099);
  EXPECT_EQ(Count("SELECT count(*) FROM tracks WHERE id = 7 AND end_ms IS NULL"), 1);
  auto cameras = reader_->Prepare(
      "SELECT group_concat(camera_id, ';') FROM "
      "(SELECT camera_id FROM track_cameras WHERE track_id = 7 ORDER BY camera_id)");
  ASSERT_TRUE(cameras.ok() && cameras->Step().ok());
  EXPECT_EQ(cameras->ColumnText(0), "1;3");
}

TEST_F(TrackWriterTest, BatchCommitsAfterTheDelayWithoutFlush) {
  TrackWriterOptions options = Manual();
  options.max_batch_delay = Ms(50);
  auto writer = OpenWriter(options);
  writer->Submit({Point(1, 10), Point(1, 20)});
  EXPECT_TRUE(WaitFor([&] { return Count("SELECT count(*) FROM track_points") == 2; }));
  EXPECT_EQ(writer->Stats().batches, 1);
}

TEST_F(TrackWriterTest, EndsAndRepeatsAreStored) {
  auto writer = OpenWriter(Manual());
  writer->Submit({Point(4, 100, 0, 0), Point(4, 200, 5, -3)});
  writer->Submit({Point(4, 200, 9, 9)}, {{4, 250}});  // a repeat of 200 is ignored
  writer->Flush();
  EXPECT_EQ(writer->Stats().points_written, 2);
  EXPECT_EQ(Count("SELECT points FROM tracks WHERE id = 4"), 2);
  EXPECT_EQ(Count("SELECT end_ms FROM tracks WHERE id = 4"), 250);
  EXPECT_EQ(Count("SELECT count(*) FROM tracks WHERE id = 4 AND min_x = 0 AND max_x = 5"
                  " AND min_y = -3 AND max_y = 0"),
            1);
}

// A track keeps the class of its latest point that has one; unknown replaces nothing.
TEST_F(TrackWriterTest, TheClassIsTheLatestKnownOne) {
  using engine::ObjectClass;
  auto writer = OpenWriter(Manual());
  auto with = [](TrackPoint p, ObjectClass cls) {
    p.cls = cls;
    return p;
  };
  auto class_of = [this](std::int64_t id) {
    auto stmt = reader_->Prepare("SELECT class FROM tracks WHERE id = ?1");
    EXPECT_TRUE(stmt.ok());
    stmt->Bind(1, id);
    auto row = stmt->Step();
    EXPECT_TRUE(row.ok() && *row) << id;
    return row.ok() && *row ? stmt->ColumnText(0) : std::string("(none)");
  };
  writer->Submit({Point(5, 100), Point(6, 100)});
  writer->Flush();
  EXPECT_EQ(class_of(5), "unknown");  // nothing told
  writer->Submit({with(Point(5, 200), ObjectClass::kPerson), Point(5, 300)});
  writer->Flush();
  EXPECT_EQ(class_of(5), "person");  // the unknown after it changes nothing
  writer->Submit({with(Point(5, 400), ObjectClass::kBicycle)});
  writer->Submit({Point(5, 500)});
  writer->Flush();
  EXPECT_EQ(class_of(5), "bicycle");  // a later known class does
  // In one batch the latest point's class wins; a repeated point's class is ignored.
  writer->Submit({with(Point(6, 200), ObjectClass::kCar), with(Point(6, 300), ObjectClass::kTruck),
                  with(Point(6, 100), ObjectClass::kBus)});
  writer->Flush();
  EXPECT_EQ(class_of(6), "truck");
  EXPECT_EQ(class_of(5), "bicycle");
  EXPECT_EQ(writer->Stats().last_error, "");
}

TEST_F(TrackWriterTest, UnknownHeightIsNullAndInvalidPointsAreRefused) {
  auto writer = OpenWriter(Manual());
  TrackPoint unknown = Point(2, 1);
  unknown.height_m = std::nan("");
  TrackPoint bad = Point(2, 2);
  bad.x_m = std::numeric_limits<double>::infinity();
  writer->Submit({unknown, bad, Point(0, 3)});
  writer->Flush();
  EXPECT_EQ(Count("SELECT count(*) FROM track_points WHERE height IS NULL"), 1);
  EXPECT_EQ(Count("SELECT count(*) FROM track_points"), 1);
  EXPECT_EQ(writer->Stats().points_invalid, 2);
}

TEST_F(TrackWriterTest, FullQueueDropsTheOldestAndCountsThem) {
  TrackWriterOptions options = Manual();
  options.max_queue_points = 10;
  auto writer = OpenWriter(options);
  for (int i = 1; i <= 25; ++i) writer->Submit({Point(1, i)});
  EXPECT_EQ(writer->Stats().points_dropped, 15);
  EXPECT_EQ(writer->Stats().queue_depth, 10u);
  writer->Flush();
  EXPECT_EQ(Count("SELECT count(*) FROM track_points"), 10);
  EXPECT_EQ(Count("SELECT min(t_ms) FROM track_points"), 16);  // the newest ten stayed
  EXPECT_EQ(Count("SELECT max(t_ms) FROM track_points"), 25);
}

TEST_F(TrackWriterTest, StopFlushesAndIsIdempotent) {
  auto writer = OpenWriter(Manual());
  writer->Submit({Point(3, 1), Point(3, 2), Point(3, 3)}, {{3, 3}});
  writer->Stop();
  EXPECT_EQ(Count("SELECT count(*) FROM track_points"), 3);
  EXPECT_EQ(Count("SELECT end_ms FROM tracks WHERE id = 3"), 3);
  writer->Stop();
  writer->Submit({Point(3, 4)});  // ignored after Stop
  writer->Flush();                // returns at once
  EXPECT_EQ(Count("SELECT count(*) FROM track_points"), 3);
}

TEST_F(TrackWriterTest, RetentionDeletesOldPointsOnly) {
  TrackWriterOptions options = Manual();
  options.retention_days = 30;
  options.retention_interval = std::chrono::seconds(1);
  auto writer = OpenWriter(options);
  const std::int64_t old_ms = NowMs() - 40 * kDayMs;
  const std::int64_t recent_ms = NowMs() - kDayMs;
  // Track 1: all old. Track 2: two old points, one recent. Track 3: recent only.
  writer->Submit(
      {Point(1, old_ms, 0, 0), Point(1, old_ms + 1, 1, 1), Point(2, old_ms, -50, -50),
       Point(2, old_ms + 5, -40, -40), Point(2, recent_ms, 7, 8), Point(3, recent_ms, 1, 1)},
      {{1, old_ms + 1}});
  writer->Flush();
  // Retention may already have run once the batch was written, so count what was written, not
  // what is left in the table at this moment.
  ASSERT_EQ(writer->Stats().points_written, 6);
  ASSERT_TRUE(WaitFor([&] { return writer->Stats().points_deleted_by_retention == 4; }))
      << writer->Stats().points_deleted_by_retention;
  EXPECT_EQ(Count("SELECT count(*) FROM track_points"), 2);
  EXPECT_EQ(Count("SELECT count(*) FROM tracks WHERE id = 1"), 0);  // left empty: gone
  EXPECT_EQ(Count("SELECT count(*) FROM track_cameras WHERE track_id = 1"), 0);
  EXPECT_EQ(Count("SELECT points FROM tracks WHERE id = 2"), 1);
  EXPECT_EQ(Count("SELECT start_ms FROM tracks WHERE id = 2"), recent_ms);
  EXPECT_EQ(Count("SELECT count(*) FROM tracks WHERE id = 2 AND min_x = 7 AND max_y = 8"), 1);
  EXPECT_EQ(Count("SELECT points FROM tracks WHERE id = 3"), 1);
}

TEST_F(TrackWriterTest, FullDatabaseIsCountedRetriedAndWrittenOnceSpaceReturns) {
  auto writer = OpenWriter(Manual());
  // Freeze the file at its current size on the writer's connection: inserts get SQLITE_FULL.
  writer->RunOnConnection([](Database* db) {
    auto pages = db->Prepare("PRAGMA page_count");
    ASSERT_TRUE(pages.ok() && pages->Step().ok());
    ASSERT_TRUE(db->Exec("PRAGMA max_page_count = " + std::to_string(pages->ColumnInt(0))).ok());
  });
  std::vector<TrackPoint> points;
  for (int i = 0; i < 3000; ++i) points.push_back(Point(1 + i % 5, i));
  writer->Submit(points);
  writer->Flush();  // returns after the failure
  TrackWriterStats failed = writer->Stats();
  EXPECT_GE(failed.write_errors, 1);
  EXPECT_THAT(failed.last_error, HasSubstr("full"));
  EXPECT_EQ(failed.points_written, 0);
  EXPECT_EQ(failed.queue_depth, 3000u);  // kept for the retry
  EXPECT_EQ(Count("SELECT count(*) FROM track_points"), 0);
  EXPECT_EQ(Count("SELECT count(*) FROM tracks"), 0);  // the failed batch left nothing

  // The service keeps going: new points queue behind the kept ones.
  writer->Submit({Point(9, 5000)});
  writer->RunOnConnection(
      [](Database* db) { ASSERT_TRUE(db->Exec("PRAGMA max_page_count = 1000000").ok()); });
  ASSERT_TRUE(WaitFor([&] { return writer->Stats().points_written == 3001; }))
      << writer->Stats().last_error;
  EXPECT_EQ(Count("SELECT count(*) FROM track_points"), 3001);
  EXPECT_EQ(Count("SELECT sum(points) FROM tracks"), 3001);
  EXPECT_EQ(writer->Stats().last_error, "");
  EXPECT_EQ(writer->Stats().points_dropped, 0);
}

TEST_F(TrackWriterTest, MaxTrackIdIsTheLargestStored) {
  auto none = TrackWriter::MaxTrackId(reader_.get());
  ASSERT_TRUE(none.ok()) << none.status().message();
  EXPECT_EQ(*none, 0);
  auto writer = OpenWriter(Manual());
  writer->Submit({Point(5, 1), Point(42, 1), Point(17, 1)});
  writer->Flush();
  auto max = TrackWriter::MaxTrackId(reader_.get());
  ASSERT_TRUE(max.ok());
  EXPECT_EQ(*max, 42);
}

TEST_F(TrackWriterTest, OpenRefusesAnUnmigratedDatabaseAndBadOptions) {
  std::string other = dir_.File("empty.db");
  ASSERT_TRUE(Database::Open(other).ok());
  auto unmigrated = TrackWriter::Open(other, Manual(), nullptr);
  ASSERT_FALSE(unmigrated.ok());
  EXPECT_EQ(unmigrated.status().code(), engine::StatusCode::kFailedPrecondition);
  EXPECT_THAT(unmigrated.status().message(), HasSubstr("migrated"));
  EXPECT_THAT(unmigrated.status().message(), HasSubstr("no such table"));

  TrackWriterOptions bad = Manual();
  bad.max_queue_points = 0;
  auto refused = TrackWriter::Open(path_, bad, nullptr);
  ASSERT_FALSE(refused.ok());
  EXPECT_THAT(refused.status().message(), HasSubstr("max_queue_points"));
  bad = Manual();
  bad.retention_days = -1;
  std::string error;
  EXPECT_FALSE(bad.IsValid(&error));
  EXPECT_THAT(error, HasSubstr("retention_days"));
}

// Deleting a track deletes its cameras and points; deleting a camera keeps its tracks' history.
TEST_F(TrackWriterTest, SchemaCascadesFromTracksButNotFromCameras) {
  ASSERT_TRUE(reader_
                  ->Exec("INSERT INTO cameras (id, name, url, created_at_ms, updated_at_ms)"
                         " VALUES (1, 'a', 'sim://a', 0, 0), (3, 'b', 'sim://b', 0, 0)")
                  .ok());
  auto writer = OpenWriter(Manual());
  writer->Submit({Point(1, 10), Point(1, 20), Point(2, 10)});
  writer->Flush();
  ASSERT_TRUE(reader_->Exec("DELETE FROM cameras WHERE id = 3").ok());
  EXPECT_EQ(Count("SELECT count(*) FROM track_cameras WHERE camera_id = 3"), 2);
  ASSERT_TRUE(reader_->Exec("DELETE FROM tracks WHERE id = 1").ok());
  EXPECT_EQ(Count("SELECT count(*) FROM track_points WHERE track_id = 1"), 0);
  EXPECT_EQ(Count("SELECT count(*) FROM track_cameras WHERE track_id = 1"), 0);
  EXPECT_EQ(Count("SELECT count(*) FROM track_points WHERE track_id = 2"), 1);
}

// kill -9 while writing: the file opens intact and holds every batch the child saw committed,
// with no holes (only a suffix, the batch in flight, may be missing).
TEST_F(TrackWriterTest, KillNineLeavesAnIntactDatabase) {
  reader_.reset();  // the child writes alone; the parent reads after the kill
  int pipe_fds[2];
  ASSERT_EQ(pipe(pipe_fds), 0);
  pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    close(pipe_fds[0]);
    TrackWriterOptions options;
    options.max_batch_delay = Ms(5);
    options.retention_days = 0;
    auto writer = TrackWriter::Open(path_, options, nullptr);
    if (!writer.ok()) _exit(2);
    auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(120);
    for (std::int64_t t = 0; std::chrono::steady_clock::now() < give_up; ++t) {
      (*writer)->Submit({Point(1 + t % 3, t)});
      if (t % 100 == 99) {
        (*writer)->Flush();
        std::int64_t committed = t + 1;
        if (write(pipe_fds[1], &committed, sizeof committed) != sizeof committed) _exit(3);
      }
    }
    _exit(4);
  }
  close(pipe_fds[1]);
  std::int64_t committed = 0;
  while (committed < 2000) {
    std::int64_t value = 0;
    ASSERT_EQ(read(pipe_fds[0], &value, sizeof value), static_cast<ssize_t>(sizeof value))
        << "the writing child ended early";
    committed = value;
  }
  ASSERT_EQ(kill(child, SIGKILL), 0);
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  EXPECT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL);
  close(pipe_fds[0]);

  auto db = Database::Open(path_);
  ASSERT_TRUE(db.ok()) << db.status().message();
  reader_ = std::move(db).value();
  auto check = reader_->Prepare("PRAGMA integrity_check");
  ASSERT_TRUE(check.ok() && check->Step().ok());
  EXPECT_EQ(check->ColumnText(0), "ok");
  std::int64_t stored = Count("SELECT count(*) FROM track_points");
  EXPECT_GE(stored, committed);
  EXPECT_EQ(Count("SELECT max(t_ms) FROM track_points") + 1, stored);  // a prefix, no holes
  EXPECT_EQ(Count("SELECT sum(points) FROM tracks"), stored);
}

}  // namespace
}  // namespace campos::server::store
