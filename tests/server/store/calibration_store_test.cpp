// The CalibrationRepository contract, checked on every implementation: the SQLite store the
// server uses, and the in-memory one the API tests rely on; then what only SQLite does (the
// cascade on a camera's deletion, the file surviving a reopen, the schema's own guards).
#include "server/store/calibration_store.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <set>
#include <thread>

#include "server/store/camera_store.hpp"
#include "tests/server/store/migrated_database.hpp"
#include "tests/support/database_count.hpp"
#include "tests/support/memory_calibration_repository.hpp"
#include "tests/support/memory_camera_repository.hpp"
#include "tests/support/temp_dir.hpp"

namespace campos::server::store {
namespace {

using engine::Status;
using engine::StatusCode;
using engine::calib::Calibration;
using ::testing::HasSubstr;

// A valid calibration whose focal length tells versions apart.
Calibration MakeCalibration(double focal_px) {
  Calibration c;
  c.camera.image_size = {1280, 720};
  c.camera.intrinsics = {focal_px, focal_px, 639.5, 359.5, 0};
  c.camera.rotation = engine::calib::LookAtRotation({0, -10, 6}, {0, 5, 0});
  c.camera.translation = -c.camera.rotation * Eigen::Vector3d(0, -10, 6);
  c.source = "test " + std::to_string(focal_px);
  return c;
}

class CalibrationStoreFixture {
 public:
  virtual ~CalibrationStoreFixture() = default;
  virtual api::CameraRepository* cameras() = 0;
  virtual api::CalibrationRepository* repo() = 0;
};

class MemoryCalibrationStoreFixture : public CalibrationStoreFixture {
 public:
  api::CameraRepository* cameras() override { return &cameras_; }
  api::CalibrationRepository* repo() override { return &repo_; }

 private:
  testing::MemoryCameraRepository cameras_;
  testing::MemoryCalibrationRepository repo_{&cameras_};
};

class SqliteCalibrationStoreFixture : public CalibrationStoreFixture {
 public:
  SqliteCalibrationStoreFixture() {
    cameras_ =
        std::make_unique<SqliteCameraStore>(db_->db.get(), &db_->mutex, [this] { return ++now_; });
    store_ = std::make_unique<SqliteCalibrationStore>(db_->db.get(), &db_->mutex,
                                                      [this] { return ++now_; });
  }
  api::CameraRepository* cameras() override { return cameras_.get(); }
  api::CalibrationRepository* repo() override { return store_.get(); }

 private:
  testing::TempDir dir_;
  std::unique_ptr<MigratedDatabase> db_ = OpenMigrated(dir_.File("calibrations.db"));
  std::int64_t now_ = 1'700'000'000'000;
  std::unique_ptr<SqliteCameraStore> cameras_;
  std::unique_ptr<SqliteCalibrationStore> store_;
};

struct CalibrationStoreFactory {
  std::string name;
  std::function<std::unique_ptr<CalibrationStoreFixture>()> make;
};
void PrintTo(const CalibrationStoreFactory& f, std::ostream* os) { *os << f.name; }

class CalibrationRepositoryContract : public ::testing::TestWithParam<CalibrationStoreFactory> {
 protected:
  void SetUp() override { fixture_ = GetParam().make(); }
  api::CalibrationRepository& repo() { return *fixture_->repo(); }

  std::int64_t NewCamera(const std::string& name) {
    auto c = fixture_->cameras()->Create({name, "sim://demo", true, "", {}});
    EXPECT_TRUE(c.ok()) << c.status().message();
    return c.ok() ? c->id : 0;
  }

  api::StoredCalibration AddOrDie(std::int64_t camera, double focal, bool activate = true,
                                  std::string method = "upload", std::string quality = "") {
    auto c =
        repo().Add(camera, MakeCalibration(focal), std::move(method), std::move(quality), activate);
    EXPECT_TRUE(c.ok()) << c.status().message();
    return c.ok() ? *c : api::StoredCalibration{};
  }

  // How many versions of the camera are active.
  int ActiveCount(std::int64_t camera) {
    auto history = repo().History(camera);
    EXPECT_TRUE(history.ok());
    int n = 0;
    for (const auto& c : *history) n += c.active ? 1 : 0;
    return n;
  }

