// A CameraCapture on a real RTSP server (tests/support/rtsp_server, gst-rtsp-server) on
// 127.0.0.1: it streams, loses the server when it is killed, and streams again once it is back.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <thread>

#include "server/live/ingest/camera_capture.hpp"
#include "tests/support/rtsp_fixture.hpp"
#include "tests/support/wait_for.hpp"

namespace campos::server::ingest {
namespace {

using api::CameraState;
using Clock = std::chrono::steady_clock;

using ::campos::testing::WaitFor;

TEST(RtspCaptureTest, ReconnectsWhenTheServerIsKilledAndRestarted) {
  std::string failure;
  auto server = campos::testing::RtspServer::Start("test", "", &failure);
  ASSERT_NE(server, nullptr) << failure;

  std::mutex mutex;
  std::vector<CameraState> states;
  long frames_seen = 0;
  CaptureOptions options;
  options.backoff_initial_s = 0.2;
  options.backoff_max_s = 1;
  CameraCapture capture(
      server->url(), options,
      [&](Frame&& frame) {
        std::lock_guard lock(mutex);
        EXPECT_EQ(frame.seq, frames_seen);
        EXPECT_FALSE(frame.image.empty());
        ++frames_seen;
      },
      [&](CameraState state, const std::string&) {
        std::lock_guard lock(mutex);
        states.push_back(state);
      },
      nullptr);
  capture.Start();

  ASSERT_TRUE(WaitFor([&] { return capture.Snapshot().frames_in >= 10; }, std::chrono::seconds(60)))
      << "state " << static_cast<int>(capture.Snapshot().state) << ": "
      << capture.Snapshot().last_error;
  CaptureSnapshot streaming = capture.Snapshot();
  EXPECT_EQ(streaming.state, CameraState::kStreaming);
  EXPECT_EQ(streaming.width, 768);
  EXPECT_EQ(streaming.height, 576);

  server->Kill();
  ASSERT_TRUE(WaitFor(
      [&] {
        CaptureSnapshot s = capture.Snapshot();
        return s.state == CameraState::kReconnecting && !s.last_error.empty();
      },
      std::chrono::seconds(60)));
  long frames_at_loss = capture.Snapshot().frames_in;

  ASSERT_TRUE(server->Restart(&failure)) << failure;
  ASSERT_TRUE(WaitFor([&] { return capture.Snapshot().frames_in >= frames_at_loss + 10; },
                      std::chrono::seconds(90)))
      << capture.Snapshot().last_error;
  CaptureSnapshot resumed = capture.Snapshot();
  EXPECT_EQ(resumed.state, CameraState::kStreaming);
  EXPECT_GE(resumed.reconnects, 1);
  capture.Stop();

  std::lock_guard lock(mutex);
  EXPECT_EQ(frames_seen, resumed.frames_in);
  ASSERT_GE(states.size(), 4u);
  EXPECT_EQ(states.front(), CameraState::kConnecting);
  EXPECT_NE(std::find(states.begin(), states.end(), CameraState::kReconnecting), states.end());
  EXPECT_EQ(states.back(), CameraState::kStreaming);
}

}  // namespace
}  // namespace campos::server::ingest
