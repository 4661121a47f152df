// The running cameras' resources without sockets: status, snapshot and /metrics answer from the
// LiveView, a camera the repository lacks is 404, one it has but the service does not run yet
// is 503, and bad query values are 400.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "api/api.hpp"
#include "tests/support/fake_live_view.hpp"
#include "tests/support/memory_camera_repository.hpp"

namespace campos::api {
namespace {

using ::testing::HasSubstr;

class LiveResourceTest : public ::testing::Test {
 protected:
  LiveResourceTest() {
    ApiServices services;
    services.cameras = &cameras_;
    services.live = &live_;
    api_ = std::make_unique<Api>(services, ApiOptions{});
    id_ = cameras_.Create({"lobby", "sim://demo", true, "", {}})->id;
  }

  Response Get(std::string target) {
    Request r;
    r.method = "GET";
    r.target = std::move(target);
    return api_->Handle(r);
  }

  testing::MemoryCameraRepository cameras_;
  testing::FakeLiveView live_;
  std::unique_ptr<Api> api_;
  std::int64_t id_ = 0;
};

TEST_F(LiveResourceTest, StatusAnswersFromTheLiveView) {
  CameraStatus s;
  s.id = id_;
  s.state = CameraState::kReconnecting;
  s.last_error = "connection refused; next try in 2 s";
  s.width = 768;
  s.height = 576;
  s.frames_in = 250;
  s.frames_processed = 240;
  s.frames_dropped = 10;
  s.reconnects = 3;
  s.processing_ms = 2.5;
  s.failure = "refused";
  s.failures = {{"refused", 3}, {"timeout", 0}};
  live_.SetStatus(s);
  Response r = Get("/api/v1/cameras/" + std::to_string(id_) + "/status");
  ASSERT_EQ(r.status, 200) << r.body;
  auto j = nlohmann::json::parse(r.body);
  EXPECT_EQ(j["state"], "reconnecting");
  EXPECT_EQ(j["last_error"], "connection refused; next try in 2 s");
  EXPECT_EQ(j["frame_size"]["width"], 768);
  EXPECT_EQ(j["frames_dropped"], 10);
  EXPECT_EQ(j["reconnects"], 3);
  EXPECT_DOUBLE_EQ(j["processing_ms"].get<double>(), 2.5);
  EXPECT_EQ(j["failure"], "refused");
  EXPECT_EQ(j["failures"], nlohmann::json({{"refused", 3}, {"timeout", 0}}));

  s.last_error.clear();  // streaming again: no error, no class
  s.failure.clear();
  live_.SetStatus(s);
  j = nlohmann::json::parse(Get("/api/v1/cameras/" + std::to_string(id_) + "/status").body);
  EXPECT_TRUE(j["failure"].is_null());
  EXPECT_EQ(j["failures"]["refused"], 3);
}

TEST_F(LiveResourceTest, UnknownCameraIs404AndNotYetRunningIs503) {
  EXPECT_EQ(Get("/api/v1/cameras/999/status").status, 404);
  EXPECT_EQ(Get("/api/v1/cameras/abc/status").status, 404);
  EXPECT_EQ(Get("/api/v1/cameras/" + std::to_string(id_) + "/status").status, 503);
  EXPECT_EQ(Get("/api/v1/cameras/" + std::to_string(id_) + "/snapshot.jpg").status, 503);
}

TEST_F(LiveResourceTest, SnapshotIsJpegWithTheOverlayAskedFor) {
  CameraStatus s;
  s.id = id_;
  live_.SetStatus(s);
  const std::string base = "/api/v1/cameras/" + std::to_string(id_) + "/snapshot.jpg";
  Response none = Get(base);
  EXPECT_EQ(none.status, 503);
  EXPECT_THAT(none.body, HasSubstr("no frame yet"));
  live_.SetSnapshot(id_, "\xFF\xD8jpeg");
  Response plain = Get(base);
  ASSERT_EQ(plain.status, 200);
  EXPECT_EQ(plain.content_type, "image/jpeg");
  EXPECT_EQ(plain.body, "\xFF\xD8jpeg");
  EXPECT_EQ(live_.last_overlay(), false);
  EXPECT_EQ(Get(base + "?overlay=true").status, 200);
  EXPECT_EQ(live_.last_overlay(), true);
  Response bad = Get(base + "?overlay=maybe");
  EXPECT_EQ(bad.status, 400);
  EXPECT_THAT(bad.body, HasSubstr("overlay"));
}

TEST_F(LiveResourceTest, WithATokenTheSnapshotNeedsIt) {
  ApiServices services;
  services.cameras = &cameras_;
  services.live = &live_;
  Api guarded(services, ApiOptions{"s3cret"});
  CameraStatus s;
  s.id = id_;
  live_.SetStatus(s);
  live_.SetSnapshot(id_, "\xFF\xD8jpeg");
  Request r;
  r.method = "GET";
  r.target = "/api/v1/cameras/" + std::to_string(id_) + "/snapshot.jpg?overlay=true";
  Response refused = guarded.Handle(r);
  EXPECT_EQ(refused.status, 401);
  EXPECT_EQ(refused.content_type, "application/problem+json");
  EXPECT_THAT(refused.body, ::testing::Not(HasSubstr("jpeg")));
  r.headers.emplace_back("Authorization", "Bearer s3creT");
  EXPECT_EQ(guarded.Handle(r).status, 401);
  r.headers.back().second = "bearer s3cret";
  Response ok = guarded.Handle(r);
  EXPECT_EQ(ok.status, 200);
  EXPECT_EQ(ok.body, "\xFF\xD8jpeg");
  // The camera's status and the metrics stay readable, as every other GET.
  r.headers.clear();
  r.target = "/api/v1/cameras/" + std::to_string(id_) + "/status";
  EXPECT_EQ(guarded.Handle(r).status, 200);
}

TEST_F(LiveResourceTest, MetricsAreThePrometheusText) {
  live_.SetMetrics("campos_camera_up{camera=\"1\"} 1\n");
  Response r = Get("/metrics");
  ASSERT_EQ(r.status, 200);
  EXPECT_THAT(r.content_type, HasSubstr("text/plain; version=0.0.4"));
  EXPECT_EQ(r.body, "campos_camera_up{camera=\"1\"} 1\n");
}

}  // namespace
}  // namespace campos::api
