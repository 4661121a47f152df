#include "server/store/migrations.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <fstream>

#include "tests/support/database_count.hpp"
#include "tests/support/temp_dir.hpp"

namespace campos::server::store {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;

std::unique_ptr<Database> OpenOrDie(const std::string& path) {
  auto db = Database::Open(path);
  EXPECT_TRUE(db.ok()) << db.status().message();
  return std::move(db).value();
}

using ::campos::testing::CountRows;

bool TableExists(Database* db, const std::string& table) {
  return CountRows(db, "SELECT count(*) FROM sqlite_master WHERE type='table' AND name='" + table +
                           "'") == 1;
}

const std::vector<Migration> kTwo = {
    {1, "0001_a", "CREATE TABLE a (x INTEGER);"},
    {2, "0002_b", "CREATE TABLE b (y TEXT); INSERT INTO b VALUES ('seed');"},
};

TEST(Migrations, FreshFileGetsEveryMigrationInWalMode) {
  testing::TempDir dir;
  auto db = OpenOrDie(dir.File("fresh.db"));
  auto summary = ApplyMigrations(db.get(), kTwo);
  ASSERT_TRUE(summary.ok()) << summary.status().message();
  EXPECT_EQ(summary->from_version, 0);
  EXPECT_EQ(summary->to_version, 2);
  EXPECT_THAT(summary->applied, ElementsAre("0001_a", "0002_b"));
  EXPECT_TRUE(TableExists(db.get(), "a"));
  EXPECT_EQ(CountRows(db.get(), "SELECT count(*) FROM b"), 1);
  auto mode = db->Prepare("PRAGMA journal_mode");
  ASSERT_TRUE(mode->Step().ok());
  EXPECT_EQ(mode->ColumnText(0), "wal");
}

TEST(Migrations, RerunAppliesNothing) {
  testing::TempDir dir;
  {
    auto db = OpenOrDie(dir.File("db"));
    ASSERT_TRUE(ApplyMigrations(db.get(), kTwo).ok());
  }
  auto db = OpenOrDie(dir.File("db"));
  auto summary = ApplyMigrations(db.get(), kTwo);
  ASSERT_TRUE(summary.ok());
  EXPECT_EQ(summary->from_version, 2);
  EXPECT_EQ(summary->to_version, 2);
  EXPECT_TRUE(summary->applied.empty());
  EXPECT_EQ(CountRows(db.get(), "SELECT count(*) FROM b"),
            1);  // the seed row was not inserted again
}

TEST(Migrations, AppliesOnlyTheNewOnes) {
  testing::TempDir dir;
  auto db = OpenOrDie(dir.File("db"));
  ASSERT_TRUE(ApplyMigrations(db.get(), {kTwo[0]}).ok());
  auto summary = ApplyMigrations(db.get(), kTwo);
  ASSERT_TRUE(summary.ok());
  EXPECT_EQ(summary->from_version, 1);
  EXPECT_THAT(summary->applied, ElementsAre("0002_b"));
}

TEST(Migrations, RefusesADatabaseNewerThanTheBinary) {
  testing::TempDir dir;
  auto db = OpenOrDie(dir.File("db"));
  ASSERT_TRUE(ApplyMigrations(db.get(), kTwo).ok());
  auto summary = ApplyMigrations(db.get(), {kTwo[0]});
  ASSERT_FALSE(summary.ok());
  EXPECT_EQ(summary.status().code(), engine::StatusCode::kFailedPrecondition);
  EXPECT_THAT(summary.status().message(), HasSubstr("schema version 2, newer than this campos"));
}

TEST(Migrations, FailedMigrationIsRolledBack) {
  testing::TempDir dir;
  auto db = OpenOrDie(dir.File("db"));
  std::vector<Migration> broken = {
      kTwo[0],
      // The first statement succeeds, the second fails: neither may remain.
      {2, "0002_broken", "CREATE TABLE half (z INTEGER); INSERT INTO missing VALUES (1);"},
      {3, "0003_after", "CREATE TABLE after (w INTEGER);"},
  };
  auto summary = ApplyMigrations(db.get(), broken);
  ASSERT_FALSE(summary.ok());
  EXPECT_THAT(summary.status().message(), HasSubstr("migration 0002_broken failed, rolled back"));
  EXPECT_THAT(summary.status().message(), HasSubstr("no such table: missing"));
  EXPECT_TRUE(TableExists(db.get(), "a"));
  EXPECT_FALSE(TableExists(db.get(), "half"));
  EXPECT_FALSE(TableExists(db.get(), "after"));
  EXPECT_EQ(*SchemaVersion(db.get()), 1);
  // Once the migration is fixed, it applies.
  broken[1].sql = "CREATE TABLE half (z INTEGER);";
  auto fixed = ApplyMigrations(db.get(), broken);
  ASSERT_TRUE(fixed.ok()) << fixed.status().message();
  EXPECT_EQ(fixed->to_version, 3);
}

TEST(Migrations, OutOfOrderListIsABug) {
  testing::TempDir dir;
  auto db = OpenOrDie(dir.File("db"));
  auto summary = ApplyMigrations(db.get(), {kTwo[1], kTwo[0]});
  ASSERT_FALSE(summary.ok());
  EXPECT_EQ(summary.status().code(), engine::StatusCode::kInternal);
}

TEST(Migrations, NotADatabaseIsReportedAsDataLoss) {
  testing::TempDir dir;
  std::string path = dir.File("junk.db");
  {
    std::ofstream out(path, std::ios::binary);
    out << std::string(4096, 'J');
  }
  auto db = Database::Open(path);
  ASSERT_FALSE(db.ok());
  EXPECT_EQ(db.status().code(), engine::StatusCode::kDataLoss);
  EXPECT_THAT(db.status().message(), HasSubstr("junk.db"));
  EXPECT_THAT(db.status().message(), HasSubstr("not a database"));
}

TEST(Migrations, MissingDirectoryIsReported) {
  testing::TempDir dir;
  auto db = Database::Open(dir.File("no/such/dir/campos.db"));
  ASSERT_FALSE(db.ok());
  EXPECT_THAT(db.status().message(), HasSubstr("cannot open database"));
}

TEST(Migrations, BuiltinMigrationsAreOrderedAndApply) {
  const auto& builtin = BuiltinMigrations();
  ASSERT_FALSE(builtin.empty());
  EXPECT_EQ(builtin.front().name, "0001_cameras");
  auto db = OpenOrDie(":memory:");
  auto summary = ApplyMigrations(db.get(), builtin);
  ASSERT_TRUE(summary.ok()) << summary.status().message();
  EXPECT_EQ(summary->to_version, builtin.back().version);
  EXPECT_TRUE(TableExists(db.get(), "cameras"));
  EXPECT_TRUE(TableExists(db.get(), "calibrations"));
  EXPECT_EQ(builtin[1].name, "0002_calibrations");
  EXPECT_TRUE(TableExists(db.get(), "tracks"));
  EXPECT_TRUE(TableExists(db.get(), "track_cameras"));
  EXPECT_TRUE(TableExists(db.get(), "track_points"));
  EXPECT_EQ(builtin[3].name, "0004_camera_options");
}

TEST(Migrations, CamerasFromBeforeTheOptionsGetTheDefaults) {
  const auto& builtin = BuiltinMigrations();
  auto db = OpenOrDie(":memory:");
  std::vector<Migration> first_three(builtin.begin(), builtin.begin() + 3);
  ASSERT_TRUE(ApplyMigrations(db.get(), first_three).ok());
  ASSERT_TRUE(db->Exec("INSERT INTO cameras (name, url, created_at_ms, updated_at_ms) VALUES "
                       "('old', 'sim://demo', 1, 1)")
                  .ok());
  ASSERT_TRUE(ApplyMigrations(db.get(), builtin).ok());
  EXPECT_EQ(CountRows(db.get(),
                      "SELECT count(*) FROM cameras WHERE options = "
                      "'{\"model\":\"ours\",\"shadow\":\"both\",\"grey\":false}'"),
            1);
}

// Tracks stored before classes were read as unknown, and the column takes no other name.
TEST(Migrations, TracksFromBeforeTheClassAreUnknown) {
  const auto& builtin = BuiltinMigrations();
  auto db = OpenOrDie(":memory:");
  std::vector<Migration> before;
  for (const Migration& m : builtin) {
    if (m.name < "0008") before.push_back(m);
  }
  ASSERT_EQ(before.size(), 7u);
  ASSERT_TRUE(ApplyMigrations(db.get(), before).ok());
  ASSERT_TRUE(db->Exec("INSERT INTO tracks (id, start_ms, last_ms, min_x, min_y, max_x, max_y)"
                       " VALUES (9, 1, 2, 0, 0, 1, 1)")
                  .ok());
  auto summary = ApplyMigrations(db.get(), builtin);
  ASSERT_TRUE(summary.ok()) << summary.status().message();
  EXPECT_EQ(CountRows(db.get(), "SELECT count(*) FROM tracks WHERE id = 9 AND class = 'unknown'"),
            1);
  EXPECT_TRUE(db->Exec("UPDATE tracks SET class = 'person' WHERE id = 9").ok());
  EXPECT_FALSE(db->Exec("UPDATE tracks SET class = 'dog' WHERE id = 9").ok());
  EXPECT_EQ(CountRows(db.get(), "SELECT count(*) FROM tracks WHERE class = 'person'"), 1);
}

}  // namespace
}  // namespace campos::server::store
