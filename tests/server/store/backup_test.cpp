// The online backup: a complete, sound copy of a database that another connection keeps
// writing; a source that is missing or not a database is an error, not an empty copy.
#include "server/store/backup.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <thread>

#include "server/store/camera_store.hpp"
#include "server/store/track_writer.hpp"
#include "tests/server/store/migrated_database.hpp"
#include "tests/support/database_count.hpp"
#include "tests/support/temp_dir.hpp"

namespace campos::server::store {
namespace {

using ::campos::testing::CountRows;
using ::testing::HasSubstr;

TEST(BackupDatabase, CopiesWhileAnotherConnectionWrites) {
  testing::TempDir dir;
  const std::string path = dir.File("live.db");
  auto source = OpenMigrated(path);
  ASSERT_NE(source->db, nullptr);
  SqliteCameraStore cameras(source->db.get(), &source->mutex);
  ASSERT_TRUE(cameras.Create({"yard", "sim://demo", true, "", {}}).ok());
  ASSERT_TRUE(cameras.Create({"gate", "sim://demo", true, "", {}}).ok());

  // The track writer's own connection commits batches all through the copy.
  TrackWriterOptions options;
  options.max_batch_delay = std::chrono::milliseconds(1);
  auto writer = TrackWriter::Open(path, options, nullptr);
  ASSERT_TRUE(writer.ok()) << writer.status().message();
  std::atomic<bool> done{false};
  std::thread feeder([&] {
    for (std::int64_t t = 1; !done.load(); ++t) {
      TrackPoint point;
      point.track_id = 1 + t % 5;
      point.time_ms = t;
      (*writer)->Submit({point});
      if (t % 50 == 0) (*writer)->Flush();
    }
  });
  auto copied = BackupDatabase(path, dir.File("copy.db"));
  done = true;
  feeder.join();
  (*writer)->Stop();
  ASSERT_TRUE(copied.ok()) << copied.status().message();
  EXPECT_GT(copied->pages, 0);

  auto copy = Database::Open(dir.File("copy.db"), {.create = false});
  ASSERT_TRUE(copy.ok()) << copy.status().message();
  EXPECT_EQ(CountRows(copy->get(), "SELECT count(*) FROM cameras"), 2);
  EXPECT_EQ(CountRows(copy->get(), "SELECT max(version) FROM schema_migrations"),
            BuiltinMigrations().back().version);
  // Every track row of the snapshot has the points it counts: one transaction's state.
  EXPECT_EQ(CountRows(copy->get(),
                      "SELECT count(*) FROM tracks t WHERE t.points !="
                      " (SELECT count(*) FROM track_points p WHERE p.track_id = t.id)"),
            0);
  auto check = (*copy)->Prepare("PRAGMA integrity_check");
  ASSERT_TRUE(check.ok());
  ASSERT_TRUE(check->Step().ok());
  EXPECT_EQ(check->ColumnText(0), "ok");
}

TEST(BackupDatabase, RefusesAMissingSourceWithoutMakingACopy) {
  testing::TempDir dir;
  auto copied = BackupDatabase(dir.File("none.db"), dir.File("copy.db"));
  ASSERT_FALSE(copied.ok());
  EXPECT_THAT(copied.status().message(), HasSubstr("none.db"));
  EXPECT_FALSE(std::filesystem::exists(dir.File("copy.db")));
  EXPECT_FALSE(std::filesystem::exists(dir.File("none.db")));
}

TEST(BackupDatabase, RefusesASourceThatIsNotADatabase) {
  testing::TempDir dir;
  std::ofstream(dir.File("notes.db")) << "these are not the pages of a database, but text";
  auto copied = BackupDatabase(dir.File("notes.db"), dir.File("copy.db"));
  ASSERT_FALSE(copied.ok());
  EXPECT_EQ(copied.status().code(), engine::StatusCode::kDataLoss);
  EXPECT_THAT(copied.status().message(), HasSubstr("not a database"));
}

}  // namespace
}  // namespace campos::server::store