  std::unique_ptr<CalibrationStoreFixture> fixture_;
};

TEST_P(CalibrationRepositoryContract, VersionsIncreasePerCameraAndTheNewestIsActive) {
  std::int64_t a = NewCamera("a");
  std::int64_t b = NewCamera("b");
  api::StoredCalibration a1 = AddOrDie(a, 1000);
  api::StoredCalibration a2 = AddOrDie(a, 1100, true, "points", R"({"summary":{"message":"ok"}})");
  api::StoredCalibration b1 = AddOrDie(b, 900);
  EXPECT_EQ(a1.version, 1);
  EXPECT_EQ(a2.version, 2);
  EXPECT_EQ(b1.version, 1);
  EXPECT_TRUE(a2.active);
  EXPECT_GT(a2.created_at_ms, a1.created_at_ms);
  EXPECT_EQ(a2.method, "points");
  EXPECT_EQ(a2.quality_json, R"({"summary":{"message":"ok"}})");

  auto active = repo().Active(a);
  ASSERT_TRUE(active.ok()) << active.status().message();
  EXPECT_EQ(active->version, 2);
  EXPECT_EQ(active->camera_id, a);
  EXPECT_DOUBLE_EQ(active->calibration.camera.intrinsics.fx, 1100);
  EXPECT_EQ(active->calibration.source, "test 1100.000000");
  EXPECT_TRUE(
      active->calibration.camera.rotation.isApprox(MakeCalibration(1).camera.rotation, 1e-15));
  EXPECT_EQ(ActiveCount(a), 1);
  EXPECT_EQ(repo().Active(b)->version, 1);
}

TEST_P(CalibrationRepositoryContract, HistoryIsNewestFirstWithTheActiveFlag) {
  std::int64_t a = NewCamera("a");
  AddOrDie(a, 1000);
  AddOrDie(a, 1100);
  AddOrDie(a, 1200, /*activate=*/false);
  auto history = repo().History(a);
  ASSERT_TRUE(history.ok());
  ASSERT_EQ(history->size(), 3u);
  EXPECT_EQ((*history)[0].version, 3);
  EXPECT_EQ((*history)[1].version, 2);
  EXPECT_EQ((*history)[2].version, 1);
  EXPECT_FALSE((*history)[0].active);
  EXPECT_TRUE((*history)[1].active);
  EXPECT_FALSE((*history)[2].active);
  EXPECT_TRUE((*history)[2].quality_json.empty());
  EXPECT_EQ(repo().Active(a)->version, 2);  // the inactive addition left it alone
}

TEST_P(CalibrationRepositoryContract, ActivateRollsBackAndForward) {
  std::int64_t a = NewCamera("a");
  AddOrDie(a, 1000);
  AddOrDie(a, 1100);
  auto back = repo().Activate(a, 1);
  ASSERT_TRUE(back.ok()) << back.status().message();
  EXPECT_EQ(back->version, 1);
  EXPECT_TRUE(back->active);
  EXPECT_DOUBLE_EQ(repo().Active(a)->calibration.camera.intrinsics.fx, 1000);
  EXPECT_EQ(ActiveCount(a), 1);
  auto again = repo().Activate(a, 1);  // already active: nothing changes
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(ActiveCount(a), 1);
  ASSERT_TRUE(repo().Activate(a, 2).ok());
  EXPECT_EQ(repo().Active(a)->version, 2);
  EXPECT_EQ(ActiveCount(a), 1);
}

TEST_P(CalibrationRepositoryContract, MissingCamerasAndVersionsAreNotFound) {
  std::int64_t a = NewCamera("a");
  auto none = repo().Active(a);
  EXPECT_EQ(none.status().code(), StatusCode::kNotFound);
  EXPECT_THAT(none.status().message(), HasSubstr("no active calibration"));
  EXPECT_TRUE(repo().History(a)->empty());
  EXPECT_EQ(repo().Activate(a, 1).status().code(), StatusCode::kNotFound);

  auto add = repo().Add(a + 100, MakeCalibration(1000), "upload", "", true);
  EXPECT_EQ(add.status().code(), StatusCode::kNotFound);
  EXPECT_THAT(add.status().message(), HasSubstr("no camera with id"));
  EXPECT_EQ(repo().Active(a + 100).status().code(), StatusCode::kNotFound);
  EXPECT_THAT(repo().Active(a + 100).status().message(), HasSubstr("no camera"));
  EXPECT_EQ(repo().History(a + 100).status().code(), StatusCode::kNotFound);
  EXPECT_EQ(repo().Activate(a + 100, 1).status().code(), StatusCode::kNotFound);

  AddOrDie(a, 1000);
  auto missing = repo().Activate(a, 7);
  EXPECT_EQ(missing.status().code(), StatusCode::kNotFound);
  EXPECT_THAT(missing.status().message(), HasSubstr("no calibration version 7"));
  EXPECT_EQ(repo().Active(a)->version, 1);  // the failed activation changed nothing
}

TEST_P(CalibrationRepositoryContract, AnInvalidCalibrationIsRefusedAndNothingStored) {
  std::int64_t a = NewCamera("a");
  AddOrDie(a, 1000);
  Calibration bad = MakeCalibration(1000);
  bad.camera.rotation(0, 0) = 2;
  auto r = repo().Add(a, bad, "upload", "", true);
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(repo().History(a)->size(), 1u);
  EXPECT_EQ(repo().Active(a)->version, 1);
}

TEST_P(CalibrationRepositoryContract, ConcurrentAddsGetDistinctVersionsAndOneActive) {
  std::int64_t a = NewCamera("a");
  constexpr int kThreads = 4;
  constexpr int kEach = 10;
  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t) {
    threads.emplace_back([this, a, t] {
      for (int i = 0; i < kEach; ++i) {
        auto c = repo().Add(a, MakeCalibration(500 + 10 * t + i), "upload", "", true);
        EXPECT_TRUE(c.ok()) << c.status().message();
      }
    });
  }
  for (auto& th : threads) th.join();
  auto history = repo().History(a);
  ASSERT_TRUE(history.ok());
  ASSERT_EQ(history->size(), static_cast<std::size_t>(kThreads * kEach));
  std::set<int> versions;
  for (const auto& c : *history) versions.insert(c.version);
  EXPECT_EQ(versions.size(), history->size());
  EXPECT_EQ(*versions.begin(), 1);
  EXPECT_EQ(*versions.rbegin(), kThreads * kEach);
  EXPECT_EQ(ActiveCount(a), 1);
  EXPECT_TRUE((*history)[0].active);  // the last one added
}

INSTANTIATE_TEST_SUITE_P(
    Implementations, CalibrationRepositoryContract,
    ::testing::Values(
        CalibrationStoreFactory{"Memory",
                                [] { return std::make_unique<MemoryCalibrationStoreFixture>(); }},
        CalibrationStoreFactory{"Sqlite",
                                [] { return std::make_unique<SqliteCalibrationStoreFixture>(); }}),
    [](const ::testing::TestParamInfo<CalibrationStoreFactory>& param) {
      return param.param.name;
    });

// --- SQLite only ---------------------------------------------------------------------------

using ::campos::testing::CountRows;

TEST(SqliteCalibrationStore, DeletingTheCameraDeletesItsCalibrations) {
  testing::TempDir dir;
  auto o = OpenMigrated(dir.File("c.db"));
  SqliteCameraStore cameras(o->db.get(), &o->mutex);
  SqliteCalibrationStore store(o->db.get(), &o->mutex);
  std::int64_t a = cameras.Create({"a", "sim://a", true, "", {}})->id;
  std::int64_t b = cameras.Create({"b", "sim://b", true, "", {}})->id;
  ASSERT_TRUE(store.Add(a, MakeCalibration(1000), "upload", "", true).ok());
  ASSERT_TRUE(store.Add(a, MakeCalibration(1100), "upload", "", true).ok());
  ASSERT_TRUE(store.Add(b, MakeCalibration(900), "upload", "", true).ok());
  ASSERT_TRUE(cameras.Delete(a).ok());
  EXPECT_EQ(CountRows(o->db.get(),
                      "SELECT count(*) FROM calibrations WHERE camera_id = " + std::to_string(a)),
            0);
  EXPECT_EQ(store.History(a).status().code(), StatusCode::kNotFound);
  EXPECT_EQ(store.Active(b)->version, 1);  // the other camera's are kept
}

TEST(SqliteCalibrationStore, SurvivesReopening) {
  testing::TempDir dir;
  std::int64_t id = 0;
  Calibration original = MakeCalibration(1234.5678901234567);
  original.camera.distortion.model = engine::calib::DistortionModel::kOpenCv;
  original.camera.distortion.k1 = -0.123456789012345;
  original.ground_z_m = 0.25;
  {
    auto o = OpenMigrated(dir.File("c.db"));
    SqliteCameraStore cameras(o->db.get(), &o->mutex);
    SqliteCalibrationStore store(o->db.get(), &o->mutex);
    id = cameras.Create({"yard", "sim://yard", true, "", {}})->id;
    ASSERT_TRUE(store.Add(id, MakeCalibration(1000), "upload", "", true).ok());
    ASSERT_TRUE(store.Add(id, original, "points", R"({"quality":{"rms_px":0.5}})", true).ok());
  }
  auto o = OpenMigrated(dir.File("c.db"));
  SqliteCalibrationStore store(o->db.get(), &o->mutex);
  auto active = store.Active(id);
  ASSERT_TRUE(active.ok()) << active.status().message();
  EXPECT_EQ(active->version, 2);
  EXPECT_EQ(active->method, "points");
  EXPECT_EQ(active->quality_json, R"({"quality":{"rms_px":0.5}})");
  // The JSON text keeps every double exactly.
  EXPECT_EQ(active->calibration.camera.intrinsics.fx, original.camera.intrinsics.fx);
  EXPECT_EQ(active->calibration.camera.distortion.k1, original.camera.distortion.k1);
  EXPECT_EQ(active->calibration.camera.rotation, original.camera.rotation);
  EXPECT_EQ(active->calibration.camera.translation, original.camera.translation);
  EXPECT_EQ(active->calibration.ground_z_m, 0.25);
  EXPECT_EQ(store.History(id)->size(), 2u);
  // Versions go on from where they were.
  EXPECT_EQ(store.Add(id, MakeCalibration(900), "upload", "", true)->version, 3);
}

TEST(SqliteCalibrationStore, TheSchemaAllowsOneActiveVersionPerCamera) {
  testing::TempDir dir;
  auto o = OpenMigrated(dir.File("c.db"));
  SqliteCameraStore cameras(o->db.get(), &o->mutex);
  SqliteCalibrationStore store(o->db.get(), &o->mutex);
  std::int64_t a = cameras.Create({"a", "sim://a", true, "", {}})->id;
  ASSERT_TRUE(store.Add(a, MakeCalibration(1000), "upload", "", true).ok());
  ASSERT_TRUE(store.Add(a, MakeCalibration(1100), "upload", "", false).ok());
  Status s = o->db->Exec("UPDATE calibrations SET active = 1 WHERE version = 2");
  EXPECT_EQ(s.code(), StatusCode::kAlreadyExists) << s.message();
  s = o->db->Exec(
      "INSERT INTO calibrations (camera_id, version, calibration, method, active,"
      " created_at_ms) VALUES (" +
      std::to_string(a) + ", 1, '{}', 'upload', 0, 0)");
  EXPECT_EQ(s.code(), StatusCode::kAlreadyExists) << s.message();  // UNIQUE (camera_id, version)
  s = o->db->Exec(
      "INSERT INTO calibrations (camera_id, version, calibration, method, active,"
      " created_at_ms) VALUES (9999, 1, '{}', 'upload', 0, 0)");
  EXPECT_FALSE(s.ok());  // no such camera: the foreign key
  EXPECT_EQ(store.Active(a)->version, 1);
}

TEST(SqliteCalibrationStore, ARowChangedBehindItsBackIsReportedAsDataLoss) {
  testing::TempDir dir;
  auto o = OpenMigrated(dir.File("c.db"));
  SqliteCameraStore cameras(o->db.get(), &o->mutex);
  SqliteCalibrationStore store(o->db.get(), &o->mutex);
  std::int64_t a = cameras.Create({"a", "sim://a", true, "", {}})->id;
  ASSERT_TRUE(store.Add(a, MakeCalibration(1000), "upload", "", true).ok());
  ASSERT_TRUE(o->db->Exec("UPDATE calibrations SET calibration = '{\"version\": 1}'").ok());
  auto active = store.Active(a);
  EXPECT_EQ(active.status().code(), StatusCode::kDataLoss);
  EXPECT_THAT(active.status().message(), HasSubstr("calibration version 1 of camera"));
}

}  // namespace
}  // namespace campos::server::store
