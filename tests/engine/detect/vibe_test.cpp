// The background models on synthetic frames: both models through one interface (TEST_P), then
// what only ours promises: determinism, ghost and sway handling, absorption, option checks.
#include "engine/detect/vibe.hpp"

#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "engine/detect/mog2.hpp"
#include "tests/engine/detect/synthetic_scene.hpp"

namespace campos::engine::detect {
namespace {

using ::testing::HasSubstr;
using testing::SyntheticScene;

struct ModelCase {
  std::string name;
  std::function<std::unique_ptr<BackgroundModel>()> make;
};
void PrintTo(const ModelCase& c, std::ostream* os) { *os << c.name; }

std::unique_ptr<BackgroundModel> Vibe(VibeOptions o = {}) {
  return std::move(CreateVibe(o)).value();
}

class EveryModel : public ::testing::TestWithParam<ModelCase> {};

TEST_P(EveryModel, StaticNoisySceneIsBackground) {
  auto model = GetParam().make();
  SyntheticScene scene;
  cv::Mat fg;
  for (int i = 0; i < 60; ++i) ASSERT_TRUE(model->Apply(scene.Frame(), &fg).ok());
  // Sensor noise of sigma 3 leaves at most a speck or two.
  EXPECT_LT(cv::countNonZero(fg), fg.total() / 500) << GetParam().name;
}

TEST_P(EveryModel, MovingSquareIsForeground) {
  auto model = GetParam().make();
  SyntheticScene scene;
  cv::Mat fg;
  for (int i = 0; i < 40; ++i) ASSERT_TRUE(model->Apply(scene.Frame(), &fg).ok());
  cv::Rect box;
  for (int i = 0; i < 20; ++i) {
    box = cv::Rect(20 + 4 * i, 40, 20, 40);
    ASSERT_TRUE(
        model->Apply(scene.Frame([&](cv::Mat& f) { SyntheticScene::Square(f, box); }), &fg).ok());
  }
  double inside = cv::countNonZero(fg(box)) / static_cast<double>(box.area());
  cv::Mat outside = fg.clone();
  outside(box).setTo(0);
  EXPECT_GT(inside, 0.95) << GetParam().name;
  // Nothing but the square (MOG2 may leave a short trail).
  EXPECT_LT(cv::countNonZero(outside), box.area() / 4) << GetParam().name;
}

TEST_P(EveryModel, FirstFrameHasNoForegroundAndSizeChangesAreRefused) {
  auto model = GetParam().make();
  SyntheticScene scene;
  cv::Mat fg;
  ASSERT_TRUE(model->Apply(scene.Frame(), &fg).ok());
  EXPECT_EQ(cv::countNonZero(fg), 0);
  EXPECT_EQ(fg.size(), scene.background().size());
  EXPECT_EQ(fg.type(), CV_8UC1);
  cv::Mat other(50, 60, CV_8UC3, cv::Scalar(1, 2, 3));
  Status s = model->Apply(other, &fg);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_FALSE(model->Apply(cv::Mat(), &fg).ok());
  cv::Mat floats(144, 192, CV_32FC1);
  EXPECT_FALSE(model->Apply(floats, &fg).ok());
  model->Reset();
  EXPECT_TRUE(model->Apply(other, &fg).ok());
}

INSTANTIATE_TEST_SUITE_P(
    Models, EveryModel,
    ::testing::Values(ModelCase{"VibeGrey", [] { return Vibe(); }},
                      ModelCase{"VibeColour",
                                [] {
                                  VibeOptions o;
                                  o.colour = true;
                                  return Vibe(o);
                                }},
                      ModelCase{"VibeTwoThreads",
                                [] {
                                  VibeOptions o;
                                  o.threads = 2;
                                  return Vibe(o);
                                }},
                      ModelCase{"Mog2", [] { return std::move(CreateMog2({})).value(); }}),
    [](const ::testing::TestParamInfo<ModelCase>& p) { return p.param.name; });

TEST(Vibe, SameSeedSameMasksOtherSeedOtherModel) {
  auto run = [](std::uint32_t seed) {
    VibeOptions o;
    o.seed = seed;
    auto model = Vibe(o);
    SyntheticScene scene;  // the scene's own noise is seeded too
    cv::Mat fg;
    std::vector<cv::Mat> all;
    for (int i = 0; i < 30; ++i) {
      cv::Rect box(10 + 3 * i, 30, 20, 40);
      EXPECT_TRUE(
          model->Apply(scene.Frame([&](cv::Mat& f) { SyntheticScene::Square(f, box); }), &fg).ok());
      all.push_back(fg.clone());
    }
    cv::Mat bg;
    model->BackgroundImage(&bg);
    all.push_back(bg);
    return all;
  };
  auto difference = [](const std::vector<cv::Mat>& x, const std::vector<cv::Mat>& y) {
    double sum = 0;
    for (std::size_t i = 0; i < x.size(); ++i) sum += cv::norm(x[i], y[i], cv::NORM_L1);
    return sum;
  };
  const std::vector<cv::Mat> a = run(5);
  const std::vector<cv::Mat> b = run(5);
  const std::vector<cv::Mat> c = run(6);
  EXPECT_EQ(difference(a, b), 0.0);
  EXPECT_GT(difference(a, c), 0.0);
}

TEST(Vibe, RowParallelSegmentationMatchesOneThread) {
  VibeOptions one;
  VibeOptions two = one;
  two.threads = 2;
  auto a = Vibe(one);
  auto b = Vibe(two);
  SyntheticScene scene;
  cv::Mat fa;
  cv::Mat fb;
  for (int i = 0; i < 30; ++i) {
    cv::Mat f =
        scene.Frame([&](cv::Mat& m) { SyntheticScene::Square(m, cv::Rect(5 * i, 50, 25, 45)); });
    ASSERT_TRUE(a->Apply(f, &fa).ok());
    ASSERT_TRUE(b->Apply(f, &fb).ok());
    ASSERT_EQ(cv::norm(fa, fb, cv::NORM_L1), 0.0) << "frame " << i;
  }
}

// A target present in the first frame leaves a ghost where it was; propagation eats it.
TEST(Vibe, GhostOfAnInitialTargetFades) {
  VibeOptions o;
  o.warmup_frames = 0;  // ViBe as published: propagation alone
  auto model = Vibe(o);
  SyntheticScene scene;
  cv::Rect start(60, 40, 30, 50);
  cv::Mat fg;
  ASSERT_TRUE(
      model->Apply(scene.Frame([&](cv::Mat& f) { SyntheticScene::Square(f, start); }), &fg).ok());
  ASSERT_TRUE(model->Apply(scene.Frame(), &fg).ok());
  int ghost_at_start = cv::countNonZero(fg(start));
  EXPECT_GT(ghost_at_start, start.area() * 8 / 10);
  for (int i = 0; i < 1000; ++i) ASSERT_TRUE(model->Apply(scene.Frame(), &fg).ok());
  EXPECT_LT(cv::countNonZero(fg(start)), start.area() / 20);
}

// The warm-up makes that much faster.
TEST(Vibe, WarmUpClearsGhostsFaster) {
  auto ghost_after = [](int warmup, int frames) {
    VibeOptions o;
    o.warmup_frames = warmup;
    auto model = Vibe(o);
    SyntheticScene scene;
    cv::Rect start(60, 40, 30, 50);
    cv::Mat fg;
    EXPECT_TRUE(
        model->Apply(scene.Frame([&](cv::Mat& f) { SyntheticScene::Square(f, start); }), &fg).ok());
    for (int i = 0; i < frames; ++i) EXPECT_TRUE(model->Apply(scene.Frame(), &fg).ok());
    return cv::countNonZero(fg(start)) / static_cast<double>(start.area());
  };
  // Measured: 0.18 of the ghost is left after 300 frames with the warm-up, 0.45 without.
  double warm = ghost_after(150, 300);
  double cold = ghost_after(0, 300);
  EXPECT_LT(warm, 0.5 * cold);
  EXPECT_GT(cold, 0.3);
}

// Leaves moving back and forth are learnt as background (the paper's reason to prefer this model).
TEST(Vibe, SwayingTextureIsLearnt) {
  VibeOptions o;
  o.radius = 20;  // ViBe's published radius, under which this texture's sway shows at first
  auto model = Vibe(o);
  SyntheticScene scene;
  cv::Rect tree(110, 10, 60, 50);
  cv::Mat fg;
  int early = 0;
  int late = 0;
  for (int i = 0; i < 800; ++i) {
    int shift = (i / 3) % 2 == 0 ? -3 : 3;
    ASSERT_TRUE(
        model->Apply(scene.Frame([&](cv::Mat& f) { scene.Sway(f, tree, shift); }), &fg).ok());
    if (i >= 2 && i < 12) early += cv::countNonZero(fg(tree));
    if (i >= 790) late += cv::countNonZero(fg(tree));
  }
  EXPECT_GT(early, tree.area() / 4);  // at first the sway shows (10 frames)
  EXPECT_LT(late, early / 10);        // later it is background
}

TEST(Vibe, TargetThatStopsStaysThenIsAbsorbed) {
  VibeOptions o;
  o.absorb_subsampling = 32;  // quick, so that the test is short
  auto model = Vibe(o);
  SyntheticScene scene;
  cv::Mat fg;
  for (int i = 0; i < 30; ++i) ASSERT_TRUE(model->Apply(scene.Frame(), &fg).ok());
  cv::Rect box;
  for (int i = 0; i < 15; ++i) {
    box = cv::Rect(20 + 4 * i, 40, 24, 48);
    ASSERT_TRUE(
        model->Apply(scene.Frame([&](cv::Mat& f) { SyntheticScene::Square(f, box); }), &fg).ok());
  }
  auto stand = [&](int frames) {
    for (int i = 0; i < frames; ++i) {
      EXPECT_TRUE(
          model->Apply(scene.Frame([&](cv::Mat& f) { SyntheticScene::Square(f, box); }), &fg).ok());
    }
    return cv::countNonZero(fg(box)) / static_cast<double>(box.area());
  };
  EXPECT_GT(stand(10), 0.8);     // it stands and is still seen
  EXPECT_LT(stand(1500), 0.05);  // long after, it is background

  VibeOptions strict;
  strict.absorb_subsampling = 0;  // ViBe's strict conservative update never absorbs it
  auto never = Vibe(strict);
  for (int i = 0; i < 30; ++i) ASSERT_TRUE(never->Apply(scene.Frame(), &fg).ok());
  for (int i = 0; i < 600; ++i) {
    ASSERT_TRUE(
        never->Apply(scene.Frame([&](cv::Mat& f) { SyntheticScene::Square(f, box); }), &fg).ok());
  }
  EXPECT_GT(cv::countNonZero(fg(box)) / static_cast<double>(box.area()), 0.9);
}

TEST(Vibe, InvalidOptionsAreRefusedWithAReason) {
  struct Case {
    std::function<void(VibeOptions*)> change;
    const char* why;
  };
  std::vector<Case> cases = {
      {[](VibeOptions* o) { o->samples = 1; }, "samples"},
      {[](VibeOptions* o) { o->samples = 65; }, "samples"},
      {[](VibeOptions* o) { o->radius = 0; }, "radius"},
      {[](VibeOptions* o) { o->min_matches = 21; }, "min_matches"},
      {[](VibeOptions* o) { o->min_matches = 0; }, "min_matches"},
      {[](VibeOptions* o) { o->subsampling = 0; }, "subsampling"},
      {[](VibeOptions* o) { o->threads = 0; }, "threads"},
      {[](VibeOptions* o) { o->colour_radius = 256; }, "colour_radius"},
      {[](VibeOptions* o) { o->absorb_subsampling = 4; }, "absorb_subsampling"},
      {[](VibeOptions* o) { o->warmup_frames = -1; }, "warmup_frames"},
  };
  for (const Case& c : cases) {
    VibeOptions o;
    c.change(&o);
    std::string error;
    EXPECT_FALSE(o.IsValid(&error));
    EXPECT_THAT(error, HasSubstr(c.why));
    auto model = CreateVibe(o);
    ASSERT_FALSE(model.ok());
    EXPECT_THAT(model.status().message(), HasSubstr(c.why));
  }
  std::string error;
  EXPECT_TRUE(VibeOptions{}.IsValid(&error)) << error;
  Mog2Options m;
  m.history = 0;
  EXPECT_FALSE(CreateMog2(m).ok());
}

TEST(Vibe, FirstFrameDecidesColourOrGrey) {
  VibeOptions o;
  ASSERT_TRUE(o.colour);  // colour is the default
  auto model = Vibe(o);
  EXPECT_EQ(model->Channels(), 3);  // what it would use on a BGR frame
  cv::Mat grey(20, 20, CV_8UC1, cv::Scalar(9));
  cv::Mat fg;
  ASSERT_TRUE(model->Apply(grey, &fg).ok());
  EXPECT_EQ(model->Channels(), 1);
  EXPECT_EQ(model->Name(), "vibe-grey");
  cv::Mat bg;
  model->BackgroundImage(&bg);
  EXPECT_EQ(bg.type(), CV_8UC1);
  // A BGR frame now is a change of type, refused until Reset().
  cv::Mat bgr(20, 20, CV_8UC3, cv::Scalar(9, 9, 9));
  EXPECT_THAT(model->Apply(bgr, &fg).message(), HasSubstr("Reset"));
  model->Reset();
  ASSERT_TRUE(model->Apply(bgr, &fg).ok());
  EXPECT_EQ(model->Channels(), 3);
  EXPECT_EQ(model->Name(), "vibe-colour");
  o.colour = false;
  auto forced_grey = Vibe(o);
  ASSERT_TRUE(forced_grey->Apply(bgr, &fg).ok());
  EXPECT_EQ(forced_grey->Channels(), 1);
}

}  // namespace
}  // namespace campos::engine::detect
