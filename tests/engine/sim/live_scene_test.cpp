// The live source: frames on demand, in any order, the same each time, wrapping past the end;
// the ground texture it is built on.
#include "engine/sim/live_scene.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace campos::engine::sim {
namespace {

using ::testing::HasSubstr;

Scene Small() { return DefaultScene(2, 3, 2, 10, {160, 120}, 4); }

TEST(LiveScene, RendersAnyFrameOnDemandTheSameEachTime) {
  auto live = LiveScene::Create(Small());
  ASSERT_TRUE(live.ok()) << live.status().ToString();
  EXPECT_EQ(live->camera_count(), 2);
  EXPECT_EQ(live->frame_count(), 20);
  EXPECT_EQ(live->fps(), 10);
  auto late = live->Render(1, 17);
  auto early = live->Render(1, 5);
  auto late_again = live->Render(1, 17);
  ASSERT_TRUE(late.ok() && early.ok() && late_again.ok());
  EXPECT_EQ(late->frame, 17);
  EXPECT_DOUBLE_EQ(late->time_s, 1.7);
  EXPECT_EQ(cv::norm(late->image, late_again->image, cv::NORM_INF), 0);
  EXPECT_GT(cv::norm(late->image, early->image, cv::NORM_L1), 0);
  EXPECT_EQ(late->image.size(), cv::Size(160, 120));
  EXPECT_EQ(late->image.type(), CV_8UC3);
  EXPECT_TRUE(late->mask.empty());
  EXPECT_FALSE(live->Render(0, 3, {true})->mask.empty());
}

TEST(LiveScene, LoopsPastTheEnd) {
  auto live = LiveScene::Create(Small());
  ASSERT_TRUE(live.ok());
  auto wrapped = live->Render(0, live->frame_count() + 3);
  auto first = live->Render(0, 3);
  ASSERT_TRUE(wrapped.ok() && first.ok());
  EXPECT_EQ(wrapped->frame, live->frame_count() + 3);
  EXPECT_EQ(cv::norm(wrapped->image, first->image, cv::NORM_INF), 0);
  EXPECT_EQ(live->People(live->frame_count() + 3).size(), live->People(3).size());
}

TEST(LiveScene, ItsTruthIsTheWorlds) {
  auto live = LiveScene::Create(Small());
  ASSERT_TRUE(live.ok());
  for (long k = 0; k < live->frame_count(); ++k) {
    for (int c = 0; c < live->camera_count(); ++c) {
      auto f = live->Render(c, k);
      ASSERT_TRUE(f.ok());
      for (const TargetTruth& t : f->truth) {
        bool present = false;
        for (const TargetState& p : live->People(k)) {
          if (p.id != t.id) continue;
          present = true;
          auto foot = live->camera(c).model.Project({p.position_m.x(), p.position_m.y(), 0});
          ASSERT_TRUE(foot.ok());
          EXPECT_NEAR((foot.value() - t.foot_px).norm(), 0, 1e-9);
        }
        EXPECT_TRUE(present) << "id " << t.id << " at frame " << k;
      }
    }
  }
}

TEST(LiveScene, RefusesWhatItCannotRender) {
  Scene bad = Small();
  bad.lighting.shadow_strength = 2;
  auto refused = LiveScene::Create(bad);
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.status().code(), StatusCode::kInvalidArgument);
  EXPECT_THAT(refused.status().message(), HasSubstr("lighting.shadow_strength"));

  auto live = LiveScene::Create(Small());
  ASSERT_TRUE(live.ok());
  EXPECT_EQ(live->Render(2, 0).status().code(), StatusCode::kOutOfRange);
  EXPECT_EQ(live->Render(-1, 0).status().code(), StatusCode::kOutOfRange);
  EXPECT_EQ(live->Render(0, -1).status().code(), StatusCode::kOutOfRange);
  EXPECT_EQ(live->CameraIndex("cam2").value(), 1);
  auto missing = live->CameraIndex("north");
  ASSERT_FALSE(missing.ok());
  EXPECT_THAT(missing.status().message(), HasSubstr("cam1, cam2"));
  EXPECT_EQ(live->calibration(0).source, "simulated");
}

TEST(GroundTexture, SeededAndCoveringTheSiteAndMargin) {
  Scene s = Small();
  const GroundTexture a = MakeGroundTexture(s);
  const GroundTexture b = MakeGroundTexture(s);
  s.seed = 5;
  const GroundTexture c = MakeGroundTexture(s);
  ASSERT_EQ(a.image.type(), CV_8UC3);
  EXPECT_EQ(a.image.cols, static_cast<int>(std::ceil((20 + 2 * 10) * 40.0)));
  EXPECT_EQ(a.image.rows, static_cast<int>(std::ceil((15 + 2 * 10) * 40.0)));
  EXPECT_EQ(cv::norm(a.image, b.image, cv::NORM_INF), 0);
  EXPECT_GT(cv::norm(a.image, c.image, cv::NORM_L1), 0);
  // Texel (col, row) -> world: the site's origin is margin_m in from the texture's corner.
  const Eigen::Vector3d w = a.TextureToWorld() * Eigen::Vector3d(400 - 0.5, 400 - 0.5, 1);
  EXPECT_NEAR(w.x(), 0, 1e-12);
  EXPECT_NEAR(w.y(), 0, 1e-12);
  EXPECT_GE(ValueNoise(3.3, -7.1, 9), 0);
  EXPECT_LE(ValueNoise(3.3, -7.1, 9), 1);
  EXPECT_EQ(ValueNoise(3.3, -7.1, 9), ValueNoise(3.3, -7.1, 9));
}

}  // namespace
}  // namespace campos::engine::sim
