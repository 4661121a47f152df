// An in-memory SiteRepository for the API's tests.
#pragma once

#include "api/site.hpp"
#include "engine/thread_annotations.hpp"

namespace campos::testing {

class MemorySiteRepository final : public api::SiteRepository {
 public:
  engine::Result<api::Site> Get() override {
    MutexLock lock(&mutex_);
    return site_;
  }
  engine::Result<api::Site> PutAreas(const std::vector<api::SiteArea>& areas) override {
    MutexLock lock(&mutex_);
    site_.areas = areas;
    site_.updated_at_ms = ++clock_;
    return site_;
  }
  engine::Result<api::Site> PutPlan(const api::SitePlan& plan, const std::string& png) override {
    MutexLock lock(&mutex_);
    site_.plan = plan;
    png_ = png;
    site_.updated_at_ms = ++clock_;
    return site_;
  }
  engine::Result<std::string> PlanPng() override {
    MutexLock lock(&mutex_);
    if (!site_.plan) return engine::NotFound("the site has no plan image");
    return png_;
  }

 private:
  Mutex mutex_;
  api::Site site_ GUARDED_BY(mutex_);
  std::string png_ GUARDED_BY(mutex_);
  std::int64_t clock_ GUARDED_BY(mutex_) = 1700000000000;
};

}  // namespace campos::testing
