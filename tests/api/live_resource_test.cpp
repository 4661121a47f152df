// The running cameras' resources without sockets: status, snapshot and /metrics answer from the
// LiveView, a camera the repository lacks is 404, one it has but the service does not run yet
// is 503, and bad query values are 400. The live MJPEG's answer and its parts, polled as the
// transport would.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <set>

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
    api_ = WithToken("");
    id_ = cameras_.Create({"lobby", "sim://demo", true, "", {}})->id;
  }

  // An Api over this test's cameras and live view; `token` empty: none.
  std::unique_ptr<Api> WithToken(std::string token) {
    ApiServices services;
    services.cameras = &cameras_;
    services.live = &live_;
    return std::make_unique<Api>(services, ApiOptions::WithTokens({std::move(token), ""}));
  }

  // The live service runs the test's camera.
  void Run() {
    CameraStatus s;
    s.id = id_;
    live_.SetStatus(s);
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

TEST_F(LiveResourceTest, AStatusErrorThatEchoesThePasswordIsScrubbed) {
  std::int64_t id =
      cameras_.Create({"door", "rtsp://admin:hunter%232@10.0.0.5/s", true, "", {}})->id;
  CameraStatus s;
  s.id = id;
  s.state = CameraState::kReconnecting;
  s.last_error = "cannot open rtsp://admin:hunter%232@10.0.0.5/s: 401 (hunter#2 refused)";
  s.positioning_error = "hunter#2";
  live_.SetStatus(s);
  Response r = Get("/api/v1/cameras/" + std::to_string(id) + "/status");
  ASSERT_EQ(r.status, 200) << r.body;
  nlohmann::json j = nlohmann::json::parse(r.body);
  EXPECT_EQ(j["last_error"], "cannot open rtsp://admin:***@10.0.0.5/s: 401 (*** refused)");
  EXPECT_EQ(j["positioning_error"], "***");
  EXPECT_THAT(r.body, ::testing::Not(HasSubstr("hunter")));
}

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

// The detector running and why it is not the one asked for; the answer has exactly the fields
// of the CameraStatus schema.
TEST_F(LiveResourceTest, StatusSaysTheDetectorRunningAndWhyNotTheOneAskedFor) {
  CameraStatus s;
  s.id = id_;
  s.state = CameraState::kStreaming;
  s.detector = "motion";
  s.detector_note =
      "the model /usr/local/share/campos/models/nanodet-g.onnx is missing: running motion";
  live_.SetStatus(s);
  Response r = Get("/api/v1/cameras/" + std::to_string(id_) + "/status");
  ASSERT_EQ(r.status, 200) << r.body;
  auto j = nlohmann::json::parse(r.body);
  EXPECT_EQ(j["detector"], "motion");
  EXPECT_EQ(j["detector_note"], s.detector_note);
  const auto& schema = OpenApiDocument()["components"]["schemas"]["CameraStatus"];
  std::set<std::string> want, got;
  for (const auto& [k, v] : schema["properties"].items()) want.insert(k);
  for (const auto& [k, v] : j.items()) got.insert(k);
  EXPECT_EQ(got, want);

  s.detector = "hybrid";  // the kind asked for is running: no note
  s.detector_note.clear();
  live_.SetStatus(s);
  j = nlohmann::json::parse(Get("/api/v1/cameras/" + std::to_string(id_) + "/status").body);
  EXPECT_EQ(j["detector"], "hybrid");
  EXPECT_EQ(j["detector_note"], "");
}

// A camera stored but not started yet (just added) is connecting; its picture is not there yet.
TEST_F(LiveResourceTest, UnknownCameraIs404AndNotYetRunningIsConnecting) {
  EXPECT_EQ(Get("/api/v1/cameras/999/status").status, 404);
  EXPECT_EQ(Get("/api/v1/cameras/abc/status").status, 404);
  Response starting = Get("/api/v1/cameras/" + std::to_string(id_) + "/status");
  ASSERT_EQ(starting.status, 200) << starting.body;
  nlohmann::json j = nlohmann::json::parse(starting.body);
  EXPECT_EQ(j["state"], "connecting");
  EXPECT_EQ(j["frames_in"], 0);
  EXPECT_EQ(j["positioning"], false);
  EXPECT_EQ(j["detector"], "hybrid");  // what its options ask for, until it runs
  EXPECT_EQ(j["detector_note"], "");
  EXPECT_EQ(Get("/api/v1/cameras/" + std::to_string(id_) + "/snapshot.jpg").status, 503);
}

TEST_F(LiveResourceTest, SnapshotIsJpegWithTheOverlayAskedFor) {
  Run();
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
  std::unique_ptr<Api> api = WithToken("s3cret");
  const Api& guarded = *api;
  Run();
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
  // The camera's status needs it too, as every read does when the server has a token.
  r.target = "/api/v1/cameras/" + std::to_string(id_) + "/status";
  EXPECT_EQ(guarded.Handle(r).status, 200);
  r.headers.clear();
  EXPECT_EQ(guarded.Handle(r).status, 401);
}

TEST_F(LiveResourceTest, LiveMjpegStreamsNewFramesOnly) {
  Run();
  const std::string base = "/api/v1/cameras/" + std::to_string(id_) + "/live.mjpeg";
  Response r = Get(base + "?fps=2.5&overlay=true");
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_EQ(r.content_type, "multipart/x-mixed-replace; boundary=campos-mjpeg-frame");
  EXPECT_EQ(r.body, "--campos-mjpeg-frame\r\n");
  ASSERT_TRUE(r.stream);
  EXPECT_DOUBLE_EQ(r.stream->parts_per_second(), 2.5);
  PartStream::Part part;
  EXPECT_EQ(r.stream->Next(&part), PartStream::Poll::kNothingNew);  // no frame yet
  live_.SetSnapshot(id_, "\xFF\xD8one");
  ASSERT_EQ(r.stream->Next(&part), PartStream::Poll::kPart);
  EXPECT_EQ(part.head, "Content-Type: image/jpeg\r\nContent-Length: 5\r\n\r\n");
  EXPECT_EQ(*part.body, "\xFF\xD8one");
  EXPECT_EQ(part.tail, "\r\n--campos-mjpeg-frame\r\n");
  EXPECT_EQ(live_.last_overlay(), true);
  EXPECT_EQ(r.stream->Next(&part), PartStream::Poll::kNothingNew);  // the same frame
  // Not running for a moment (a restart): it waits. Deleted: it ends.
  live_.Remove(id_);
  EXPECT_EQ(r.stream->Next(&part), PartStream::Poll::kNothingNew);
  ASSERT_TRUE(cameras_.Delete(id_).ok());
  EXPECT_EQ(r.stream->Next(&part), PartStream::Poll::kEnd);
  // A camera the service does not run yet: 503, as for the snapshot.
  const std::int64_t hall = cameras_.Create({"hall", "sim://demo", true, "", {}})->id;
  Response later = Get("/api/v1/cameras/" + std::to_string(hall) + "/live.mjpeg");
  EXPECT_EQ(later.status, 503);
  EXPECT_FALSE(later.stream);
}

TEST_F(LiveResourceTest, LiveMjpegRefusesBadParameters) {
  Run();
  const std::string base = "/api/v1/cameras/" + std::to_string(id_) + "/live.mjpeg";
  Response fine = Get(base);
  ASSERT_TRUE(fine.stream);
  EXPECT_DOUBLE_EQ(fine.stream->parts_per_second(), 5);
  for (std::string q : {"?fps=0", "?fps=0.09", "?fps=10.01", "?fps=1e3", "?fps=x", "?fps=inf"}) {
    Response r = Get(base + q);
    EXPECT_EQ(r.status, 400) << q;
    EXPECT_FALSE(r.stream) << q;
    EXPECT_EQ(nlohmann::json::parse(r.body)["field"], "fps") << q;
  }
  EXPECT_EQ(nlohmann::json::parse(Get(base + "?overlay=2").body)["field"], "overlay");
  EXPECT_EQ(nlohmann::json::parse(Get(base + "?camera=1").body)["field"], "camera");
  EXPECT_EQ(Get("/api/v1/cameras/999/live.mjpeg").status, 404);
}

TEST_F(LiveResourceTest, WithATokenTheLiveMjpegTakesItFromTheQuery) {
  std::unique_ptr<Api> api = WithToken("s3cret");
  const Api& guarded = *api;
  Run();
  Request r;
  r.method = "GET";
  const std::string base = "/api/v1/cameras/" + std::to_string(id_) + "/live.mjpeg";
  r.target = base;
  Response refused = guarded.Handle(r);
  EXPECT_EQ(refused.status, 401);
  EXPECT_FALSE(refused.stream);
  EXPECT_THAT(refused.body, HasSubstr("?token="));
  r.target = base + "?token=s3cre";
  EXPECT_EQ(guarded.Handle(r).status, 401);
  r.target = base + "?token=s3cret%";  // a malformed escape is no token
  EXPECT_EQ(guarded.Handle(r).status, 401);
  r.target = base + "?fps=1&token=s3cret";
  EXPECT_EQ(guarded.Handle(r).status, 200);
  r.target = base + "?token=%733cret";  // percent-encoded
  EXPECT_EQ(guarded.Handle(r).status, 200);
  r.target = base;
  r.headers.emplace_back("Authorization", "Bearer s3cret");
  EXPECT_EQ(guarded.Handle(r).status, 200);
}

// ?token= is decoded as every query is: '+' is a space, so a token with a plus sign is sent as
// %2B (as encodeURIComponent writes it).
TEST_F(LiveResourceTest, ALiveMjpegTokenWithAPlusSignIsSentAs2B) {
  std::unique_ptr<Api> guarded = WithToken("s3+cret");
  Run();
  Request r;
  r.method = "GET";
  const std::string base = "/api/v1/cameras/" + std::to_string(id_) + "/live.mjpeg";
  r.target = base + "?token=s3%2Bcret";
  EXPECT_EQ(guarded->Handle(r).status, 200);
  r.target = base + "?token=s3+cret";
  EXPECT_EQ(guarded->Handle(r).status, 401);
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
