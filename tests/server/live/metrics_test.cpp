// The Prometheus text: its exact lines (dashboards and alerts match them byte for byte), label
// escaping, and the sinks' families only when the sinks are there.
#include "server/live/metrics.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace campos::server {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

CameraMetrics Camera() {
  CameraMetrics c;
  c.id = 7;
  c.name = "gate \"north\"\nA\\B";
  c.status.state = api::CameraState::kStreaming;
  c.status.frames_in = 12;
  c.status.fps_in = 12.5;
  c.status.tracks = 2;
  c.status.failures = {{"refused", 3}, {"timeout", 0}};
  return c;
}

TEST(PrometheusText, CamerasAndFusionWithoutSinks) {
  FusionMetrics f;
  f.scans = 40;
  f.scans_dropped = 1;
  f.targets = 2;
  f.latency_p50_ms = 80.5;
  f.latency_p99_ms = 120;
  const std::string text = PrometheusText({Camera()}, f, std::nullopt, std::nullopt);
  const std::string labels = R"(camera="7",name="gate \"north\"\nA\\B")";
  EXPECT_THAT(text, HasSubstr("# HELP campos_camera_up 1 while the camera streams\n"
                              "# TYPE campos_camera_up gauge\ncampos_camera_up{" +
                              labels + "} 1\n"));
  EXPECT_THAT(text, HasSubstr("campos_camera_frames_in_total{" + labels + "} 12\n"));
  EXPECT_THAT(text, HasSubstr("campos_camera_fps_in{" + labels + "} 12.5\n"));
  EXPECT_THAT(text, HasSubstr("campos_camera_tracks{" + labels + "} 2\n"));
  EXPECT_THAT(text, HasSubstr("campos_camera_stream_failures_total{" + labels +
                              ",reason=\"refused\"} 3\n"));
  EXPECT_THAT(text, HasSubstr("# TYPE campos_fusion_scans_total counter\n"
                              "campos_fusion_scans_total 40\n"));
  EXPECT_THAT(text, HasSubstr("campos_fusion_scans_dropped_total 1\n"));
  EXPECT_THAT(text, HasSubstr("campos_fusion_targets 2\n"));
  EXPECT_THAT(text, HasSubstr("# TYPE campos_stream_latency_ms summary\n"
                              "campos_stream_latency_ms{quantile=\"0.5\"} 80.5\n"
                              "campos_stream_latency_ms{quantile=\"0.99\"} 120\n"));
  EXPECT_THAT(text, Not(HasSubstr("campos_ws_")));
  EXPECT_THAT(text, Not(HasSubstr("campos_db_")));
}

TEST(PrometheusText, TheStreamsAndTheWritersFamilies) {
  StreamSinkStats h;
  h.clients = 3;
  h.clients_total = 9;
  h.positions_coalesced = 5;
  store::TrackWriterStats w;
  w.points_written = 1234567;
  w.last_error = "disk full";
  w.p99_write_ms = 4.25;
  const std::string text = PrometheusText({}, {}, h, w);
  EXPECT_THAT(text, HasSubstr("# HELP campos_ws_clients WebSocket clients connected\n"
                              "# TYPE campos_ws_clients gauge\ncampos_ws_clients 3\n"));
  EXPECT_THAT(text, HasSubstr("campos_ws_clients_total 9\n"));
  EXPECT_THAT(text, HasSubstr("campos_ws_positions_coalesced_total 5\n"));
  EXPECT_THAT(text, HasSubstr("campos_db_points_written_total 1234567\n"));
  EXPECT_THAT(text, HasSubstr("campos_db_write_failing 1\n"));
  EXPECT_THAT(text, HasSubstr("campos_db_write_ms{quantile=\"0.99\"} 4.25\n"));
  // No camera: each camera family still has its header, and no series.
  EXPECT_THAT(text, HasSubstr("# TYPE campos_camera_up gauge\n# HELP campos_camera_positioning"));
}

}  // namespace
}  // namespace campos::server
