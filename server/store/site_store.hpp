// The site (api/site.hpp) on SQLite: one row of the `site` table (migrations/0005_site.sql).
// Thread-safe: one connection behind the mutex the other stores of that connection share.
#pragma once

#include <functional>
#include "engine/thread_annotations.hpp"

#include "api/site.hpp"
#include "server/store/sqlite.hpp"

namespace campos::server::store {

class SqliteSiteStore final : public api::SiteRepository {
 public:
  using Clock = std::function<std::int64_t()>;  // Unix ms; a test passes a fake one

  SqliteSiteStore(Database* db, Mutex* db_mutex, Clock clock = nullptr);

  engine::Result<api::Site> Get() override;
  engine::Result<api::Site> PutAreas(const std::vector<api::SiteArea>& areas) override;
  engine::Result<api::Site> PutPlan(const api::SitePlan& plan, const std::string& png) override;
  engine::Result<std::string> PlanPng() override;

 private:
  engine::Result<api::Site> GetLocked() REQUIRES(mutex_);
  // Runs `sql` with the parameters `bind` gives it and reads the site back, in one transaction.
  engine::Result<api::Site> UpsertLocked(std::string_view sql,
                                         const std::function<void(Statement*)>& bind)
      REQUIRES(mutex_);

  Database* const db_ PT_GUARDED_BY(mutex_);
  Mutex* const mutex_;
  Clock clock_;
};

}  // namespace campos::server::store
