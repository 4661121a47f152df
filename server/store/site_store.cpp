#include "server/store/site_store.hpp"

#include <nlohmann/json.hpp>

#include "server/store/camera_store.hpp"  // SqliteCameraStore::SystemNowMs

namespace campos::server::store {

using engine::Result;
using engine::Status;

namespace {

// The site is one row (id 1), created by whichever of the areas or the plan comes first.
constexpr const char* kUpsertAreas =
    "INSERT INTO site (id, areas, updated_at_ms) VALUES (1, ?, ?)"
    " ON CONFLICT (id) DO UPDATE SET areas = excluded.areas,"
    " updated_at_ms = excluded.updated_at_ms";
constexpr const char* kUpsertPlan =
    "INSERT INTO site (id, plan, plan_png, updated_at_ms) VALUES (1, ?, ?, ?)"
    " ON CONFLICT (id) DO UPDATE SET plan = excluded.plan, plan_png = excluded.plan_png,"
    " updated_at_ms = excluded.updated_at_ms";

}  // namespace

SqliteSiteStore::SqliteSiteStore(Database* db, Mutex* db_mutex, Clock clock)
    : db_(db),
      mutex_(db_mutex),
      clock_(clock ? std::move(clock) : SqliteCameraStore::SystemNowMs) {}

Result<api::Site> SqliteSiteStore::GetLocked() {
  auto stmt = db_->Prepare("SELECT areas, plan, updated_at_ms FROM site WHERE id = 1");
  if (!stmt.ok()) return stmt.status();
  Result<bool> row = stmt->Step();
  if (!row.ok()) return row.status();
  api::Site site;
  if (!*row) return site;
  // The text was written by this store; a row that no longer parses was changed behind its back.
  nlohmann::json areas = nlohmann::json::parse(stmt->ColumnText(0), nullptr, false);
  if (areas.is_discarded()) return engine::DataLoss("the database's site areas are not JSON");
  try {
    site.areas = api::SiteAreasFromJson(areas);
    if (!stmt->ColumnIsNull(1)) {
      nlohmann::json plan = nlohmann::json::parse(stmt->ColumnText(1));
      site.plan = api::SitePlanFromJson(plan);
    }
  } catch (const nlohmann::json::exception& e) {
    return engine::DataLoss(std::string("the database's site cannot be read: ") + e.what());
  }
  site.updated_at_ms = stmt->ColumnInt(2);
  return site;
}

Result<api::Site> SqliteSiteStore::Get() {
  MutexLock lock(mutex_);
  return GetLocked();
}

Result<api::Site> SqliteSiteStore::UpsertLocked(std::string_view sql,
                                                const std::function<void(Statement*)>& bind) {
  Transaction tx(db_);
  if (!tx.begin_status().ok()) return tx.begin_status();
  auto upsert = db_->Prepare(sql);
  if (!upsert.ok()) return upsert.status();
  bind(&*upsert);
  if (Status s = upsert->Run(); !s.ok()) return s;
  Result<api::Site> site = GetLocked();
  if (!site.ok()) return site.status();
  if (Status s = tx.Commit(); !s.ok()) return s;
  return site;
}

Result<api::Site> SqliteSiteStore::PutAreas(const std::vector<api::SiteArea>& areas) {
  const std::string text = api::SiteAreasToJson(areas).dump();
  MutexLock lock(mutex_);
  return UpsertLocked(kUpsertAreas,
                      [&](Statement* upsert) { upsert->Bind(1, text).Bind(2, clock_()); });
}

Result<api::Site> SqliteSiteStore::PutPlan(const api::SitePlan& plan, const std::string& png) {
  if (png.empty() || plan.width_px <= 0 || plan.height_px <= 0 || !(plan.metres_per_px > 0)) {
    return engine::InvalidArgument("a plan needs its image, a size and a positive scale");
  }
  const std::string text = api::SitePlanToJson(plan).dump();
  MutexLock lock(mutex_);
  return UpsertLocked(kUpsertPlan, [&](Statement* upsert) {
    upsert->Bind(1, text).BindBlob(2, png).Bind(3, clock_());
  });
}

Result<std::string> SqliteSiteStore::PlanPng() {
  MutexLock lock(mutex_);
  auto stmt = db_->Prepare("SELECT plan_png FROM site WHERE id = 1 AND plan_png IS NOT NULL");
  if (!stmt.ok()) return stmt.status();
  Result<bool> row = stmt->Step();
  if (!row.ok()) return row.status();
  if (!*row) return engine::NotFound("the site has no plan image");
  return stmt->ColumnBlob(0);
}

}  // namespace campos::server::store
