// The detection stage's kinds and the hybrid's scheduling: when the CNN runs follows the frames'
// timestamps (so the camera's frame rate), exactly every k-th frame at a steady rate, without
// drift when the timestamps jitter, and at once again when a source restarts; the motion kind
// gives the tracker the background model's boxes and never needs a model; the hybrid's CNN boxes
// carried by optical flow follow what moves inside their bodies and are dropped where the flow
// finds nothing to follow.
#include "engine/pipeline/frame_detector.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <random>
#include <tuple>

#include <opencv2/imgproc.hpp>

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

TEST(AnalysisScale, TheSmallestWholeFactorThatFits) {
  auto at = [](int w, int h, int side) {
    const AnalysisScale s = ChooseAnalysisScale({w, h}, side);
    return std::make_tuple(s.working.width, s.working.height, s.factor);
  };
  EXPECT_EQ(at(768, 576, 800), std::make_tuple(768, 576, 1));
  EXPECT_EQ(at(1280, 720, 800), std::make_tuple(640, 360, 2));
  EXPECT_EQ(at(1920, 1080, 800), std::make_tuple(640, 360, 3));
  EXPECT_EQ(at(3840, 2160, 800), std::make_tuple(768, 432, 5));
  EXPECT_EQ(at(1080, 1920, 800), std::make_tuple(360, 640, 3));  // portrait: the longer side
  EXPECT_EQ(at(768, 576, 640), std::make_tuple(384, 288, 2));
  EXPECT_EQ(at(1920, 1080, 0), std::make_tuple(1920, 1080, 1));  // 0: as they come
  // A ragged edge: 1000 / 3 = 333 working columns; the scale maps them onto all 1000.
  const AnalysisScale ragged = ChooseAnalysisScale({1000, 600}, 400);
  EXPECT_EQ(ragged.factor, 3);
  EXPECT_EQ(ragged.working, cv::Size(333, 200));
  EXPECT_NEAR(ragged.sx * 333, 1000, 1e-9);
  EXPECT_NEAR(ragged.sy * 200, 600, 1e-9);
}

TEST(AnalysisScale, DetectionsGoBackToTheStreamsPixels) {
  const AnalysisScale s = ChooseAnalysisScale({1920, 1080}, 800);
  detect::Detection d;
  d.box_px = {10, 20, 30, 60};
  d.centroid_px = {25, 50};
  d.foot_px = {24, 80};
  d.head_px = {26, 20};
  d.area_px = 1000;
  d.score = 0.7f;
  d.cls = ObjectClass::kCar;
  const detect::Detection out = ToStreamPixels(d, s);
  EXPECT_EQ(out.box_px, cv::Rect2f(30, 60, 90, 180));
  EXPECT_EQ(out.centroid_px, cv::Point2f(75, 150));
  EXPECT_EQ(out.foot_px, cv::Point2f(72, 240));
  EXPECT_EQ(out.head_px, cv::Point2f(78, 60));
  EXPECT_FLOAT_EQ(out.area_px, 9000);
  EXPECT_EQ(out.score, 0.7f);
  EXPECT_EQ(out.cls, ObjectClass::kCar);
}

