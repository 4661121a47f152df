// One camera's pipeline on simulated video, whose truth is exact: with its calibration it
// positions the people it tracks near where they are; without one it still tracks, in pixels,
// and says why it cannot position; a calibration for another image size is refused, not used.
#include "engine/pipeline/camera_pipeline.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "engine/sim/live_scene.hpp"

namespace campos::engine::pipeline {
namespace {

constexpr std::int64_t kCamera = 1;  // the camera id

using ::testing::HasSubstr;

sim::LiveScene Scene() {
  auto live = sim::LiveScene::Create(sim::DefaultScene(1, 4, 12, 10, {320, 240}, 7));
  EXPECT_TRUE(live.ok()) << live.status().ToString();
  return std::move(*live);
}

TEST(CameraPipeline, PositionsTrackedPeopleNearTheirTruePlaces) {
  const sim::LiveScene live = Scene();
  auto p = CameraPipeline::Create(kCamera, PipelineOptions{}, live.calibration(0));
  ASSERT_TRUE(p.ok()) << p.status().ToString();
  ASSERT_TRUE((*p)->positioning()) << (*p)->positioning_error();
  int observations = 0;
  int near = 0;
  for (long k = 0; k < live.frame_count(); ++k) {
    auto frame = live.Render(0, k);
    ASSERT_TRUE(frame.ok());
    auto out = (*p)->Process(frame->image, frame->time_s);
    ASSERT_TRUE(out.ok()) << out.status().ToString();
    for (const auto& o : out->observations) {
      EXPECT_EQ(o.camera_id, kCamera);
      EXPECT_DOUBLE_EQ(o.time_s, frame->time_s);
      EXPECT_GT(o.local_track_id, 0);
      EXPECT_GT(o.covariance_m2(0, 0), 0);
      ++observations;
      // The nearest person, truly.
      double best = 1e9;
      for (const auto& person : live.People(k))
        best = std::min(best, (person.position_m - o.xy_m).norm());
      near += best < 0.75;
    }
  }
  ASSERT_GT(observations, 50);
  // Most observations lie within 0.75 m of a person (a detector's boxes are not exact).
  EXPECT_GT(near, observations * 7 / 10) << near << " of " << observations;
}

TEST(CameraPipeline, WithoutACalibrationItTracksInPixelsAndSaysWhy) {
  const sim::LiveScene live = Scene();
  auto p = CameraPipeline::Create(kCamera, PipelineOptions{}, std::nullopt);
  ASSERT_TRUE(p.ok());
  EXPECT_FALSE((*p)->positioning());
  EXPECT_THAT((*p)->positioning_error(), HasSubstr("no calibration"));
  int tracks = 0;
  for (long k = 0; k < 60; ++k) {
    auto frame = live.Render(0, k);
    auto out = (*p)->Process(frame->image, frame->time_s);
    ASSERT_TRUE(out.ok());
    EXPECT_TRUE(out->observations.empty());
    tracks += static_cast<int>(out->tracks.size());
  }
  EXPECT_GT(tracks, 0);
}

TEST(CameraPipeline, ACalibrationForAnotherImageSizeIsNotUsed) {
  const sim::LiveScene live = Scene();
  calib::Calibration other = live.calibration(0);
  other.camera.image_size = {640, 480};
  auto p = CameraPipeline::Create(kCamera, PipelineOptions{}, other);
  ASSERT_TRUE(p.ok());
  auto frame = live.Render(0, 0);
  ASSERT_TRUE((*p)->Process(frame->image, 0).ok());
  EXPECT_FALSE((*p)->positioning());
  EXPECT_THAT((*p)->positioning_error(), HasSubstr("640x480"));
  EXPECT_THAT((*p)->positioning_error(), HasSubstr("320x240"));
}

TEST(CameraPipeline, BadOptionsAreRefused) {
  PipelineOptions options;
  options.shadow = "sunlight";
  EXPECT_FALSE(CameraPipeline::Create(kCamera, options, std::nullopt).ok());
  options = PipelineOptions{};
  options.observation.foot_sigma_px = 0;
  auto r = CameraPipeline::Create(kCamera, options, std::nullopt);
  ASSERT_FALSE(r.ok());
  EXPECT_THAT(r.status().message(), HasSubstr("foot_sigma_px"));
}

}  // namespace
}  // namespace campos::engine::pipeline
