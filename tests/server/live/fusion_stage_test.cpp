// FusionStage: scans of two cameras become one world track, published as positions with the
// cameras' ids and the stored id range, then ended; the track writer gets the points.
#include "server/live/fusion_stage.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <chrono>

#include "engine/thread_annotations.hpp"
#include "tests/support/wait_for.hpp"

namespace campos::server {
namespace {

using ::testing::ElementsAre;

double UnixNowS() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

// Keeps what the fusion stage publishes.
class RecordingStream final : public StreamSink {
 public:
  void PublishPositions(const api::PositionsMessage& message) override {
    MutexLock lock(&mutex_);
    positions_.push_back(message);
  }
  void PublishCamera(const api::CameraMessage&) override {}
  void PublishTrackEnd(const api::TrackEndMessage& message) override {
    MutexLock lock(&mutex_);
    ends_.push_back(message);
  }
  StreamSinkStats Stats() const override { return {}; }

  // The last positions message with a target, if any.
  std::optional<api::PositionsMessage> LastWithTargets() const {
    MutexLock lock(&mutex_);
    for (auto it = positions_.rbegin(); it != positions_.rend(); ++it) {
      if (!it->targets.empty()) return *it;
    }
    return std::nullopt;
  }
  std::vector<api::TrackEndMessage> ends() const {
    MutexLock lock(&mutex_);
    return ends_;
  }

 private:
  mutable Mutex mutex_;
  std::vector<api::PositionsMessage> positions_ GUARDED_BY(mutex_);
  std::vector<api::TrackEndMessage> ends_ GUARDED_BY(mutex_);
};

CameraScan ScanOf(std::int64_t camera, double time_s, const Eigen::Vector2d& xy) {
  engine::fuse::WorldObservation o;
  o.time_s = time_s;
  o.camera_id = camera;
  o.local_track_id = 1;
  o.xy_m = xy;
  o.height_m = 1.7;
  CameraScan scan;
  scan.camera_id = camera;
  scan.time_s = time_s;
  scan.observations = {o};
  return scan;
}

TEST(FusionStage, TwoCamerasScansBecomeOneTrackPublishedAndEnded) {
  FusionStageOptions options;
  options.positions_rate_hz = 50;
  options.first_track_id = 100;  // ids continue after the stored ones
  options.fusion.max_gap_s = 0.3;
  InProcessScanBus bus(64);
  RecordingStream stream;
  FusionStage fusion(options, &bus, LiveSinks{.stream = &stream});
  fusion.Start();

  std::optional<api::PositionsMessage> seen;
  ASSERT_TRUE(campos::testing::WaitFor(
      [&] {
        const double t = UnixNowS();
        bus.Publish(ScanOf(7, t, {2.0, 3.0}));
        bus.Publish(ScanOf(3, t, {2.0, 3.0}));
        seen = stream.LastWithTargets();
        return seen.has_value();
      },
      std::chrono::seconds(60), std::chrono::milliseconds(20)));
  ASSERT_EQ(seen->targets.size(), 1u);
  const api::StreamTarget& target = seen->targets[0];
  EXPECT_EQ(target.id, 100);
  EXPECT_THAT(target.cameras, ElementsAre(3, 7));  // ids, ascending
  EXPECT_NEAR(target.x_m, 2.0, 0.05);
  EXPECT_NEAR(target.y_m, 3.0, 0.05);

  // No more scans: the track ends, with every camera that saw it.
  ASSERT_TRUE(campos::testing::WaitFor([&] { return !stream.ends().empty(); }));
  fusion.Stop();
  ASSERT_EQ(stream.ends().size(), 1u);
  EXPECT_EQ(stream.ends()[0].id, 100);
  EXPECT_THAT(stream.ends()[0].cameras, ElementsAre(3, 7));
  const FusionMetrics m = fusion.Stats();
  EXPECT_GT(m.scans, 0);
  EXPECT_EQ(m.scans_dropped, 0);
  EXPECT_EQ(m.tracks_ended, 1);
  EXPECT_GE(m.tracks_confirmed, 1);
}

}  // namespace
}  // namespace campos::server