// Simulated people rendered at 960x720 and analysed at 480x360 (factor 2): the boxes are exactly
// those of the working-size frame, doubled, and their feet land near the people's true feet in
// the stream's pixels (the camera's projection of where each one stands).
TEST(FrameDetector, AtAWorkingSizeItsBoxesAreInTheStreamsPixels) {
  auto live = sim::LiveScene::Create(sim::DefaultScene(1, 3, 8, 10, {960, 720}, 7));
  ASSERT_TRUE(live.ok());
  FrameDetectorOptions half_options;
  half_options.analysis_long_side = 480;
  FrameDetectorOptions as_given;
  as_given.analysis_long_side = 0;
  auto half = FrameDetector::Create(half_options);
  auto small = FrameDetector::Create(as_given);  // fed the frames scaled down beforehand
  auto full = FrameDetector::Create(as_given);   // at the stream's size
  ASSERT_TRUE(half.ok() && small.ok() && full.ok());
  const calib::Calibration calibration = live->calibration(0);
  // The distance from each detection's foot to the nearest person's true foot, stream pixels.
  auto miss = [&](const detect::Detection& d, long k) {
    double best = 1e9;
    for (const auto& person : live->People(k)) {
      auto foot = calibration.camera.Project({person.position_m.x(), person.position_m.y(), 0});
      if (foot.ok()) {
        best = std::min(best, std::hypot(foot->x() - d.foot_px.x, foot->y() - d.foot_px.y));
      }
    }
    return best;
  };
  auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v.empty() ? 1e9 : v[v.size() / 2];
  };
  std::vector<double> misses_px, full_misses_px;
  for (long k = 0; k < live->frame_count(); ++k) {
    auto frame = live->Render(0, k);
    ASSERT_TRUE(frame.ok());
    cv::Mat scaled;
    cv::resize(frame->image, scaled, {480, 360}, 0, 0, cv::INTER_AREA);
    auto a = (*half)->Process(frame->image, frame->time_s);
    auto b = (*small)->Process(scaled, frame->time_s);
    auto c = (*full)->Process(frame->image, frame->time_s);
    ASSERT_TRUE(a.ok() && b.ok() && c.ok());
    for (const auto& d : c->shown) full_misses_px.push_back(miss(d, k));
    EXPECT_EQ((*half)->scale().working, cv::Size(480, 360));
    ASSERT_EQ(a->shown.size(), b->shown.size()) << k;
    for (std::size_t i = 0; i < a->shown.size(); ++i) {
      const detect::Detection& d = a->shown[i];
      const detect::Detection& e = b->shown[i];
      EXPECT_EQ(d.box_px, cv::Rect2f(2 * e.box_px.x, 2 * e.box_px.y, 2 * e.box_px.width,
                                     2 * e.box_px.height));
      EXPECT_EQ(d.foot_px, 2 * e.foot_px);
      misses_px.push_back(miss(d, k));
    }
  }
  ASSERT_GT(misses_px.size(), 20u);
  // Near the true feet (boxes left at the working scale would miss by hundreds of pixels). Less
  // near than the full size's: at half the pixels the motion model loses the feet's last rows
  // (measured here: a median of 11.4 px against 4.1; the cost in metres is bench-service's).
  EXPECT_LT(median(full_misses_px), 10);
  EXPECT_LT(median(misses_px), 20) << "full size " << median(full_misses_px) << " px";
}

// detect_hz: the motion kind analyses 5 frames a second of a 10 fps stream, every other frame;
// the frames between are passed over, with nothing in them.
TEST(FrameDetector, TheDetectionRatePassesFramesOver) {
  auto live = sim::LiveScene::Create(sim::DefaultScene(1, 3, 6, 10, {320, 240}, 7));
  ASSERT_TRUE(live.ok());
  FrameDetectorOptions options;
  options.detect_hz = 5;
  auto made = FrameDetector::Create(options);
  ASSERT_TRUE(made.ok());
  std::vector<long> analysed;
  for (long k = 0; k < live->frame_count(); ++k) {
    auto frame = live->Render(0, k);
    ASSERT_TRUE(frame.ok());
    auto out = (*made)->Process(frame->image, frame->time_s);
    ASSERT_TRUE(out.ok());
    if (out->analysed) {
      analysed.push_back(k);
    } else {
      EXPECT_TRUE(out->shown.empty());
      EXPECT_TRUE(out->input.detections.empty());
    }
  }
  ASSERT_EQ(static_cast<long>(analysed.size()), (live->frame_count() + 1) / 2);
  for (std::size_t i = 0; i < analysed.size(); ++i)
    EXPECT_EQ(analysed[i], 2 * static_cast<long>(i));
  EXPECT_EQ((*made)->stats().analysed, static_cast<long>(analysed.size()));
  EXPECT_EQ((*made)->stats().motion_runs, static_cast<long>(analysed.size()));

  for (double bad : {-1.0, 2000.0}) {
    FrameDetectorOptions o;
    o.detect_hz = bad;
    EXPECT_FALSE(FrameDetector::Create(o).ok()) << bad;
  }
  for (int bad : {-1, 32, 9000}) {
    FrameDetectorOptions o;
    o.analysis_long_side = bad;
    EXPECT_FALSE(FrameDetector::Create(o).ok()) << bad;
  }
}

// A grey picture of random 4x4-pixel blocks: texture that corners and flow can hold on to.
cv::Mat Texture(cv::Size size, unsigned seed) {
  cv::Mat small(size.height / 4, size.width / 4, CV_8UC1);
  cv::RNG random(seed);
  random.fill(small, cv::RNG::UNIFORM, 0, 256);
  cv::Mat out;
  cv::resize(small, out, size, 0, 0, cv::INTER_LINEAR);
  return out;
}

detect::Detection Box(float x, float y, float w, float h) {
  detect::Detection d;
  d.box_px = {x, y, w, h};
  d.centroid_px = {x + w / 2, y + h / 2};
  d.foot_px = {x + w / 2, y + h};
  d.head_px = {x + w / 2, y};
  d.area_px = w * h;
  d.score = 0.8f;
  d.cls = ObjectClass::kPerson;
  return d;
}

