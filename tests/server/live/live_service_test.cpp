// The live service with real threads and real simulated cameras, its stores in memory (and a
// real SQLite file for its points): cameras start, change, stop and go live as the repository
// changes; their calibrated targets reach fusion and the writer; status and snapshots answer.
#include "server/live/live_service.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <thread>

#include "server/cli/demo.hpp"
#include "server/live/notifying_repositories.hpp"
#include "server/store/migrations.hpp"
#include "server/store/sqlite.hpp"
#include "server/store/track_writer.hpp"
#include "tests/support/memory_calibration_repository.hpp"
#include "tests/support/memory_camera_repository.hpp"
#include "tests/support/temp_dir.hpp"
#include "tests/support/wait_for.hpp"

namespace campos::server {
namespace {

using ::testing::HasSubstr;
using Clock = std::chrono::steady_clock;

using ::campos::testing::WaitFor;

class LiveServiceTest : public ::testing::Test {
 protected:
  LiveServiceTest() : logger_(LogLevel::kError) {}

  void Start(store::TrackWriter* writer = nullptr) {
    LiveServiceOptions options;
    options.workers = 2;
    live_ = std::make_unique<LiveService>(options, &cameras_, &calibrations_,
                                          LiveSinks{nullptr, writer}, &logger_);
    live_->Start();
  }

  api::CameraState StateOf(std::int64_t id) {
    auto s = live_->Status(id);
    return s.ok() ? s->state : api::CameraState::kConnecting;
  }

  Logger logger_;
  testing::MemoryCameraRepository store_;
  testing::MemoryCalibrationRepository calibration_store_{&store_};
  NotifyingCameraRepository cameras_{&store_,
                                     [this](std::int64_t id) { live_->CameraChanged(id); }};
  NotifyingCalibrationRepository calibrations_{
      &calibration_store_, [this](std::int64_t id) { live_->CameraChanged(id); }};
  std::unique_ptr<LiveService> live_;
};

TEST_F(LiveServiceTest, CamerasFollowTheRepositoryLive) {
  Start();
  auto cam = cameras_.Create({"one", "sim://demo?camera=cam1&cameras=1&targets=2", true, "", {}});
  ASSERT_TRUE(cam.ok());
  ASSERT_TRUE(WaitFor([&] {
    auto s = live_->Status(cam->id);
    return s.ok() && s->state == api::CameraState::kStreaming && s->frames_processed > 3;
  }));
  auto status = live_->Status(cam->id);
  EXPECT_FALSE(status->positioning);
  EXPECT_THAT(status->positioning_error, HasSubstr("no calibration"));
  EXPECT_EQ(live_->FrameSize(cam->id), std::make_pair(768, 576));
  auto jpeg = live_->SnapshotJpeg(cam->id, true);
  ASSERT_TRUE(jpeg.ok()) << jpeg.status().ToString();
  EXPECT_EQ(static_cast<unsigned char>((*jpeg)[0]), 0xFF);

  // Disabled: it stops and says so.
  api::CameraPatch off;
  off.enabled = false;
  ASSERT_TRUE(cameras_.Update(cam->id, off).ok());
  EXPECT_TRUE(WaitFor([&] { return StateOf(cam->id) == api::CameraState::kDisabled; }));
  // A URL that cannot work fails alone, with the reason.
  auto bad = cameras_.Create({"bad", "sim://demo?camera=nobody", true, "", {}});
  ASSERT_TRUE(bad.ok());
  EXPECT_TRUE(WaitFor([&] { return StateOf(bad->id) == api::CameraState::kFailed; }));
  EXPECT_THAT(live_->Status(bad->id)->last_error, HasSubstr("nobody"));
  // Enabled again: it streams again.
  api::CameraPatch on;
  on.enabled = true;
  ASSERT_TRUE(cameras_.Update(cam->id, on).ok());
  EXPECT_TRUE(WaitFor([&] {
    auto s = live_->Status(cam->id);
    return s.ok() && s->state == api::CameraState::kStreaming && s->frames_processed > 0;
  }));
  // New options restart it with them.
  const long processed = live_->Status(cam->id)->frames_processed;
  api::CameraPatch grey;
  grey.options = api::CameraOptions{"mog2", "none", false, 0};
  ASSERT_TRUE(cameras_.Update(cam->id, grey).ok());
  EXPECT_TRUE(WaitFor([&] {
    auto s = live_->Status(cam->id);
    return s.ok() && s->frames_processed < processed;
  })) << "new options did not restart the camera";
  EXPECT_TRUE(WaitFor([&] {
    auto s = live_->Status(cam->id);
    return s.ok() && s->state == api::CameraState::kStreaming && s->frames_processed > 2;
  }));
  // Deleted: gone.
  ASSERT_TRUE(cameras_.Delete(cam->id).ok());
  EXPECT_TRUE(WaitFor([&] { return !live_->Status(cam->id).ok(); }));
  EXPECT_THAT(live_->PrometheusMetrics(),
              HasSubstr("campos_camera_up{camera=\"" + std::to_string(bad->id) + "\""));
  live_->Stop();
}

TEST_F(LiveServiceTest, CalibratedCamerasReachTheWriterAndActivationRestartsThem) {
  testing::TempDir dir;
  const std::string path = dir.File("live.db");
  {
    auto db = store::Database::Open(path);
    ASSERT_TRUE(db.ok());
    ASSERT_TRUE(store::ApplyMigrations(db->get(), store::BuiltinMigrations()).ok());
  }
  auto writer = store::TrackWriter::Open(path, {}, &logger_);
  ASSERT_TRUE(writer.ok()) << writer.status().ToString();
  auto demo = cli::SetUpDemo(&store_, &calibration_store_, nullptr, "");
  ASSERT_TRUE(demo.ok()) << demo.status().ToString();
  EXPECT_EQ(demo->cameras, 4);
  EXPECT_FALSE(demo->pets);
  Start(writer->get());
  // Generous for the sanitizer builds (12 s under ThreadSanitizer on 2 cores).
  ASSERT_TRUE(WaitFor(
      [&] {
        (*writer)->Flush();
        return (*writer)->Stats().points_written > 0;
      },
      std::chrono::seconds(300)))
      << live_->PrometheusMetrics();
  auto status = live_->Status(1);
  ASSERT_TRUE(status.ok());
  EXPECT_TRUE(status->positioning) << status->positioning_error;
  // A new calibration activated restarts that camera with it.
  auto active = calibration_store_.Active(1);
  ASSERT_TRUE(active.ok());
  const long before = live_->Status(1)->frames_processed;
  ASSERT_TRUE(calibrations_.Add(1, active->calibration, "upload", "", true).ok());
  EXPECT_TRUE(WaitFor([&] {
    auto s = live_->Status(1);
    return s.ok() && s->frames_processed < before;
  })) << "camera 1 was not restarted";
  live_->Stop();
  (*writer)->Stop();
  EXPECT_EQ((*writer)->Stats().write_errors, 0);
}

}  // namespace
}  // namespace campos::server
