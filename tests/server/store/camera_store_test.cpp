// The CameraRepository contract, checked on every implementation: the SQLite store the server
// uses, and the in-memory one the API tests rely on.
#include "server/store/camera_store.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <thread>

#include "tests/server/store/migrated_database.hpp"
#include "tests/support/memory_camera_repository.hpp"
#include "tests/support/temp_dir.hpp"

namespace campos::server::store {
namespace {

using engine::StatusCode;

class CameraStoreFixture {
 public:
  virtual ~CameraStoreFixture() = default;
  virtual api::CameraRepository* repo() = 0;
};

class MemoryCameraStoreFixture : public CameraStoreFixture {
 public:
  api::CameraRepository* repo() override { return &repo_; }

 private:
  testing::MemoryCameraRepository repo_;
};

class SqliteCameraStoreFixture : public CameraStoreFixture {
 public:
  SqliteCameraStoreFixture() {
    store_ =
        std::make_unique<SqliteCameraStore>(db_->db.get(), &db_->mutex, [this] { return ++now_; });
  }
  api::CameraRepository* repo() override { return store_.get(); }

 private:
  testing::TempDir dir_;
  std::unique_ptr<MigratedDatabase> db_ = OpenMigrated(dir_.File("cameras.db"));
  std::int64_t now_ = 1'700'000'000'000;
  std::unique_ptr<SqliteCameraStore> store_;
};

struct CameraStoreFactory {
  std::string name;
  std::function<std::unique_ptr<CameraStoreFixture>()> make;
};
void PrintTo(const CameraStoreFactory& f, std::ostream* os) { *os << f.name; }

class CameraRepositoryContract : public ::testing::TestWithParam<CameraStoreFactory> {
 protected:
  void SetUp() override { fixture_ = GetParam().make(); }
  api::CameraRepository& repo() { return *fixture_->repo(); }

  api::Camera CreateOrDie(std::string name, std::string url = "sim://demo") {
    auto c = repo().Create({std::move(name), std::move(url), true, "", {}});
    EXPECT_TRUE(c.ok()) << c.status().message();
    return c.ok() ? *c : api::Camera{};
  }

