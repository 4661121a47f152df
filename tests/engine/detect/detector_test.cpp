// The whole detection stage on synthetic frames: blobs, shadow tests, merging, ignore regions,
// the row-dependent size filter and the measures of a Detection.
#include "engine/detect/detector.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "engine/eval/detection_metrics.hpp"
#include "tests/engine/detect/synthetic_scene.hpp"

namespace campos::engine::detect {
namespace {

using eval::IoU;
using ::testing::HasSubstr;
using testing::SyntheticScene;

std::unique_ptr<Detector> MakeDetector(DetectorOptions options = {}, VibeOptions vibe = {}) {
  auto model = CreateVibe(vibe);
  EXPECT_TRUE(model.ok());
  auto detector = Detector::Create(std::move(model).value(), options);
  EXPECT_TRUE(detector.ok()) << detector.status().message();
  return std::move(detector).value();
}

// Warms the detector on the empty scene, then runs `frames` frames painted by `paint(i)`, and
// returns the detections of the last.
template <typename Paint>
std::vector<Detection> RunScene(Detector* detector, SyntheticScene* scene, int frames,
                                Paint paint) {
  // Past the model's warm-up, so that the tests see its steady state.
  for (int i = 0; i < 200; ++i) EXPECT_TRUE(detector->Process(scene->Frame()).ok());
  std::vector<Detection> last;
  for (int i = 0; i < frames; ++i) {
    auto r = detector->Process(scene->Frame([&](cv::Mat& f) { paint(f, i); }));
    EXPECT_TRUE(r.ok()) << r.status().message();
    if (r.ok()) last = *r;
  }
  return last;
}

// A fresh detector with the shadow test `test`, run by RunScene for 12 frames over a fresh scene:
// its detections of the last frame, and the detector for its stats.
struct ShadowRun {
  std::unique_ptr<Detector> detector;
  std::vector<Detection> last;
};

template <typename Paint>
ShadowRun RunWithShadowTest(ShadowTest test, Paint paint, VibeOptions vibe = {},
                            const testing::SceneOptions& scene_options = {}) {
  DetectorOptions options;
  options.shadow = test;
  ShadowRun run{MakeDetector(options, vibe), {}};
  SyntheticScene scene(scene_options);
  run.last = RunScene(run.detector.get(), &scene, 12, paint);
  return run;
}

TEST(Detector, FindsAMovingSquareWithItsFoot) {
  auto detector = MakeDetector();
  SyntheticScene scene;
  cv::Rect box;
  auto found = RunScene(detector.get(), &scene, 15, [&](cv::Mat& f, int i) {
    box = cv::Rect(20 + 4 * i, 40, 20, 50);
    SyntheticScene::Square(f, box);
  });
  ASSERT_EQ(found.size(), 1u);
  const Detection& d = found[0];
  EXPECT_GT(IoU(d.box_px, cv::Rect2f(box)), 0.85);
  EXPECT_NEAR(d.foot_px.x, box.x + (box.width - 1) / 2.0, 1.5);
  EXPECT_NEAR(d.foot_px.y, box.y + box.height, 1.5);
  EXPECT_NEAR(d.head_px.y, box.y, 1.5);
  EXPECT_NEAR(d.centroid_px.y, box.y + box.height / 2.0, 1.5);
  EXPECT_NEAR(d.area_px, box.area(), box.area() * 0.1);
  EXPECT_GT(d.score, 0.9f);
  EXPECT_LE(d.score, 1.0f);
  EXPECT_EQ(detector->stats().frames, 215);
}

TEST(Detector, BandTestDropsADetachedSoftShadow) {
  auto paint = [](cv::Rect* target) {
    return [target](cv::Mat& f, int i) {
      *target = cv::Rect(20 + 3 * i, 30, 18, 46);
      SyntheticScene::Shadow(f, cv::Rect(target->x + 8, 95, 50, 28), 0.5, 12);
      SyntheticScene::Square(f, *target);
    };
  };
  cv::Rect target;
  const auto all = RunWithShadowTest(ShadowTest::kNone, paint(&target)).last;
  EXPECT_EQ(all.size(), 2u);  // the target and its shadow

  const ShadowRun band = RunWithShadowTest(ShadowTest::kBand, paint(&target));
  ASSERT_EQ(band.last.size(), 1u);
  EXPECT_GT(IoU(band.last[0].box_px, cv::Rect2f(target)), 0.8);
  EXPECT_GE(band.detector->stats().removed_shadow, 1);
}

TEST(Detector, ColourTestCutsAnAttachedShadowOff) {
  cv::Rect target;
  auto paint = [&](cv::Mat& f, int i) {
    target = cv::Rect(20 + 3 * i, 30, 20, 50);
    // The shadow falls to the right of the feet, touching the target.
    SyntheticScene::Shadow(f, cv::Rect(target.x + 16, 62, 48, 18), 0.55, 2);
    SyntheticScene::Square(f, target);
  };
  const auto merged = RunWithShadowTest(ShadowTest::kNone, paint).last;
  ASSERT_EQ(merged.size(), 1u);
  EXPECT_LT(IoU(merged[0].box_px, cv::Rect2f(target)), 0.7);  // target and shadow in one box

  const ShadowRun colour = RunWithShadowTest(ShadowTest::kColour, paint);
  ASSERT_EQ(colour.last.size(), 1u);
  EXPECT_GT(IoU(colour.last[0].box_px, cv::Rect2f(target)), 0.8);
  EXPECT_GT(colour.detector->stats().shadow_pixels, 0);
}

TEST(Detector, TextureTestCutsAnAttachedShadowOffInGrey) {
  // A grey model has only brightness: the colour test's chromaticity is gone, and the ground's
  // texture, which a shadow keeps and the target hides, tells them apart.
  cv::Rect target;
  auto paint = [&](cv::Mat& f, int i) {
    target = cv::Rect(20 + 3 * i, 30, 20, 50);
    SyntheticScene::Shadow(f, cv::Rect(target.x + 16, 62, 48, 18), 0.55, 2);
    SyntheticScene::Square(f, target, cv::Scalar(60, 60, 60));  // darker than the ground, too
  };
  testing::SceneOptions fine;
  fine.texture_cell = 2;
  fine.texture_spread = 60;  // paving-like: a standard deviation of some 15 grey levels
  VibeOptions grey;
  grey.colour = false;
  const auto merged = RunWithShadowTest(ShadowTest::kNone, paint, grey, fine).last;
  ASSERT_EQ(merged.size(), 1u);
  EXPECT_LT(IoU(merged[0].box_px, cv::Rect2f(target)), 0.7);

  for (ShadowTest test : {ShadowTest::kTexture, ShadowTest::kColour}) {  // kColour: the stand-in
    const ShadowRun cut = RunWithShadowTest(test, paint, grey, fine);
    ASSERT_EQ(cut.last.size(), 1u) << ShadowTestName(test);
    EXPECT_GT(IoU(cut.last[0].box_px, cv::Rect2f(target)), 0.8) << ShadowTestName(test);
    EXPECT_GT(cut.detector->stats().shadow_pixels, 0);
  }
}

TEST(Blobs, VerticalCloseIsOpenCvsClosing) {
  cv::Mat random(37, 53, CV_8UC1);
  cv::RNG(3).fill(random, cv::RNG::UNIFORM, 0, 2);
  random *= 255;
  for (int height = 1; height <= 8; ++height) {
    cv::Mat expected;
    cv::morphologyEx(random, expected, cv::MORPH_CLOSE,
                     cv::getStructuringElement(cv::MORPH_RECT, cv::Size(1, height)));
    cv::Mat ours = random.clone();
    cv::Mat scratch;
    VerticalClose(height, &ours, &scratch);
    EXPECT_EQ(cv::countNonZero(ours != expected), 0) << "height " << height;
  }
}

TEST(Detector, ShadowTestNamesReadBack) {
  for (const char* name : {"none", "band", "colour", "texture", "both", "band+texture",
                           "colour+texture", "band+colour+texture"}) {
    auto test = ParseShadowTest(name);
    ASSERT_TRUE(test.ok()) << name;
    EXPECT_EQ(ShadowTestName(*test), name);
  }
  EXPECT_EQ(*ParseShadowTest("band+colour"), ShadowTest::kBoth);
  EXPECT_EQ(*ParseShadowTest("texture+band"), ShadowTest::kBand | ShadowTest::kTexture);
  EXPECT_EQ(*ParseShadowTest("color"), ShadowTest::kColour);
  for (const char* bad : {"", "band+", "+band", "band+mist", "Band"}) {
    EXPECT_FALSE(ParseShadowTest(bad).ok()) << bad;
  }
}

TEST(Detector, MergesABodySplitByAPoleButNotTwoPeopleAbreast) {
  cv::Rect body;
  DetectorOptions options;
  options.shadow = ShadowTest::kNone;
  auto detector = MakeDetector(options);
  SyntheticScene scene;
  auto found = RunScene(detector.get(), &scene, 12, [&](cv::Mat& f, int i) {
    body = cv::Rect(40 + 2 * i, 30, 24, 60);
    SyntheticScene::Square(f, body);
    // A pole in front: the background shows through a 3 px column.
    scene.background()(cv::Rect(body.x + 10, 0, 3, f.rows))
        .copyTo(f(cv::Rect(body.x + 10, 0, 3, f.rows)));
  });
  ASSERT_EQ(found.size(), 1u);
  EXPECT_GT(IoU(found[0].box_px, cv::Rect2f(body)), 0.85);

  auto pair_detector = MakeDetector(options);
  SyntheticScene scene2;
  auto pair = RunScene(pair_detector.get(), &scene2, 12, [&](cv::Mat& f, int i) {
    SyntheticScene::Square(f, cv::Rect(40 + 2 * i, 30, 22, 55));
    SyntheticScene::Square(f, cv::Rect(40 + 2 * i + 26, 32, 22, 55));
  });
  EXPECT_EQ(pair.size(), 2u);
}

TEST(Detector, IgnoreRegionsHideTargets) {
  DetectorOptions options;
  options.blobs.ignore_regions = {{{100, 0}, {191, 0}, {191, 143}, {100, 143}}};
  auto detector = MakeDetector(options);
  SyntheticScene scene;
  auto found = RunScene(detector.get(), &scene, 10, [&](cv::Mat& f, int i) {
    SyntheticScene::Square(f, cv::Rect(20 + 2 * i, 40, 20, 40));   // seen
    SyntheticScene::Square(f, cv::Rect(130 + 2 * i, 40, 20, 40));  // in the ignored region
  });
  ASSERT_EQ(found.size(), 1u);
  EXPECT_LT(found[0].box_px.x, 100);
}

TEST(Detector, MinimumAreaGrowsDownTheImage) {
  BlobOptions o;
  cv::Size size(200, 100);
  EXPECT_DOUBLE_EQ(MinArea(o, size, 0), o.min_area_top * 20000);
  EXPECT_DOUBLE_EQ(MinArea(o, size, 99), o.min_area_bottom * 20000);
  EXPECT_GT(MinArea(o, size, 60), MinArea(o, size, 30));

  // A 7x7 speck: kept near the top of a 192x144 image, too small near the bottom.
  DetectorOptions options;
  options.shadow = ShadowTest::kNone;
  options.blobs.min_area_top = 0.0005;    // 14 px
  options.blobs.min_area_bottom = 0.004;  // 110 px
  auto detector = MakeDetector(options);
  SyntheticScene scene;
  auto found = RunScene(detector.get(), &scene, 8, [&](cv::Mat& f, int i) {
    SyntheticScene::Square(f, cv::Rect(30 + 3 * i, 5, 7, 7));
    SyntheticScene::Square(f, cv::Rect(30 + 3 * i, 130, 7, 7));
  });
  ASSERT_EQ(found.size(), 1u);
  EXPECT_LT(found[0].box_px.y, 20);
}

TEST(Detector, FootIsTheBottomOfTheMaskNotOfTheBox) {
  // A walker with a leg forward: an L-shaped mask whose lowest rows lie to the right.
  Blob blob;
  blob.roi = cv::Rect(100, 50, 30, 60);
  blob.mask = cv::Mat::zeros(60, 30, CV_8UC1);
  blob.mask(cv::Rect(0, 0, 12, 50)).setTo(255);    // body
  blob.mask(cv::Rect(12, 45, 18, 15)).setTo(255);  // leg, reaching lowest
  Detection d = Describe(blob);
  EXPECT_NEAR(d.foot_px.x, 100 + 12 + 8.5, 0.01);
  EXPECT_NEAR(d.foot_px.y, 50 + 60, 0.01);
  EXPECT_NEAR(d.head_px.x, 100 + 5.5, 0.01);
  EXPECT_FLOAT_EQ(d.box_px.height, 60);
}

TEST(Detector, InvalidOptionsAndFramesAreRefused) {
  DetectorOptions bad;
  bad.band.band_px = 0;
  auto model = CreateVibe({});
  auto r = Detector::Create(std::move(model).value(), bad);
  ASSERT_FALSE(r.ok());
  EXPECT_THAT(r.status().message(), HasSubstr("band_px"));
  DetectorOptions bad_blobs;
  bad_blobs.blobs.ignore_regions = {{{0, 0}, {1, 1}}};
  EXPECT_FALSE(Detector::Create(std::move(CreateVibe({})).value(), bad_blobs).ok());
  EXPECT_FALSE(Detector::Create(nullptr, DetectorOptions{}).ok());
  EXPECT_THAT(ParseShadowTest("sometimes").status().message(),
              HasSubstr("none, band, colour, texture, both"));
  EXPECT_THAT(CreateBackgroundModel("gmm", {}, {}).status().message(), HasSubstr("ours or mog2"));

  auto detector = MakeDetector();
  EXPECT_FALSE(detector->Process(cv::Mat()).ok());
  ASSERT_TRUE(detector->Process(cv::Mat(40, 40, CV_8UC3, cv::Scalar::all(100))).ok());
  EXPECT_FALSE(detector->Process(cv::Mat(41, 40, CV_8UC3, cv::Scalar::all(100))).ok());
}

}  // namespace
}  // namespace campos::engine::detect
