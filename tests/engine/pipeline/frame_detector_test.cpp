// The detection stage's kinds and the hybrid's scheduling: when the CNN runs follows the frames'
// timestamps (so the camera's frame rate), exactly every k-th frame at a steady rate, without
// drift when the timestamps jitter, and at once again when a source restarts; the motion kind
// gives the tracker the background model's boxes and never needs a model.
#include "engine/pipeline/frame_detector.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <random>

#include "engine/sim/live_scene.hpp"

namespace campos::engine::pipeline {
namespace {

using ::testing::HasSubstr;

// The frames, from 0, on which a schedule of `hz` runs over `frames` frames at `fps`.
std::vector<int> RunsAt(double hz, double fps, int frames, double jitter_s = 0, int seed = 1) {
  CnnSchedule schedule(hz);
  std::mt19937 random(static_cast<unsigned>(seed));
  std::uniform_real_distribution<double> noise(-jitter_s, jitter_s);
  std::vector<int> runs;
  for (int k = 0; k < frames; ++k) {
    const double t = 1000.0 + k / fps + (jitter_s > 0 ? noise(random) : 0.0);
    if (schedule.Due(t)) runs.push_back(k);
  }
  return runs;
}

std::vector<int> Every(int step, int frames) {
  std::vector<int> v;
  for (int k = 0; k < frames; k += step) v.push_back(k);
  return v;
}

TEST(CnnSchedule, RunsEveryKthFrameOfASteadyStream) {
  EXPECT_EQ(RunsAt(2.5, 10, 40), Every(4, 40));     // PETS: 10 fps
  EXPECT_EQ(RunsAt(2.5, 25, 100), Every(10, 100));  // a 25 fps camera
  EXPECT_EQ(RunsAt(5, 25, 100), Every(5, 100));
  // At or under the CNN's rate: every frame.
  EXPECT_EQ(RunsAt(2.5, 2.5, 12), Every(1, 12));
  EXPECT_EQ(RunsAt(10, 5, 12), Every(1, 12));
}

TEST(CnnSchedule, KeepsItsRateWhenTimestampsJitter) {
  // +-10 ms on a 25 fps stream (40 ms apart): the runs stay about 0.4 s apart, without drift.
  const std::vector<int> runs = RunsAt(2.5, 25, 1000, 0.010, 7);
  ASSERT_GT(runs.size(), 90u);
  EXPECT_NEAR(static_cast<double>(runs.size()), 100.0, 2.0);
  for (std::size_t i = 1; i < runs.size(); ++i) {
    EXPECT_GE(runs[i] - runs[i - 1], 9) << i;
    EXPECT_LE(runs[i] - runs[i - 1], 11) << i;
  }
}

TEST(CnnSchedule, RunsAtOnceWhenTheSourceRestarts) {
  CnnSchedule schedule(2.5);
  EXPECT_TRUE(schedule.Due(50.0));
  EXPECT_FALSE(schedule.Due(50.1));
  EXPECT_TRUE(schedule.Due(10.0));  // time went back: a restarted file or a new stream
  EXPECT_FALSE(schedule.Due(10.1));
  EXPECT_FALSE(schedule.Due(10.3));
  EXPECT_TRUE(schedule.Due(10.4));
}

TEST(DetectorKind, NamesReadBackAndOthersAreRefused) {
  for (DetectorKind k : {DetectorKind::kMotion, DetectorKind::kCnn, DetectorKind::kHybrid}) {
    auto parsed = ParseDetectorKind(DetectorKindName(k));
    ASSERT_TRUE(parsed.ok());
    EXPECT_EQ(*parsed, k);
  }
  auto bad = ParseDetectorKind("yolo");
  ASSERT_FALSE(bad.ok());
  EXPECT_THAT(bad.status().message(), HasSubstr("motion, cnn and hybrid"));
}

TEST(FrameDetector, TheCnnKindsNeedAModel) {
  for (DetectorKind k : {DetectorKind::kCnn, DetectorKind::kHybrid}) {
    FrameDetectorOptions options;
    options.kind = k;
    auto made = FrameDetector::Create(options);
    ASSERT_FALSE(made.ok());
    EXPECT_EQ(made.status().code(), StatusCode::kInvalidArgument);
    EXPECT_THAT(made.status().message(), HasSubstr("needs the CNN model"));
  }
  FrameDetectorOptions hybrid;
  hybrid.kind = DetectorKind::kHybrid;
  hybrid.hybrid.cnn_hz = 0;
  std::string error;
  EXPECT_FALSE(hybrid.IsValid(&error));
  EXPECT_THAT(error, HasSubstr("model"));  // the model is checked first
}

TEST(FrameDetector, TheMotionKindGivesTheBackgroundModelsBoxesOnEveryFrame) {
  auto live = sim::LiveScene::Create(sim::DefaultScene(1, 4, 12, 10, {320, 240}, 7));
  ASSERT_TRUE(live.ok());
  auto made = FrameDetector::Create(FrameDetectorOptions{});
  ASSERT_TRUE(made.ok()) << made.status().ToString();
  ASSERT_NE((*made)->motion(), nullptr);
  long boxes = 0;
  for (long k = 0; k < live->frame_count(); ++k) {
    auto frame = live->Render(0, k);
    ASSERT_TRUE(frame.ok());
    auto out = (*made)->Process(frame->image, frame->time_s);
    ASSERT_TRUE(out.ok()) << out.status().ToString();
    EXPECT_FALSE(out->cnn_ran);
    EXPECT_TRUE(out->input.detected);
    EXPECT_TRUE(out->input.continuation.empty());
    EXPECT_EQ(out->input.detections.size(), out->shown.size());
    for (const auto& d : out->input.detections) EXPECT_EQ(d.cls, ObjectClass::kUnknown);
    boxes += static_cast<long>(out->input.detections.size());
  }
  EXPECT_GT(boxes, live->frame_count());  // the people are found
  EXPECT_EQ((*made)->stats().cnn_runs, 0);
  EXPECT_EQ((*made)->stats().motion_runs, live->frame_count());
}

}  // namespace
}  // namespace campos::engine::pipeline