  std::unique_ptr<CameraStoreFixture> fixture_;
};

TEST_P(CameraRepositoryContract, CreateAssignsIdsAndTimestamps) {
  api::Camera a = CreateOrDie("a");
  api::Camera b = CreateOrDie("b");
  EXPECT_GT(a.id, 0);
  EXPECT_GT(b.id, a.id);
  EXPECT_EQ(a.created_at_ms, a.updated_at_ms);
  EXPECT_GT(a.created_at_ms, 0);
  auto list = repo().List();
  ASSERT_TRUE(list.ok());
  ASSERT_EQ(list->size(), 2u);
  EXPECT_EQ((*list)[0].name, "a");
  EXPECT_EQ((*list)[1].name, "b");
}

TEST_P(CameraRepositoryContract, EveryChangeMovesTheRevisionOnAndReadsDoNot) {
  std::optional<std::uint64_t> r0 = repo().Revision();
  ASSERT_TRUE(r0.has_value());
  api::Camera a = CreateOrDie("a");
  std::optional<std::uint64_t> r1 = repo().Revision();
  EXPECT_NE(r1, r0);
  ASSERT_TRUE(repo().List().ok());
  ASSERT_TRUE(repo().Get(a.id).ok());
  EXPECT_EQ(repo().Revision(), r1);
  api::CameraPatch patch;
  patch.name = "b";
  ASSERT_TRUE(repo().Update(a.id, patch).ok());
  std::optional<std::uint64_t> r2 = repo().Revision();
  EXPECT_NE(r2, r1);
  ASSERT_TRUE(repo().Delete(a.id).ok());
  EXPECT_NE(repo().Revision(), r2);
}

TEST_P(CameraRepositoryContract, OptionsAreKeptAndReplacedByAPatch) {
  api::CameraCreate create{"a", "sim://demo", true, "", {}};
  create.options = {"mog2", "band", false};
  auto a = repo().Create(create);
  ASSERT_TRUE(a.ok());
  EXPECT_EQ(a->options, create.options);
  EXPECT_EQ(repo().Get(a->id)->options, create.options);
  EXPECT_EQ(CreateOrDie("b").options, api::CameraOptions{});
  api::CameraPatch patch;
  patch.options = api::CameraOptions{"ours", "none", true, 0};
  ASSERT_TRUE(repo().Update(a->id, patch).ok());
  EXPECT_EQ(repo().Get(a->id)->options, *patch.options);
  EXPECT_EQ(repo().Get(a->id)->name, "a");
}

TEST_P(CameraRepositoryContract, TheDetectorIsStoredWithTheOtherOptions) {
  EXPECT_EQ(CreateOrDie("c").options.detector, "hybrid");  // the default
  api::CameraCreate create{"a", "sim://demo", true, "", {}};
  create.options.detector = "motion";
  auto a = repo().Create(create);
  ASSERT_TRUE(a.ok());
  EXPECT_EQ(repo().Get(a->id)->options.detector, "motion");
  for (const char* kind : {"cnn", "hybrid", "motion"}) {
    api::CameraPatch patch;
    patch.options = api::CameraOptions{};
    patch.options->detector = kind;
    patch.options->grey = true;
    ASSERT_TRUE(repo().Update(a->id, patch).ok());
    EXPECT_EQ(repo().Get(a->id)->options.detector, kind);
    EXPECT_TRUE(repo().Get(a->id)->options.grey);
    auto listed = repo().List();
    ASSERT_TRUE(listed.ok());
    auto it = std::find_if(listed->begin(), listed->end(),
                           [&](const api::Camera& c) { return c.id == a->id; });
    ASSERT_NE(it, listed->end());
    EXPECT_EQ(it->options.detector, kind);
  }
}

TEST_P(CameraRepositoryContract, NamesAreUniqueWithoutRegardToCase) {
  CreateOrDie("Lobby");
  auto dup = repo().Create({"LOBBY", "sim://x", true, "", {}});
  ASSERT_FALSE(dup.ok());
  EXPECT_EQ(dup.status().code(), StatusCode::kAlreadyExists);
  EXPECT_EQ(repo().List()->size(), 1u);
}

TEST_P(CameraRepositoryContract, UpdateChangesOnlyGivenFields) {
  api::Camera a = CreateOrDie("a", "rtsp://cam/1");
  api::CameraPatch patch;
  patch.description = "north door";
  patch.enabled = false;
  auto updated = repo().Update(a.id, patch);
  ASSERT_TRUE(updated.ok());
  EXPECT_EQ(updated->name, "a");
  EXPECT_EQ(updated->url, "rtsp://cam/1");
  EXPECT_EQ(updated->description, "north door");
  EXPECT_FALSE(updated->enabled);
  EXPECT_EQ(updated->created_at_ms, a.created_at_ms);
  EXPECT_GT(updated->updated_at_ms, a.updated_at_ms);
  EXPECT_EQ(repo().Get(a.id)->description, "north door");

  auto same = repo().Update(a.id, api::CameraPatch{});
  ASSERT_TRUE(same.ok());
  EXPECT_EQ(same->updated_at_ms, updated->updated_at_ms);
}

TEST_P(CameraRepositoryContract, FailedUpdateChangesNothing) {
  CreateOrDie("a");
  api::Camera b = CreateOrDie("b", "rtsp://cam/b");
  api::CameraPatch patch;
  patch.name = "A";
  patch.url = "rtsp://cam/new";
  auto r = repo().Update(b.id, patch);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kAlreadyExists);
  auto after = repo().Get(b.id);
  EXPECT_EQ(after->name, "b");
  EXPECT_EQ(after->url, "rtsp://cam/b");
  EXPECT_EQ(after->updated_at_ms, b.updated_at_ms);
}

TEST_P(CameraRepositoryContract, RenameToOwnNameInOtherCaseIsAllowed) {
  api::Camera a = CreateOrDie("gate");
  api::CameraPatch patch;
  patch.name = "Gate";
  auto r = repo().Update(a.id, patch);
  ASSERT_TRUE(r.ok()) << r.status().message();
  EXPECT_EQ(r->name, "Gate");
}

TEST_P(CameraRepositoryContract, MissingIdsAreNotFound) {
  EXPECT_EQ(repo().Get(42).status().code(), StatusCode::kNotFound);
  EXPECT_EQ(repo().Update(42, api::CameraPatch{}).status().code(), StatusCode::kNotFound);
  EXPECT_EQ(repo().Delete(42).code(), StatusCode::kNotFound);
}

TEST_P(CameraRepositoryContract, DeletedIdsAreNotReused) {
  api::Camera a = CreateOrDie("a");
  api::Camera b = CreateOrDie("b");
  ASSERT_TRUE(repo().Delete(b.id).ok());
  api::Camera c = CreateOrDie("c");
  EXPECT_GT(c.id, b.id);
  EXPECT_EQ(repo().Get(b.id).status().code(), StatusCode::kNotFound);
  EXPECT_TRUE(repo().Get(a.id).ok());
  CreateOrDie("b");  // the name is free again
}

TEST_P(CameraRepositoryContract, ConcurrentCreatesGetDistinctIds) {
  constexpr int kThreads = 4;
  constexpr int kEach = 25;
  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t) {
    threads.emplace_back([this, t] {
      for (int i = 0; i < kEach; ++i) {
        auto c = repo().Create(
            {"cam-" + std::to_string(t) + "-" + std::to_string(i), "sim://d", true, "", {}});
        EXPECT_TRUE(c.ok()) << c.status().message();
      }
    });
  }
  for (auto& th : threads) th.join();
  auto list = repo().List();
  ASSERT_EQ(list->size(), static_cast<std::size_t>(kThreads * kEach));
  std::set<std::int64_t> ids;
  for (const auto& c : *list) ids.insert(c.id);
  EXPECT_EQ(ids.size(), list->size());
}

INSTANTIATE_TEST_SUITE_P(
    Implementations, CameraRepositoryContract,
    ::testing::Values(
        CameraStoreFactory{"Memory", [] { return std::make_unique<MemoryCameraStoreFixture>(); }},
        CameraStoreFactory{"Sqlite", [] { return std::make_unique<SqliteCameraStoreFixture>(); }}),
    [](const ::testing::TestParamInfo<CameraStoreFactory>& param) { return param.param.name; });

TEST(SqliteCameraStore, SurvivesReopening) {
  testing::TempDir dir;
  std::int64_t id = 0;
  {
    auto opened = OpenMigrated(dir.File("c.db"));
    ASSERT_NE(opened->db, nullptr);
    SqliteCameraStore store(opened->db.get(), &opened->mutex);
    auto c = store.Create({"yard", "rtsp://cam/yard", false, "über die Mauer", {}});
    ASSERT_TRUE(c.ok());
    id = c->id;
  }
  auto opened = OpenMigrated(dir.File("c.db"));
  ASSERT_NE(opened->db, nullptr);
  SqliteCameraStore store(opened->db.get(), &opened->mutex);
  auto c = store.Get(id);
  ASSERT_TRUE(c.ok());
  EXPECT_EQ(c->name, "yard");
  EXPECT_FALSE(c->enabled);
  EXPECT_EQ(c->description, "über die Mauer");
}

}  // namespace
}  // namespace campos::server::store
