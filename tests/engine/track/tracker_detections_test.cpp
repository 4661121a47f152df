// The tracker fed scored, classified detections (Update(TrackerInput)): ByteTrack's two stages,
// confirmation from sparse detector runs, coasting and continuation on skipped frames, lost tracks
// taken up again, class voting and the expected-size gate; and the motion path (Update(boxes))
// untouched by any of it.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <random>

#include "engine/track/tracker.hpp"

namespace campos::engine::track {
namespace {

using ::testing::HasSubstr;

detect::Detection Det(cv::Rect2f box, float score, ObjectClass cls = ObjectClass::kPerson) {
  detect::Detection d;
  d.box_px = box;
  d.score = score;
  d.cls = cls;
  d.foot_px = {box.x + box.width / 2, box.y + box.height};
  return d;
}

TrackerInput Ran(std::vector<detect::Detection> detections) { return {std::move(detections), {}}; }
TrackerInput Skipped(std::vector<detect::Detection> continuation = {}) {
  return {{}, std::move(continuation), false};
}

// A person walking right at 3 px a frame.
cv::Rect2f Walker(int frame, float y = 100) { return {20.0f + 3.0f * frame, y, 20, 50}; }

TEST(TrackerDetections, ConfirmsFromSparseRunsAndCoastsBetweenThem) {
  Tracker t({});  // min_hits 3 within confirm_window 3 runs: three runs in a row here
  long id = 0;
  for (int f = 0; f < 60; ++f) {
    const bool run = f % 5 == 0;
    auto out = t.Update(run ? Ran({Det(Walker(f), 0.9f)}) : Skipped());
    if (f < 10) {
      EXPECT_TRUE(out.empty()) << "frame " << f;  // tentative: the runs at frames 0 and 5
      continue;
    }
    ASSERT_EQ(out.size(), 1u) << "frame " << f;
    if (id == 0) id = out[0].id;
    EXPECT_EQ(out[0].id, id);
    EXPECT_EQ(out[0].coasting, !run);
    EXPECT_EQ(out[0].detection, run ? 0 : -1);
    // Between runs the box is carried by the filter's velocity, not held where it was seen.
    EXPECT_NEAR(out[0].box_px.x, Walker(f).x, run ? 2.0 : 6.0) << "frame " << f;
  }
  EXPECT_EQ(t.stats().tracks_started, 1);
  EXPECT_EQ(t.stats().tracks_ended, 0);

  // The motion path, fed the same frames (no boxes on skipped frames), confirms nothing.
  Tracker legacy({});
  long outputs = 0;
  for (int f = 0; f < 60; ++f) {
    outputs += static_cast<long>(
        legacy.Update(f % 5 == 0 ? std::vector<cv::Rect2f>{Walker(f)} : std::vector<cv::Rect2f>{})
            .size());
  }
  EXPECT_EQ(outputs, 0);
}

TEST(TrackerDetections, ConfirmationWindowToleratesMissedRunsOnlyWithinIt) {
  TrackerOptions o;
  o.min_hits = 2;
  o.confirm_window = 3;
  // Hit, miss, hit: confirmed at the third run.
  {
    Tracker t(o);
    EXPECT_TRUE(t.Update(Ran({Det(Walker(0), 0.9f)})).empty());
    EXPECT_TRUE(t.Update(Ran({})).empty());
    EXPECT_EQ(t.Update(Ran({Det(Walker(2), 0.9f)})).size(), 1u);
  }
  // Hit, miss, miss: the tentative track cannot make two hits in three runs and ends; the next
  // box starts over.
  {
    Tracker t(o);
    t.Update(Ran({Det(Walker(0), 0.9f)}));
    t.Update(Ran({}));
    t.Update(Ran({}));
    EXPECT_TRUE(t.Update(Ran({Det(Walker(3), 0.9f)})).empty());
    EXPECT_EQ(t.Update(Ran({Det(Walker(4), 0.9f)})).size(), 1u);
  }
  // ByteTrack's rule (window = min_hits = 2): a miss ends a tentative track.
  {
    o.confirm_window = 2;
    Tracker t(o);
    t.Update(Ran({Det(Walker(0), 0.9f)}));
    t.Update(Ran({}));
    EXPECT_TRUE(t.Update(Ran({Det(Walker(2), 0.9f)})).empty());
    EXPECT_EQ(t.stats().tracks_started, 0);
  }
  // Skipped frames do not count: a tentative track waits for the detector's next run.
  {
    Tracker t(o);
    t.Update(Ran({Det(Walker(0), 0.9f)}));
    for (int f = 1; f < 6; ++f) EXPECT_TRUE(t.Update(Skipped()).empty());
    EXPECT_EQ(t.Update(Ran({Det(Walker(6), 0.9f)})).size(), 1u);
  }
}

TEST(TrackerDetections, LowScoreBoxesContinueTracksButNeverStartOne) {
  Tracker t({});
  for (int f = 0; f < 5; ++f) t.Update(Ran({Det(Walker(f), 0.9f)}));
  // The walker is half occluded (score 0.3), and a low-score box of clutter stands elsewhere.
  const cv::Rect2f clutter(400, 300, 20, 50);
  for (int f = 5; f < 30; ++f) {
    auto out = t.Update(Ran({Det(clutter, 0.3f), Det(Walker(f), 0.3f)}));
    ASSERT_EQ(out.size(), 1u) << "frame " << f;
    EXPECT_EQ(out[0].id, 1);
    EXPECT_EQ(out[0].detection, 1);
    EXPECT_FALSE(out[0].coasting);
  }
  EXPECT_EQ(t.stats().low_score_updates, 25);
  EXPECT_EQ(t.stats().tracks_started, 1);
  // Below low_score a box is nothing.
  for (int f = 30; f < 34; ++f) {
    auto out = t.Update(Ran({Det(Walker(f), 0.05f)}));
    EXPECT_TRUE(out.empty());
  }
  EXPECT_EQ(t.stats().low_score_updates, 25);
}

// Low-score boxes alone carry a track for max_lost_frames at most: a static object the detector
// half believes in must not hold a track that walked past it.
TEST(TrackerDetections, LowScoreBoxesAloneCarryATrackOnlyWithinMaxLostFrames) {
  TrackerOptions o;
  o.max_lost_frames = 30;
  Tracker t(o);
  for (int f = 0; f < 5; ++f) t.Update(Ran({Det(Walker(f), 0.9f)}));
  int reported = 0;
  for (int f = 5; f < 60; ++f) {
    auto out = t.Update(Ran({Det(Walker(5), 0.3f)}));  // it stopped, and scores low
    reported += static_cast<int>(out.size());
    if (f >= 5 + 30) {
      EXPECT_TRUE(out.empty()) << "frame " << f;
    }
  }
  EXPECT_EQ(reported, 30);
  EXPECT_EQ(t.stats().tracks_ended, 1);
  EXPECT_EQ(t.stats().tracks_started, 1);  // and low-score boxes started none after it
}

TEST(TrackerDetections, HighScoreBoxesAreMatchedBeforeLowScoreOnes) {
  // Two walkers one above the other; a low-score box overlaps both. Stage 1 gives each its own
  // high-score box, so the low-score box continues neither; when walker b's high box goes, the
  // low box (IoU >= second_iou with b only) continues b.
  TrackerOptions o;
  o.appearance_weight = 0;
  Tracker t(o);
  auto a = [](int f) { return Walker(f, 100); };
  auto b = [](int f) { return Walker(f, 140); };
  for (int f = 0; f < 5; ++f) t.Update(Ran({Det(a(f), 0.9f), Det(b(f), 0.9f)}));
  for (int f = 5; f < 10; ++f) {
    cv::Rect2f between = b(f);
    between.y -= 8;
    auto out = t.Update(Ran({Det(between, 0.4f), Det(a(f), 0.9f), Det(b(f), 0.8f)}));
    ASSERT_EQ(out.size(), 2u);
    for (const auto& track : out) EXPECT_NE(track.detection, 0) << "frame " << f;
  }
  EXPECT_EQ(t.stats().low_score_updates, 0);
  for (int f = 10; f < 15; ++f) {
    cv::Rect2f between = b(f);
    between.y -= 8;
    auto out = t.Update(Ran({Det(between, 0.4f), Det(a(f), 0.9f)}));
    ASSERT_EQ(out.size(), 2u);
    EXPECT_THAT(std::vector<int>({out[0].detection, out[1].detection}),
                ::testing::UnorderedElementsAre(0, 1));
  }
  EXPECT_EQ(t.stats().low_score_updates, 5);
  EXPECT_EQ(t.stats().tracks_started, 2);
}

TEST(TrackerDetections, ContinuationBoxesNeverStartATrack) {
  Tracker t({});
  for (int f = 0; f < 30; ++f) {
    TrackerInput in = f % 2 ? Skipped() : Ran({});
    in.continuation = {Det(Walker(f), 0.8f, ObjectClass::kUnknown)};
    EXPECT_TRUE(t.Update(in).empty()) << "frame " << f;
  }
  EXPECT_EQ(t.stats().tracks_started, 0);
  EXPECT_EQ(t.stats().continuation_updates, 0);
}

TEST(TrackerDetections, ContinuationBoxesCarryATrackBetweenRuns) {
  // The walker stops at frame 20 while the CNN runs every 10th frame: the motion boxes between
  // runs follow the stop, where coasting would have walked on.
  auto truth = [](int f) { return Walker(std::min(f, 20)); };
  for (bool motion : {false, true}) {
    Tracker t({});
    cv::Rect2f last;
    long skipped = 0;
    for (int f = 0; f <= 29; ++f) {
      TrackerInput in = f < 3 || f % 10 == 0 ? Ran({Det(truth(f), 0.9f)}) : Skipped();
      skipped += !in.detected;
      if (motion && !in.detected) in.continuation = {Det(truth(f), 0.5f, ObjectClass::kUnknown)};
      auto out = t.Update(in);
      if (f >= 2) {
        ASSERT_EQ(out.size(), 1u) << "frame " << f;
        EXPECT_EQ(out[0].id, 1);
        EXPECT_EQ(out[0].continuation, motion && !in.detected ? 0 : -1);
        EXPECT_EQ(out[0].cls, ObjectClass::kPerson);  // the unknown boxes do not vote
        last = out[0].box_px;
      }
    }
    if (motion) {
      EXPECT_NEAR(last.x, truth(29).x, 2.0);
      EXPECT_EQ(t.stats().continuation_updates, skipped);
    } else {
      EXPECT_GT(last.x, truth(29).x + 10);  // coasting on: it walked past the stop
    }
  }
}

TEST(TrackerDetections, ALostTrackIsTakenUpAgainWithinMaxLostFrames) {
  for (int lost_frames : {30, 5}) {
    TrackerOptions o;
    o.max_lost_frames = lost_frames;
    Tracker t(o);
    for (int f = 0; f < 10; ++f) t.Update(Ran({Det(Walker(f), 0.9f)}));
    for (int f = 10; f < 20; ++f) EXPECT_TRUE(t.Update(Ran({})).empty());  // occluded
    for (int f = 20; f < 23; ++f) t.Update(Ran({Det(Walker(f), 0.9f)}));
    auto out = t.Update(Ran({Det(Walker(23), 0.9f)}));
    ASSERT_EQ(out.size(), 1u);
    if (lost_frames == 30) {
      EXPECT_EQ(out[0].id, 1);
      EXPECT_EQ(t.stats().lost_resumed, 1);
    } else {
      EXPECT_EQ(out[0].id, 2);  // ended during the occlusion: a new track
      EXPECT_EQ(t.stats().tracks_ended, 1);
    }
  }
}

TEST(TrackerDetections, ClassIsTheScoreWeightedVoteOfItsBoxes) {
  Tracker t({});
  auto step = [&](int f, float score, ObjectClass cls) {
    auto out = t.Update(Ran({Det(Walker(f), score, cls)}));
    return out.empty() ? ObjectClass::kUnknown : out[0].cls;
  };
  // Unknown boxes (high scoring) start and confirm it but do not vote.
  for (int f = 0; f < 3; ++f)
    EXPECT_EQ(step(f, 0.9f, ObjectClass::kUnknown), ObjectClass::kUnknown);
  for (int f = 3; f < 6; ++f) EXPECT_EQ(step(f, 0.9f, ObjectClass::kPerson), ObjectClass::kPerson);
  // person 2.7 against bicycle 0.95, 1.9, then 2.85.
  EXPECT_EQ(step(6, 0.95f, ObjectClass::kBicycle), ObjectClass::kPerson);
  EXPECT_EQ(step(7, 0.95f, ObjectClass::kBicycle), ObjectClass::kPerson);
  EXPECT_EQ(step(8, 0.95f, ObjectClass::kBicycle), ObjectClass::kBicycle);
}

// Expected height 0.25 y px for a foot at row y: 40 px at row 160.
float Expected(const cv::Point2f& foot) { return 0.25f * foot.y; }

TEST(TrackerDetections, SizeGateDropsBoxesFarFromAPersonsExpectedHeight) {
  Tracker t({});
  t.SetExpectedHeight(Expected);
  long started = 0;
  for (int f = 0; f < 10; ++f) {
    const float x = 20.0f + 3.0f * f;
    // A person box of the expected size; a "person" three times too tall; a car of any size.
    auto out = t.Update(Ran({Det({x, 120, 16, 40}, 0.9f), Det({300, 40, 40, 120}, 0.9f),
                             Det({500, 60, 120, 100}, 0.9f, ObjectClass::kCar)}));
    started = t.stats().tracks_started;
    if (f >= 2) {
      ASSERT_EQ(out.size(), 2u);
      EXPECT_THAT(std::vector<int>({out[0].detection, out[1].detection}),
                  ::testing::UnorderedElementsAre(0, 2));
    }
  }
  EXPECT_EQ(started, 2);
  EXPECT_EQ(t.stats().size_rejected, 10);

  // Without an expected height nothing is gated.
  Tracker open({});
  for (int f = 0; f < 3; ++f) {
    open.Update(Ran({Det({20.0f + 3 * f, 120, 16, 40}, 0.9f), Det({300, 40, 40, 120}, 0.9f)}));
  }
  EXPECT_EQ(open.stats().tracks_started, 2);
  EXPECT_EQ(open.stats().size_rejected, 0);
}

TEST(TrackerDetections, AMotionBlobOfTwoPeopleSideBySideIsSplit) {
  // Two people walking side by side at row 160 (expected 40 px tall, 16 wide); between the CNN's
  // runs the motion detector gives one blob around both.
  for (bool expected : {true, false}) {
    TrackerOptions o;
    o.appearance_weight = 0;
    Tracker t(o);
    if (expected) t.SetExpectedHeight(Expected);
    long continued = 0;
    long skipped = 0;
    for (int f = 0; f < 30; ++f) {
      const float x = 20.0f + 2.0f * f;
      const cv::Rect2f left(x, 120, 16, 40);
      const cv::Rect2f right(x + 16, 120, 16, 40);
      TrackerInput in = f < 3 || f % 5 == 0 ? Ran({Det(left, 0.9f), Det(right, 0.9f)}) : Skipped();
      if (!in.detected) {
        in.continuation = {Det({x, 120, 32, 40}, 0.5f, ObjectClass::kUnknown)};
        ++skipped;
      }
      for (const auto& out : t.Update(in)) continued += out.continuation >= 0;
    }
    EXPECT_EQ(t.stats().tracks_started, 2);
    if (expected) {
      EXPECT_EQ(t.stats().blobs_split, skipped);
      EXPECT_EQ(continued, 2 * skipped);  // both people follow their half of every blob
    } else {
      EXPECT_EQ(t.stats().blobs_split, 0);
      EXPECT_LE(continued, skipped);  // one blob continues one track at most
    }
  }
}

// The motion path's results depend on none of the options, nor the expected height, that the
// scored path brought: two trackers, one with every new knob moved, give the same tracks.
TEST(TrackerDetections, TheMotionPathIgnoresTheScoredPathsOptions) {
  TrackerOptions moved;
  moved.high_score = 0.8;
  moved.low_score = 0.4;
  moved.new_track_score = 0.9;
  moved.second_iou = 0.9;
  moved.confirm_window = 7;
  moved.max_lost_frames = 1;
  moved.report_skipped = false;
  moved.size_tolerance = 1.1;
  moved.person_aspect = 1.5;
  std::string error;
  ASSERT_TRUE(moved.IsValid(&error)) << error;
  Tracker a({});
  Tracker b(moved);
  b.SetExpectedHeight([](const cv::Point2f&) { return 5.0f; });
  std::mt19937 rng(11);
  std::normal_distribution<float> jitter(0, 1.5f);
  std::uniform_real_distribution<float> drop(0, 1);
  long rows = 0;
  for (int f = 0; f < 200; ++f) {
    std::vector<cv::Rect2f> boxes;
    for (int k = 0; k < 5; ++k) {
      if (drop(rng) < 0.15f) continue;  // missed
      boxes.push_back({30.0f * k + (k % 2 ? 2.0f : -1.5f) * f + jitter(rng),
                       60.0f + 40 * k + jitter(rng), 20 + jitter(rng), 50 + jitter(rng)});
    }
    auto oa = a.Update(boxes);
    auto ob = b.Update(boxes);
    ASSERT_EQ(oa.size(), ob.size()) << "frame " << f;
    for (std::size_t i = 0; i < oa.size(); ++i) {
      EXPECT_EQ(oa[i].id, ob[i].id);
      EXPECT_EQ(oa[i].box_px, ob[i].box_px);
      EXPECT_EQ(oa[i].detection, ob[i].detection);
      EXPECT_EQ(oa[i].coasting, ob[i].coasting);
    }
    rows += static_cast<long>(oa.size());
  }
  EXPECT_GT(rows, 200);  // it did track
}

TEST(TrackerDetections, InvalidOptionsSayWhy) {
  auto error_of = [](auto change) {
    TrackerOptions o;
    change(&o);
    std::string error;
    EXPECT_FALSE(o.IsValid(&error));
    return error;
  };
  EXPECT_THAT(error_of([](TrackerOptions* o) { o->low_score = 0.7; }), HasSubstr("low_score"));
  EXPECT_THAT(error_of([](TrackerOptions* o) { o->new_track_score = 0.4; }),
              HasSubstr("new_track_score"));
  EXPECT_THAT(error_of([](TrackerOptions* o) { o->second_iou = 0; }), HasSubstr("second_iou"));
  EXPECT_THAT(error_of([](TrackerOptions* o) { o->confirm_window = 0; }),
              HasSubstr("confirm_window"));
  EXPECT_THAT(error_of([](TrackerOptions* o) { o->max_lost_frames = -1; }),
              HasSubstr("max_lost_frames"));
  EXPECT_THAT(error_of([](TrackerOptions* o) { o->size_tolerance = 1; }),
              HasSubstr("size_tolerance"));
  EXPECT_THAT(error_of([](TrackerOptions* o) { o->person_aspect = 0; }),
              HasSubstr("person_aspect"));
}

}  // namespace
}  // namespace campos::engine::track
