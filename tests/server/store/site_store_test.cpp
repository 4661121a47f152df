// The site on a real SQLite file: empty at first, areas and plan stored and kept across a reopen,
// one replaced without touching the other.
#include "server/store/site_store.hpp"

#include <gtest/gtest.h>

#include "tests/server/store/migrated_database.hpp"
#include "tests/support/temp_dir.hpp"

namespace campos::server::store {
namespace {

struct OpenSite {
  std::unique_ptr<MigratedDatabase> migrated;
  std::unique_ptr<SqliteSiteStore> store;
};

std::unique_ptr<OpenSite> Open(const std::string& path) {
  auto out = std::make_unique<OpenSite>();
  out->migrated = OpenMigrated(path);
  out->store = std::make_unique<SqliteSiteStore>(out->migrated->db.get(), &out->migrated->mutex,
                                                 [] { return std::int64_t{1766275200000}; });
  return out;
}

TEST(SqliteSiteStore, StoresAreasAndPlanAcrossAReopen) {
  testing::TempDir dir;
  const std::string path = dir.File("site.db");
  const std::vector<api::SiteArea> areas = {{"yard", {{0, 0}, {20, 0}, {20, 15}, {0, 15}}},
                                            {"hall", {{30, 0}, {40, 0}, {35, 8.25}}}};
  api::SitePlan plan;
  plan.metres_per_px = 0.05;
  plan.anchor_px = {1, 2};
  plan.anchor_m = {-10.5, 25.25};
  plan.width_px = 800;
  plan.height_px = 700;
  plan.source = "test";
  const std::string png("\x89PNG\r\n\x1a\n\0\0\0binary", 18);
  {
    auto site = Open(path);
    auto empty = site->store->Get();
    ASSERT_TRUE(empty.ok()) << empty.status().ToString();
    EXPECT_TRUE(empty->areas.empty());
    EXPECT_FALSE(empty->plan);
    EXPECT_EQ(site->store->PlanPng().status().code(), engine::StatusCode::kNotFound);
    ASSERT_TRUE(site->store->PutAreas(areas).ok());
    ASSERT_TRUE(site->store->PutPlan(plan, png).ok());
    EXPECT_FALSE(site->store->PutPlan(plan, "").ok());  // refused: the stored plan stays
  }
  auto site = Open(path);
  auto got = site->store->Get();
  ASSERT_TRUE(got.ok()) << got.status().ToString();
  EXPECT_EQ(got->areas, areas);
  ASSERT_TRUE(got->plan);
  EXPECT_EQ(*got->plan, plan);
  EXPECT_EQ(got->updated_at_ms, 1766275200000);
  auto bytes = site->store->PlanPng();
  ASSERT_TRUE(bytes.ok());
  EXPECT_EQ(*bytes, png);  // binary, NULs included
  // New areas leave the plan; none at all is a site without areas.
  ASSERT_TRUE(site->store->PutAreas({}).ok());
  got = site->store->Get();
  EXPECT_TRUE(got->areas.empty());
  EXPECT_TRUE(got->plan);
}

}  // namespace
}  // namespace campos::server::store