// `picture` moved by (dx, dy) whole pixels; what comes in at the border is flat grey.
cv::Mat Shifted(const cv::Mat& picture, int dx, int dy) {
  cv::Mat out(picture.size(), picture.type(), cv::Scalar(128));
  const cv::Mat m = (cv::Mat_<double>(2, 3) << 1, 0, dx, 0, 1, dy);
  cv::warpAffine(picture, out, m, picture.size(), cv::INTER_NEAREST, cv::BORDER_CONSTANT,
                 cv::Scalar(128));
  return out;
}

TEST(CarryByFlow, BoxesFollowTheirContentAndKeepTheirShape) {
  const cv::Mat before = Texture({320, 240}, 3);
  const cv::Mat after = Shifted(before, 3, -2);
  const std::vector<detect::Detection> boxes = {Box(60, 60, 40, 100), Box(200, 80, 30, 80)};
  FlowCarryStats stats;
  const auto moved = CarryByFlow(before, after, boxes, HybridOptions(), &stats);
  ASSERT_EQ(moved.size(), 2u);
  EXPECT_EQ(stats.carried, 2);
  EXPECT_EQ(stats.dropped, 0);
  for (std::size_t b = 0; b < 2; ++b) {
    EXPECT_NEAR(moved[b].box_px.x - boxes[b].box_px.x, 3.0f, 0.25f) << b;
    EXPECT_NEAR(moved[b].box_px.y - boxes[b].box_px.y, -2.0f, 0.25f) << b;
    EXPECT_FLOAT_EQ(moved[b].box_px.width, boxes[b].box_px.width);
    EXPECT_FLOAT_EQ(moved[b].box_px.height, boxes[b].box_px.height);
    EXPECT_NEAR(moved[b].foot_px.y - boxes[b].foot_px.y, -2.0f, 0.25f) << b;
    EXPECT_EQ(moved[b].cls, ObjectClass::kPerson);
    EXPECT_FLOAT_EQ(moved[b].score, boxes[b].score);
  }
}

TEST(CarryByFlow, AWalkerIsFollowedNotTheBackgroundItsBoxTakesIn) {
  // A textured background that stands still and a textured body (the box's middle half, all
  // its height) that walks 4 px to the right: the box takes in as much background as body, and
  // follows the body.
  const cv::Mat background = Texture({320, 240}, 5);
  const cv::Mat body = Texture({20, 100}, 9);
  cv::Mat before = background.clone(), after = background.clone();
  body.copyTo(before(cv::Rect(110, 70, 20, 100)));
  body.copyTo(after(cv::Rect(114, 70, 20, 100)));
  const auto moved = CarryByFlow(before, after, {Box(100, 70, 40, 100)}, HybridOptions());
  ASSERT_EQ(moved.size(), 1u);
  EXPECT_NEAR(moved[0].box_px.x, 104.0f, 0.5f);
  EXPECT_NEAR(moved[0].box_px.y, 70.0f, 0.5f);
}

TEST(CarryByFlow, BoxesWithNothingToFollowAreDropped) {
  cv::Mat before = Texture({320, 240}, 4);
  before(cv::Rect(0, 0, 160, 240)).setTo(90);  // a flat left half: no corners there
  const cv::Mat after = Shifted(before, 2, 0);
  FlowCarryStats stats;
  const auto moved = CarryByFlow(before, after, {Box(40, 60, 40, 100), Box(220, 60, 40, 100)},
                                 HybridOptions(), &stats);
  ASSERT_EQ(moved.size(), 1u);
  EXPECT_NEAR(moved[0].box_px.x, 222.0f, 0.25f);
  EXPECT_EQ(stats.carried, 1);
  EXPECT_EQ(stats.dropped, 1);
  // No previous frame (the first one), or frames that are not alike: every box is dropped.
  FlowCarryStats none;
  EXPECT_TRUE(
      CarryByFlow(cv::Mat(), after, {Box(220, 60, 40, 100)}, HybridOptions(), &none).empty());
  EXPECT_TRUE(
      CarryByFlow(before, Texture({160, 120}, 4), {Box(20, 20, 20, 40)}, HybridOptions(), &none)
          .empty());
  EXPECT_EQ(none.dropped, 2);
}

TEST(HybridOptions, FlowSettingsAreChecked) {
  std::string error;
  EXPECT_TRUE(HybridOptions().IsValid(&error)) << error;
  EXPECT_TRUE(HybridOptions().flow_between);
  HybridOptions o;
  o.flow_min_score = 1.5f;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_THAT(error, HasSubstr("flow_min_score"));
  o = HybridOptions();
  o.flow_min_points = o.flow_points + 1;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_THAT(error, HasSubstr("flow_min_points"));
  o = HybridOptions();
  o.flow_max_error_px = 0;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_THAT(error, HasSubstr("flow_max_error_px"));
}

}  // namespace
}  // namespace campos::engine::pipeline
