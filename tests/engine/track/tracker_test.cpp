// The Kalman box filter and the tracker's life cycle, assignment, appearance and optical flow.
#include "engine/track/tracker.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

namespace campos::engine::track {
namespace {

using ::testing::HasSubstr;

TEST(KalmanBox, LearnsAConstantVelocity) {
  KalmanBox k(cv::Rect2f(100, 50, 20, 40), {});
  for (int i = 1; i <= 20; ++i) {
    k.Predict();
    k.Update(cv::Rect2f(100 + 5.0f * i, 50, 20, 40));
  }
  EXPECT_NEAR(k.Velocity().x, 5.0, 0.3);
  EXPECT_NEAR(k.Velocity().y, 0.0, 0.3);
  k.Predict();  // no measurement: it moves on by itself
  EXPECT_NEAR(k.Box().x, 205, 1.5);
  EXPECT_NEAR(k.Box().width, 20, 1.0);
  // Far boxes are unlikely, near ones likely.
  EXPECT_LT(k.Mahalanobis2(cv::Rect2f(205, 50, 20, 40)), 1.0);
  EXPECT_GT(k.Mahalanobis2(cv::Rect2f(400, 300, 20, 40)), 100.0);
}

TEST(KalmanBox, CentreUpdateKeepsTheSize) {
  KalmanBox k(cv::Rect2f(0, 0, 30, 60), {});
  k.Predict();
  k.UpdateCentre(cv::Point2f(25, 30));
  EXPECT_GT(k.Box().x + k.Box().width / 2, 10);
  EXPECT_NEAR(k.Box().width, 30, 0.5);
  EXPECT_NEAR(k.Box().height, 60, 0.5);
}

std::vector<TrackOutput> Step(Tracker* t, std::vector<cv::Rect2f> boxes,
                              const cv::Mat& frame = {}) {
  return t->Update(boxes, frame);
}

TEST(Tracker, ConfirmsAfterMinHitsAndKeepsItsId) {
  TrackerOptions o;
  o.min_hits = 3;
  Tracker t(o);
  EXPECT_TRUE(Step(&t, {{10, 10, 20, 40}}).empty());
  EXPECT_TRUE(Step(&t, {{14, 10, 20, 40}}).empty());
  auto third = Step(&t, {{18, 10, 20, 40}});
  ASSERT_EQ(third.size(), 1u);
  EXPECT_EQ(third[0].id, 1);
  for (int i = 4; i < 30; ++i) {
    auto out = Step(&t, {{10.0f + 4 * i, 10, 20, 40}});
    ASSERT_EQ(out.size(), 1u);
    EXPECT_EQ(out[0].id, 1);
    EXPECT_EQ(out[0].detection, 0);
  }
  EXPECT_EQ(t.stats().tracks_started, 1);
}

TEST(Tracker, TentativeTrackEndsAtItsFirstMiss) {
  Tracker t({});
  Step(&t, {{10, 10, 20, 40}});
  Step(&t, {{14, 10, 20, 40}});
  Step(&t, {});  // the miss
  Step(&t, {{22, 10, 20, 40}});
  Step(&t, {{26, 10, 20, 40}});
  auto out = Step(&t, {{30, 10, 20, 40}});
  ASSERT_EQ(out.size(), 1u);  // confirmed only now, as a new track
  EXPECT_EQ(t.stats().tracks_started, 1);
}

TEST(Tracker, CoastsThroughShortGapsAndEndsAfterLongOnes) {
  TrackerOptions o;
  o.max_coast_frames = 4;
  Tracker t(o);
  int i = 0;
  for (; i < 10; ++i) Step(&t, {{10.0f + 5 * i, 50, 20, 40}});
  for (int gap = 0; gap < 3; ++gap, ++i) EXPECT_TRUE(Step(&t, {}).empty());
  auto back = Step(&t, {{10.0f + 5 * i, 50, 20, 40}});
  ++i;
  ASSERT_EQ(back.size(), 1u);
  EXPECT_EQ(back[0].id, 1);  // the same target, across the gap
  for (int gap = 0; gap < 6; ++gap, ++i) Step(&t, {});
  EXPECT_EQ(t.stats().tracks_ended, 1);
  for (int k = 0; k < 3; ++k, ++i) Step(&t, {{10.0f + 5 * i, 50, 20, 40}});
  EXPECT_EQ(t.stats().tracks_started, 2);
}

// A red target's place is taken by a blue one (the red stepped behind a pillar as the blue stepped
// out): with appearance the blue one gets a track of its own, without it inherits the red's id.
TEST(Tracker, AppearanceRefusesADifferentLookingTarget) {
  auto run = [](double appearance_weight) {
    TrackerOptions o;
    o.appearance_weight = appearance_weight;
    Tracker t(o);
    long red_id = 0;
    for (int i = 0; i < 10; ++i) {
      cv::Mat frame(200, 300, CV_8UC3, cv::Scalar(90, 90, 90));
      cv::Rect2f box(40.0f + 4 * i, 60, 24, 60);
      cv::rectangle(frame, cv::Rect(box), cv::Scalar(30, 30, 220), cv::FILLED);
      auto out = t.Update({box}, frame);
      if (!out.empty()) red_id = out[0].id;
    }
    cv::Mat frame(200, 300, CV_8UC3, cv::Scalar(90, 90, 90));
    cv::Rect2f box(80, 60, 24, 60);
    cv::rectangle(frame, cv::Rect(box), cv::Scalar(220, 60, 30), cv::FILLED);
    auto out = t.Update({box}, frame);
    return std::pair<long, bool>(red_id, !out.empty() && out[0].id == red_id);
  };
  auto [red, inherited] = run(0.5);
  EXPECT_EQ(red, 1);
  EXPECT_FALSE(inherited);
  auto [red_blind, inherited_blind] = run(0.0);
  EXPECT_EQ(red_blind, 1);
  EXPECT_TRUE(inherited_blind);
}

TEST(Tracker, ATargetThatLeavesTheImageEnds) {
  TrackerOptions o;
  o.max_coast_frames = 100;  // it would coast for long inside the image
  Tracker t(o);
  cv::Mat frame(100, 200, CV_8UC3, cv::Scalar(50, 50, 50));
  for (int i = 0; i < 10; ++i) t.Update({cv::Rect2f(150.0f + 4 * i, 30, 20, 40)}, frame);
  for (int i = 0; i < 10; ++i)
    t.Update(std::vector<cv::Rect2f>{}, frame);  // walking on, out of the right edge
  EXPECT_EQ(t.stats().tracks_ended, 1);
}

// A target walks, stops and is absorbed into the background (its detections stop), then walks
// on: it keeps its identity, and while it stands it is reported where it stands.
TEST(Tracker, AStoppedTargetKeepsItsIdentityWhileItStandsAndWhenItWalksOn) {
  TrackerOptions o;
  o.max_coast_frames = 4;
  Tracker t(o);
  long id = 0;
  for (int i = 0; i < 12; ++i) {
    auto out = Step(&t, {{20.0f + 4 * i, 50, 20, 40}});
    if (!out.empty()) id = out[0].id;
  }
  ASSERT_EQ(id, 1);
  for (int i = 0; i < 12; ++i) Step(&t, {{64, 50, 20, 40}});  // stands, still detected
  for (int i = 0; i < 50; ++i) {  // absorbed: no detection, far longer than max_coast_frames
    auto out = Step(&t, {});
    ASSERT_EQ(out.size(), 1u) << "frame " << i;
    EXPECT_EQ(out[0].id, id);
    EXPECT_TRUE(out[0].standing);
    EXPECT_NEAR(out[0].box_px.x, 64, 1.0);
  }
  for (int i = 1; i <= 10; ++i) {
    auto out = Step(&t, {{64.0f + 4 * i, 50, 20, 40}});
    ASSERT_EQ(out.size(), 1u);
    EXPECT_EQ(out[0].id, id);
    EXPECT_FALSE(out[0].standing);
  }
  EXPECT_EQ(t.stats().tracks_started, 1);
  EXPECT_EQ(t.stats().standing_started, 1);
  EXPECT_EQ(t.stats().standing_resumed, 1);
}

TEST(Tracker, AStandingTrackEndsAfterMaxStandingFrames) {
  TrackerOptions o;
  o.max_standing_frames = 20;
  Tracker t(o);
  for (int i = 0; i < 15; ++i) Step(&t, {{40.0f + 4 * i, 50, 20, 40}});  // walks in
  for (int i = 0; i < 12; ++i) Step(&t, {{100, 50, 20, 40}});            // stops
  for (int i = 0; i < 20; ++i) EXPECT_EQ(Step(&t, {}).size(), 1u);
  EXPECT_TRUE(Step(&t, {}).empty());
  EXPECT_EQ(t.stats().tracks_ended, 1);
}

// Something that never moved (clutter, a ghost) is not held when its detections stop.
TEST(Tracker, ATrackThatNeverTravelledDoesNotStand) {
  TrackerOptions o;
  o.max_coast_frames = 3;
  Tracker t(o);
  for (int i = 0; i < 20; ++i) Step(&t, {{100, 50, 20, 40}});
  for (int i = 0; i < 5; ++i) EXPECT_TRUE(Step(&t, {}).empty());
  EXPECT_EQ(t.stats().standing_started, 0);
  EXPECT_EQ(t.stats().tracks_ended, 1);
}

TEST(Tracker, SplitFragmentsStartNoTrack) {
  Tracker t({});
  for (int i = 0; i < 6; ++i) Step(&t, {{10.0f + 3 * i, 10, 30, 80}});
  // One body, two blobs: the legs come apart for a few frames.
  for (int i = 6; i < 12; ++i) Step(&t, {{10.0f + 3 * i, 10, 30, 80}, {15.0f + 3 * i, 70, 12, 18}});
  EXPECT_EQ(t.stats().tracks_started, 1);
  EXPECT_GE(t.stats().split_fragments, 6);
}

TEST(Tracker, OpticalFlowCarriesATexturedTargetThroughMissedDetections) {
  TrackerOptions o;
  o.optical_flow = true;
  o.max_coast_frames = 0;  // without flow it would end at the first miss
  Tracker t(o);
  cv::RNG rng(4);
  cv::Mat texture(60, 30, CV_8UC3);
  rng.fill(texture, cv::RNG::UNIFORM, cv::Scalar::all(0), cv::Scalar::all(255));
  cv::GaussianBlur(texture, texture, cv::Size(3, 3), 0);
  auto frame_at = [&](int x) {
    cv::Mat f(160, 320, CV_8UC3, cv::Scalar(100, 100, 100));
    texture.copyTo(f(cv::Rect(x, 50, 30, 60)));
    return f;
  };
  int x = 20;
  for (int i = 0; i < 8; ++i, x += 4) t.Update({cv::Rect2f(x, 50, 30, 60)}, frame_at(x));
  std::vector<TrackOutput> last;
  for (int i = 0; i < 5; ++i, x += 4)
    last = t.Update(std::vector<cv::Rect2f>{}, frame_at(x));  // the detector misses it
  ASSERT_EQ(last.size(), 1u);
  EXPECT_EQ(last[0].id, 1);
  EXPECT_EQ(last[0].detection, -1);
  EXPECT_NEAR(last[0].box_px.x, x - 4, 3.0);
  EXPECT_GE(t.stats().flow_updates, 5);
}

TEST(Tracker, InvalidOptionsSayWhy) {
  std::vector<std::pair<std::function<void(TrackerOptions*)>, const char*>> cases = {
      {[](TrackerOptions* o) { o->min_hits = 0; }, "min_hits"},
      {[](TrackerOptions* o) { o->min_iou = 0; }, "min_iou"},
      {[](TrackerOptions* o) { o->max_coast_frames = -1; }, "max_coast_frames"},
      {[](TrackerOptions* o) { o->appearance_weight = 2; }, "appearance_weight"},
      {[](TrackerOptions* o) { o->min_flow_points = 100; }, "min_flow_points"},
      {[](TrackerOptions* o) { o->standing_window = 1; }, "standing_window"},
      {[](TrackerOptions* o) { o->max_standing_frames = -5; }, "max_standing_frames"},
  };
  for (const auto& [change, why] : cases) {
    TrackerOptions o;
    change(&o);
    std::string error;
    EXPECT_FALSE(o.IsValid(&error));
    EXPECT_THAT(error, HasSubstr(why));
  }
  std::string error;
  EXPECT_TRUE(TrackerOptions{}.IsValid(&error)) << error;
}

}  // namespace
}  // namespace campos::engine::track
