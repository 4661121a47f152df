// The CNN detector: NanoDet's decoding on hand-built output tensors (a known box at the right
// pixels, its class, NMS, the classes dropped, the score threshold); the identification of the
// outputs by shape; and CnnModel on tiny ONNX models serialised by the test
// (tests/support/onnx_fixture.hpp): its checksum, format and output refusals, a net's results
// against the same graph computed by hand, determinism, and nets on several threads. The real
// model on real frames: tests/integration/cnn_pets_test.cpp.
#include "engine/detect/cnn_detector.hpp"

#include <limits>
#include <thread>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "engine/sha256.hpp"
#include "tests/support/onnx_fixture.hpp"
#include "tests/support/same_detections.hpp"

namespace campos::engine::detect {
namespace cnn_test {

using ::testing::HasSubstr;
using ::testing::StartsWith;

// NanoDet's six outputs for an input of `input` pixels, all cells at score 0 and uniform box
// distributions, in NanoDet's order (scores 8, 16, 32, then boxes 8, 16, 32).
class Tensors {
 public:
  explicit Tensors(cv::Size input) : input_(input) {
    for (int s : kNanoDetStrides) {
      const int cells[] = {1, (input.width / s) * (input.height / s), kNanoDetClasses};
      scores_.emplace_back(3, cells, CV_32F, cv::Scalar(0));
    }
    for (int s : kNanoDetStrides) {
      const int cells[] = {1, (input.width / s) * (input.height / s), kNanoDetBoxValues};
      boxes_.emplace_back(3, cells, CV_32F, cv::Scalar(0));
    }
  }

  // Cell (x, y) of stride level `level` (0: 8, 1: 16, 2: 32) scores `score` for COCO `label`; its
  // box's sides (left, top, right, bottom) lie `bins` strides from the cell's centre: a logit of
  // 30 on that bin (two equal logits when a side's distance is a half: the expectation).
  void Plant(int level, int x, int y, int label, float score, std::array<float, 4> bins) {
    const int s = kNanoDetStrides[static_cast<std::size_t>(level)];
    const int cell = y * (input_.width / s) + x;
    scores_[static_cast<std::size_t>(level)].ptr<float>(0, cell)[label] = score;
    float* dist = boxes_[static_cast<std::size_t>(level)].ptr<float>(0, cell);
    for (int side = 0; side < 4; ++side) {
      float* bin = dist + side * kNanoDetBins;
      std::fill(bin, bin + kNanoDetBins, 0.f);
      const float b = bins[static_cast<std::size_t>(side)];
      const int lo = static_cast<int>(std::floor(b));
      bin[lo] = 30;
      if (b > static_cast<float>(lo)) bin[lo + 1] = 30;
    }
  }
  void Score(int level, int x, int y, int label, float score) {
    const int s = kNanoDetStrides[static_cast<std::size_t>(level)];
    scores_[static_cast<std::size_t>(level)].ptr<float>(0, y * (input_.width / s) + x)[label] =
        score;
  }

  std::vector<cv::Mat> All() const {
    std::vector<cv::Mat> v = scores_;
    v.insert(v.end(), boxes_.begin(), boxes_.end());
    return v;
  }

 private:
  cv::Size input_;
  std::vector<cv::Mat> scores_;
  std::vector<cv::Mat> boxes_;
};

constexpr int kPerson = 0, kCar = 2, kTruck = 7, kDog = 16;

void ExpectBox(const cv::Rect2f& box, float x, float y, float w, float h) {
  EXPECT_NEAR(box.x, x, 1e-3);
  EXPECT_NEAR(box.y, y, 1e-3);
  EXPECT_NEAR(box.width, w, 1e-3);
  EXPECT_NEAR(box.height, h, 1e-3);
}

TEST(DecodeNanoDet, KnownBoxAtTheFramesPixels) {
  // Input 64x64, frame 128x96: x scales by 2, y by 1.5.
  Tensors t({64, 64});
  // Stride 8, cell (3, 2): centre (28, 20); sides 2, 1, 3, 4 strides away: input box
  // [12, 52] x [12, 52].
  t.Plant(0, 3, 2, kPerson, 0.9f, {2, 1, 3, 4});
  auto found = DecodeNanoDet(t.All(), {64, 64}, {128, 96}, CnnOptions());
  ASSERT_EQ(found.size(), 1u);
  const Detection& d = found[0];
  ExpectBox(d.box_px, 24, 18, 80, 60);
  EXPECT_EQ(d.cls, ObjectClass::kPerson);
  EXPECT_FLOAT_EQ(d.score, 0.9f);
  EXPECT_NEAR(d.centroid_px.x, 64, 1e-3);
  EXPECT_NEAR(d.centroid_px.y, 48, 1e-3);
  EXPECT_NEAR(d.foot_px.x, 64, 1e-3);
  EXPECT_NEAR(d.foot_px.y, 78, 1e-3);
  EXPECT_NEAR(d.head_px.x, 64, 1e-3);
  EXPECT_NEAR(d.head_px.y, 18, 1e-3);
  EXPECT_NEAR(d.area_px, 4800, 0.1);
}

TEST(DecodeNanoDet, SidesAreTheSoftmaxExpectation) {
  // Two equal logits on bins 2 and 3: the side lies 2.5 strides away, not 2 or 3.
  Tensors t({64, 64});
  t.Plant(1, 2, 2, kCar, 0.7f, {1.5f, 1, 1.5f, 0.5f});  // stride 16, centre (40, 40)
  auto found = DecodeNanoDet(t.All(), {64, 64}, {64, 64}, CnnOptions());
  ASSERT_EQ(found.size(), 1u);
  ExpectBox(found[0].box_px, 40 - 24, 40 - 16, 24 + 24, 16 + 8);
  EXPECT_EQ(found[0].cls, ObjectClass::kCar);
}

TEST(DecodeNanoDet, BoxesAreClippedToTheFrame) {
  Tensors t({64, 64});
  t.Plant(2, 0, 0, kPerson, 0.8f, {10, 10, 1, 1});  // stride 32, centre (16, 16)
  auto found = DecodeNanoDet(t.All(), {64, 64}, {64, 64}, CnnOptions());
  ASSERT_EQ(found.size(), 1u);
  ExpectBox(found[0].box_px, 0, 0, 48, 48);
}

TEST(DecodeNanoDet, NmsRemovesADuplicateOfOneClassOnly) {
  Tensors t({64, 64});
  t.Plant(0, 3, 2, kPerson, 0.9f, {2, 1, 3, 4});  // input box [12, 52] x [12, 52]
  t.Plant(0, 4, 2, kPerson, 0.8f, {3, 1, 2, 4});  // the same box from the next cell: removed
  t.Plant(0, 3, 3, kPerson, 0.6f, {2, 2, 3, 3});  // the same box again, a row down: removed
  t.Plant(0, 4, 3, kCar, 0.5f, {3, 2, 2, 3});     // a car there: another class, kept
  t.Plant(0, 7, 7, kPerson, 0.4f, {0.5f, 0.5f, 0.5f, 0.5f});  // elsewhere: kept
  auto found = DecodeNanoDet(t.All(), {64, 64}, {64, 64}, CnnOptions());
  ASSERT_EQ(found.size(), 3u);
  EXPECT_FLOAT_EQ(found[0].score, 0.9f);
  EXPECT_EQ(found[0].cls, ObjectClass::kPerson);
  EXPECT_FLOAT_EQ(found[1].score, 0.5f);
  EXPECT_EQ(found[1].cls, ObjectClass::kCar);
  ExpectBox(found[1].box_px, 12, 12, 40, 40);
  EXPECT_FLOAT_EQ(found[2].score, 0.4f);
  ExpectBox(found[2].box_px, 56, 56, 8, 8);

  // A looser NMS threshold than the overlap keeps them all.
  CnnOptions loose;
  loose.nms_iou = 1.0f;
  EXPECT_EQ(DecodeNanoDet(t.All(), {64, 64}, {64, 64}, loose).size(), 5u);
}

TEST(DecodeNanoDet, OnlyTheClassesCamposKeeps) {
  Tensors t({64, 64});
  t.Plant(0, 1, 1, kDog, 0.95f, {1, 1, 1, 1});               // a dog alone: dropped
  t.Plant(0, 5, 1, kDog, 0.95f, {1, 1, 1, 1});               // a dog, and a person at 0.3:
  t.Score(0, 5, 1, kPerson, 0.3f);                           //   the person
  t.Plant(2, 1, 1, kTruck, 0.6f, {0.5f, 0.5f, 0.5f, 0.5f});  // a truck
  auto found = DecodeNanoDet(t.All(), {64, 64}, {64, 64}, CnnOptions());
  ASSERT_EQ(found.size(), 2u);
  EXPECT_EQ(found[0].cls, ObjectClass::kTruck);
  EXPECT_FLOAT_EQ(found[0].score, 0.6f);
  EXPECT_EQ(found[1].cls, ObjectClass::kPerson);
  EXPECT_FLOAT_EQ(found[1].score, 0.3f);
  ExpectBox(found[1].box_px, 36, 4, 16, 16);  // stride 8 cell (5, 1): centre (44, 12)
}

TEST(DecodeNanoDet, ScoreThreshold) {
  Tensors t({64, 64});
  t.Plant(0, 1, 1, kPerson, 0.09f, {1, 1, 1, 1});
  t.Plant(0, 4, 4, kPerson, 0.1f, {1, 1, 1, 1});
  t.Plant(0, 7, 7, kPerson, 0.3f, {1, 1, 1, 1});
  EXPECT_EQ(DecodeNanoDet(t.All(), {64, 64}, {64, 64}, CnnOptions()).size(), 2u);
  CnnOptions high;
  high.min_score = 0.5f;
  EXPECT_TRUE(DecodeNanoDet(t.All(), {64, 64}, {64, 64}, high).empty());
  high.min_score = 0.3f;
  EXPECT_EQ(DecodeNanoDet(t.All(), {64, 64}, {64, 64}, high).size(), 1u);
}

TEST(DecodeNanoDet, ScoresAndBoxesThatAreNotFiniteAreSkipped) {
  Tensors t({64, 64});
  t.Plant(0, 1, 1, kPerson, std::numeric_limits<float>::quiet_NaN(), {1, 1, 1, 1});
  t.Plant(0, 3, 3, kPerson, std::numeric_limits<float>::infinity(), {1, 1, 1, 1});
  t.Score(0, 3, 3, kCar, 0.4f);  // the cell's finite score stands
  t.Plant(0, 6, 6, kPerson, 0.8f, {1, 1, 1, 1});
  auto bins = t.All();
  bins[3].ptr<float>(0, 6 * 8 + 6)[0] = std::numeric_limits<float>::infinity();  // its left side
  auto found = DecodeNanoDet(bins, {64, 64}, {64, 64}, CnnOptions());
  ASSERT_EQ(found.size(), 1u);
  EXPECT_EQ(found[0].cls, ObjectClass::kCar);
  EXPECT_FLOAT_EQ(found[0].score, 0.4f);
}

TEST(DecodeNanoDet, OutputsInAnyOrder) {
  Tensors t({96, 64});
  t.Plant(1, 4, 2, kPerson, 0.9f, {1, 2, 1, 1});  // stride 16: centre (72, 40)
  auto shuffled = t.All();
  std::reverse(shuffled.begin(), shuffled.end());
  std::swap(shuffled[1], shuffled[4]);
  auto found = DecodeNanoDet(shuffled, {96, 64}, {96, 64}, CnnOptions());
  ASSERT_EQ(found.size(), 1u);
  ExpectBox(found[0].box_px, 56, 8, 32, 48);
}

TEST(DecodeNanoDet, TensorsThatAreNotNanoDetsGiveNothing) {
  Tensors t({64, 64});
  t.Plant(0, 3, 2, kPerson, 0.9f, {2, 1, 3, 4});
  auto five = t.All();
  five.pop_back();
  EXPECT_TRUE(DecodeNanoDet(five, {64, 64}, {64, 64}, CnnOptions()).empty());
  // Decoded for another input size, the cell counts match no stride.
  EXPECT_TRUE(DecodeNanoDet(t.All(), {96, 64}, {64, 64}, CnnOptions()).empty());
}

TEST(MatchNanoDetOutputs, FindsEachOutputByItsShape) {
  // 416x320: N = 2080, 520, 130.
  auto m = MatchNanoDetOutputs(
      {{1, 130, 44}, {1, 2080, 80}, {520, 80}, {1, 520, 44}, {1, 2080, 44}, {1, 130, 80}},
      {416, 320});
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  EXPECT_EQ(m->scores, (std::array<int, 3>{1, 2, 5}));
  EXPECT_EQ(m->boxes, (std::array<int, 3>{4, 3, 0}));
}

TEST(MatchNanoDetOutputs, RefusesOtherShapes) {
  const cv::Size input(416, 320);
  const std::vector<std::vector<int>> good = {{1, 2080, 80}, {1, 520, 80}, {1, 130, 80},
                                              {1, 2080, 44}, {1, 520, 44}, {1, 130, 44}};
  auto refused = [&](std::vector<std::vector<int>> shapes, const std::string& why) {
    auto m = MatchNanoDetOutputs(shapes, input);
    ASSERT_FALSE(m.ok()) << why;
    EXPECT_EQ(m.status().code(), StatusCode::kInvalidArgument);
    EXPECT_THAT(m.status().message(), StartsWith("the model's outputs are not NanoDet's: "));
    EXPECT_THAT(m.status().message(), HasSubstr(why));
  };
  auto missing = good;
  missing.pop_back();
  refused(missing, "stride 32 lacks its box distributions [1, 130, 44]");
  auto wrong_last = good;
  wrong_last[1] = {1, 520, 81};
  refused(wrong_last, "output 1 [1, 520, 81]: its last dimension is neither 80");
  auto wrong_n = good;
  wrong_n[2] = {1, 128, 80};
  refused(wrong_n, "output 2 [1, 128, 80]: its 128 cells match no stride");
  auto repeated = good;
  repeated.push_back({1, 130, 44});
  refused(repeated, "outputs 5 and 6 are both the box distributions of stride 32");
  auto rank = good;
  rank[0] = {2, 2080, 80};
  refused(rank, "output 0 [2, 2080, 80] is not [1, N, C]");
  refused({}, "the net has no outputs");
}

TEST(CnnOptions, Validity) {
  std::string error;
  EXPECT_TRUE(CnnOptions().IsValid(&error));
  CnnOptions o;
  o.input_width = 416;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_THAT(error, HasSubstr("both"));
  o.input_height = 300;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_THAT(error, HasSubstr("multiples of 32"));
  o.input_height = 320;
  EXPECT_TRUE(o.IsValid(&error));
  o.min_score = 0;
  EXPECT_FALSE(o.IsValid(&error));
  o.min_score = 0.5f;
  o.nms_iou = 1.5f;
  EXPECT_FALSE(o.IsValid(&error));
}

TEST(CnnInputSize, LongerSide416InTheFramesAspect) {
  EXPECT_EQ(CnnInputSize({768, 576}, CnnOptions()), cv::Size(416, 320));
  EXPECT_EQ(CnnInputSize({576, 768}, CnnOptions()), cv::Size(320, 416));
  EXPECT_EQ(CnnInputSize({1280, 720}, CnnOptions()), cv::Size(416, 224));
  EXPECT_EQ(CnnInputSize({352, 288}, CnnOptions()), cv::Size(416, 352));
  EXPECT_EQ(CnnInputSize({2000, 10}, CnnOptions()), cv::Size(416, 32));
  CnnOptions o;
  o.input_width = 320;
  o.input_height = 256;
  EXPECT_EQ(CnnInputSize({768, 576}, o), cv::Size(320, 256));
}

// --- CnnModel on the ONNX fixtures ----------------------------------------------------------

// A frame of coloured blocks and a gradient: the fixture's pooled cells differ from each other.
cv::Mat TestFrame(cv::Size size, int seed) {
  cv::Mat frame(size, CV_8UC3);
  cv::RNG rng(static_cast<std::uint64_t>(seed));
  for (int y = 0; y < size.height; ++y) {
    for (int x = 0; x < size.width; ++x) {
      frame.at<cv::Vec3b>(y, x) = cv::Vec3b(static_cast<uchar>((x * 255) / size.width),
                                            static_cast<uchar>((y * 255) / size.height), 128);
    }
  }
  for (int i = 0; i < 12; ++i) {
    const int w = rng.uniform(4, size.width / 2), h = rng.uniform(4, size.height / 2);
    const cv::Rect r(rng.uniform(0, size.width - w), rng.uniform(0, size.height - h), w, h);
    frame(r).setTo(cv::Scalar(rng.uniform(0, 256), rng.uniform(0, 256), rng.uniform(0, 256)));
  }
  return frame;
}

// NanoDet's input blob, written independently of the detector: B, G, R planes,
// (x - mean) / std.
cv::Mat ReferenceBlob(const cv::Mat& bgr) {
  const double mean[] = {103.53, 116.28, 123.675};
  const double sd[] = {57.375, 57.12, 58.395};
  const int dims[] = {1, 3, bgr.rows, bgr.cols};
  cv::Mat blob(4, dims, CV_32F);
  for (int c = 0; c < 3; ++c) {
    for (int y = 0; y < bgr.rows; ++y) {
      for (int x = 0; x < bgr.cols; ++x) {
        blob.ptr<float>(0, c)[y * bgr.cols + x] =
            static_cast<float>((bgr.at<cv::Vec3b>(y, x)[c] - mean[c]) / sd[c]);
      }
    }
  }
  return blob;
}

std::shared_ptr<const CnnModel> LoadOrDie(const std::string& bytes) {
  auto model = CnnModel::FromBytes(bytes, "");
  EXPECT_TRUE(model.ok()) << model.status().ToString();
  return model.ok() ? *model : nullptr;
}

void ExpectSameDetections(const std::vector<Detection>& a, const std::vector<Detection>& b,
                          float tolerance) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].cls, b[i].cls) << i;
    EXPECT_NEAR(a[i].score, b[i].score, tolerance) << i;
    EXPECT_NEAR(a[i].box_px.x, b[i].box_px.x, tolerance * 100) << i;
    EXPECT_NEAR(a[i].box_px.y, b[i].box_px.y, tolerance * 100) << i;
    EXPECT_NEAR(a[i].box_px.width, b[i].box_px.width, tolerance * 100) << i;
    EXPECT_NEAR(a[i].box_px.height, b[i].box_px.height, tolerance * 100) << i;
  }
}

TEST(CnnModel, LoadsANanoDetShapedModel) {
  testing::OnnxFixture fixture;
  fixture.outputs = testing::NanoDetShapedOutputs();
  const std::string bytes = testing::BuildOnnxFixture(&fixture);
  auto model = LoadOrDie(bytes);
  ASSERT_TRUE(model);
  EXPECT_EQ(model->sha256(), Sha256Hex(bytes));
  EXPECT_TRUE(model->fixed_input());
  // A fixed-size model runs at its own size, whatever the frame or the options.
  CnnOptions o;
  o.input_width = 416;
  o.input_height = 320;
  EXPECT_EQ(model->InputSize({768, 576}, o), cv::Size(64, 64));
}

TEST(CnnModel, DetectsWhatItsGraphComputes) {
  testing::OnnxFixture fixture;
  fixture.outputs = testing::NanoDetShapedOutputs();
  auto model = LoadOrDie(testing::BuildOnnxFixture(&fixture));
  ASSERT_TRUE(model);
  // At the input's size, then a frame twice as wide and 1.5 times as high (resized to 64x64,
  // boxes scaled back).
  for (cv::Size size : {cv::Size(64, 64), cv::Size(128, 96)}) {
    const cv::Mat frame = TestFrame(size, 7);
    cv::Mat input = frame;
    if (size != cv::Size(64, 64)) cv::resize(frame, input, {64, 64}, 0, 0, cv::INTER_LINEAR);
    const auto expected = DecodeNanoDet(testing::FixtureForward(fixture, ReferenceBlob(input)),
                                        {64, 64}, size, CnnOptions());
    ASSERT_GT(expected.size(), 2u) << "the fixture should find something in the test frame";
    auto found = model->Detect(frame, CnnOptions());
    ASSERT_TRUE(found.ok()) << found.status().ToString();
    ExpectSameDetections(*found, expected, 1e-4f);
  }
}

TEST(CnnModel, GreyFramesAreTakenAsBgr) {
  testing::OnnxFixture fixture;
  fixture.outputs = testing::NanoDetShapedOutputs();
  auto model = LoadOrDie(testing::BuildOnnxFixture(&fixture));
  ASSERT_TRUE(model);
  cv::Mat grey, bgr;
  cv::cvtColor(TestFrame({64, 64}, 3), grey, cv::COLOR_BGR2GRAY);
  cv::cvtColor(grey, bgr, cv::COLOR_GRAY2BGR);
  auto from_grey = model->Detect(grey, CnnOptions());
  auto from_bgr = model->Detect(bgr, CnnOptions());
  ASSERT_TRUE(from_grey.ok() && from_bgr.ok());
  EXPECT_FALSE(from_grey->empty());
  EXPECT_TRUE(testing::SameDetections(*from_grey, *from_bgr));
}

TEST(CnnModel, DynamicInputTakesTheSizeFromTheOptions) {
  testing::OnnxFixture fixture;
  fixture.dynamic = true;
  fixture.outputs = testing::NanoDetShapedOutputs();
  auto model = LoadOrDie(testing::BuildOnnxFixture(&fixture));
  ASSERT_TRUE(model);
  EXPECT_FALSE(model->fixed_input());
  EXPECT_EQ(model->InputSize({768, 576}, CnnOptions()), cv::Size(416, 320));
  CnnOptions o;
  o.input_width = 96;
  o.input_height = 64;
  const cv::Mat frame = TestFrame({96, 64}, 11);
  const auto expected =
      DecodeNanoDet(testing::FixtureForward(fixture, ReferenceBlob(frame)), {96, 64}, {96, 64}, o);
  ASSERT_FALSE(expected.empty());
  auto found = model->Detect(frame, o);
  ASSERT_TRUE(found.ok()) << found.status().ToString();
  ExpectSameDetections(*found, expected, 1e-4f);
  // And at the frame-derived size, 416x320 for 768x576.
  auto big = model->Detect(TestFrame({768, 576}, 12), CnnOptions());
  ASSERT_TRUE(big.ok()) << big.status().ToString();
}

TEST(CnnModel, SameFrameSameDetections) {
  testing::OnnxFixture fixture;
  fixture.outputs = testing::NanoDetShapedOutputs();
  auto model = LoadOrDie(testing::BuildOnnxFixture(&fixture));
  ASSERT_TRUE(model);
  const cv::Mat a = TestFrame({128, 96}, 1), b = TestFrame({128, 96}, 2);
  auto first = model->Detect(a, CnnOptions());
  ASSERT_TRUE(first.ok());
  ASSERT_FALSE(first->empty());
  auto other = model->Detect(b, CnnOptions());  // another frame between the two runs of `a`
  ASSERT_TRUE(other.ok());
  EXPECT_FALSE(testing::SameDetections(*first, *other));
  auto again = model->Detect(a, CnnOptions());
  ASSERT_TRUE(again.ok());
  EXPECT_TRUE(testing::SameDetections(*first, *again));
  // A second model from the same bytes agrees.
  auto twin = LoadOrDie(testing::BuildOnnxFixture(&fixture));
  ASSERT_TRUE(twin);
  auto from_twin = twin->Detect(a, CnnOptions());
  ASSERT_TRUE(from_twin.ok());
  EXPECT_TRUE(testing::SameDetections(*first, *from_twin));
}

TEST(CnnModel, OneModelOnSeveralThreads) {
  testing::OnnxFixture fixture;
  fixture.outputs = testing::NanoDetShapedOutputs();
  auto model = LoadOrDie(testing::BuildOnnxFixture(&fixture));
  ASSERT_TRUE(model);
  std::vector<cv::Mat> frames;
  std::vector<std::vector<Detection>> expected;
  for (int i = 0; i < 4; ++i) {
    frames.push_back(TestFrame({128, 96}, 20 + i));
    expected.push_back(std::move(model->Detect(frames.back(), CnnOptions())).value());
  }
  // Each thread builds its own net and runs every frame many times, all at once.
  std::vector<int> mismatches(4, 0);
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&, t] {
      for (int round = 0; round < 20; ++round) {
        const auto i = static_cast<std::size_t>((t + round) % 4);
        auto found = model->Detect(frames[i], CnnOptions());
        if (!found.ok() || !testing::SameDetections(*found, expected[i]))
          ++mismatches[static_cast<std::size_t>(t)];
      }
    });
  }
  for (auto& thread : threads) thread.join();
  EXPECT_EQ(mismatches, std::vector<int>(4, 0));
}

TEST(CnnModel, ChecksumRefusals) {
  testing::OnnxFixture fixture;
  fixture.outputs = testing::NanoDetShapedOutputs();
  const std::string bytes = testing::BuildOnnxFixture(&fixture);
  const std::string actual = Sha256Hex(bytes);
  std::string upper = actual;
  for (auto& c : upper) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  EXPECT_TRUE(CnnModel::FromBytes(bytes, upper).ok()) << "the checksum's case does not matter";

  const std::string other = Sha256Hex("another model");
  auto mismatch = CnnModel::FromBytes(bytes, other);
  ASSERT_FALSE(mismatch.ok());
  EXPECT_EQ(mismatch.status().code(), StatusCode::kDataLoss);
  EXPECT_THAT(mismatch.status().message(), HasSubstr(actual));
  EXPECT_THAT(mismatch.status().message(), HasSubstr(other));

  // One byte changed in a weight: still ONNX, but not the file the checksum names.
  std::string corrupt = bytes;
  corrupt[corrupt.size() / 2] = static_cast<char>(corrupt[corrupt.size() / 2] ^ 0x40);
  auto corrupted = CnnModel::FromBytes(corrupt, actual);
  ASSERT_FALSE(corrupted.ok());
  EXPECT_EQ(corrupted.status().code(), StatusCode::kDataLoss);

  auto malformed = CnnModel::FromBytes(bytes, "abc123");
  ASSERT_FALSE(malformed.ok());
  EXPECT_EQ(malformed.status().code(), StatusCode::kInvalidArgument);
  EXPECT_THAT(malformed.status().message(), HasSubstr("not a SHA-256"));
}

TEST(CnnModel, RefusesBytesThatAreNotOnnx) {
  for (const std::string& bytes :
       {std::string("this is a text file, not a model\n"), std::string(),
        std::string("\x08\x07\x12\x05hello\x3a\xff\xff\xff\xff\x0f", 15)}) {
    auto model = CnnModel::FromBytes(bytes, "");
    ASSERT_FALSE(model.ok()) << bytes.size() << " bytes";
    EXPECT_EQ(model.status().code(), StatusCode::kInvalidArgument);
    EXPECT_THAT(model.status().message(), HasSubstr("not an ONNX model"));
  }
}

TEST(CnnModel, RefusesOnnxThatOpenCvCannotRun) {
  // Well-formed ONNX (an input, one node, an output with its shape), but an operator no ONNX
  // runtime knows: OpenCV's importer refuses it, and FromBytes says so.
  using namespace testing::onnx_wire;
  const std::vector<std::int64_t> in_dims = {1, 3, 64, 64}, out_dims = {1, 3, 64, 64};
  std::string graph;
  Len(&graph, 1, Node("NoSuchOperator", {"input"}, "out", {}));
  Len(&graph, 2, "unknown-op");
  Len(&graph, 11, ValueInfo("input", &in_dims));
  Len(&graph, 12, ValueInfo("out", &out_dims));
  std::string model, opset;
  Int(&model, 1, 7);
  Len(&model, 7, graph);
  Len(&opset, 1, "");
  Int(&opset, 2, 11);
  Len(&model, 8, opset);
  ASSERT_TRUE(ReadOnnxInput(model).ok());
  auto refused = CnnModel::FromBytes(model, "");
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.status().code(), StatusCode::kInvalidArgument);
  EXPECT_THAT(refused.status().message(), StartsWith("not an ONNX model OpenCV can read: "));
}

TEST(CnnModel, RefusesAModelWhoseOutputsAreNotNanoDets) {
  struct Case {
    std::string name;
    std::vector<testing::OnnxOutputSpec> outputs;
    std::string why;
  };
  std::vector<Case> cases;
  {
    auto v = testing::NanoDetShapedOutputs();
    v.erase(v.begin());  // no boxes at stride 32
    cases.push_back({"five outputs", v, "stride 32 lacks its box distributions"});
  }
  {
    auto v = testing::NanoDetShapedOutputs();
    v[1].channels = 40;  // stride 16's boxes with 40 values
    cases.push_back({"wrong last dim", v, "[1, 16, 40]: its last dimension is neither 80"});
  }
  {
    auto v = testing::NanoDetShapedOutputs();
    v[3].stride = 4;  // stride 32's scores on a finer grid than any NanoDet stride
    cases.push_back({"wrong N", v, "[1, 256, 80]: its 256 cells match no stride"});
  }
  for (auto& c : cases) {
    testing::OnnxFixture fixture;
    fixture.outputs = c.outputs;
    auto model = CnnModel::FromBytes(testing::BuildOnnxFixture(&fixture), "");
    ASSERT_FALSE(model.ok()) << c.name;
    EXPECT_EQ(model.status().code(), StatusCode::kInvalidArgument) << c.name;
    EXPECT_THAT(model.status().message(), StartsWith("the model's outputs are not NanoDet's: "))
        << c.name;
    EXPECT_THAT(model.status().message(), HasSubstr(c.why)) << c.name;
  }
}

TEST(CnnModel, RefusesAFixedInputThatIsNotAMultipleOf32) {
  testing::OnnxFixture fixture;
  fixture.width = 80;
  fixture.outputs = {{8, 80, true, {}, {}}, {8, 44, false, {}, {}}};
  auto model = CnnModel::FromBytes(testing::BuildOnnxFixture(&fixture), "");
  ASSERT_FALSE(model.ok());
  EXPECT_THAT(model.status().message(), HasSubstr("80x64, not multiples of 32"));
}

TEST(CnnModel, RefusesFramesItCannotTake) {
  testing::OnnxFixture fixture;
  fixture.outputs = testing::NanoDetShapedOutputs();
  auto model = LoadOrDie(testing::BuildOnnxFixture(&fixture));
  ASSERT_TRUE(model);
  EXPECT_EQ(model->Detect(cv::Mat(), CnnOptions()).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(
      model->Detect(cv::Mat(64, 64, CV_16UC3, cv::Scalar::all(0)), CnnOptions()).status().code(),
      StatusCode::kInvalidArgument);
  CnnOptions bad;
  bad.min_score = 2;
  EXPECT_EQ(model->Detect(TestFrame({64, 64}, 1), bad).status().code(),
            StatusCode::kInvalidArgument);
}

TEST(CnnModel, ModelsComeAndGo) {
  // Each model's nets are its own: a model destroyed, a new one made (perhaps at the same
  // address), the new one's detections are its own model's.
  testing::OnnxFixture fixed;
  fixed.outputs = testing::NanoDetShapedOutputs();
  testing::OnnxFixture wide;
  wide.width = 96;
  wide.outputs = testing::NanoDetShapedOutputs();
  const cv::Mat frame = TestFrame({96, 64}, 5);
  std::vector<Detection> from_fixed;
  {
    auto model = LoadOrDie(testing::BuildOnnxFixture(&fixed));
    ASSERT_TRUE(model);
    from_fixed = std::move(model->Detect(frame, CnnOptions())).value();
  }
  auto model = LoadOrDie(testing::BuildOnnxFixture(&wide));
  ASSERT_TRUE(model);
  EXPECT_EQ(model->InputSize(frame.size(), CnnOptions()), cv::Size(96, 64));
  auto found = model->Detect(frame, CnnOptions());
  ASSERT_TRUE(found.ok()) << found.status().ToString();
  const auto expected = DecodeNanoDet(testing::FixtureForward(wide, ReferenceBlob(frame)), {96, 64},
                                      {96, 64}, CnnOptions());
  ExpectSameDetections(*found, expected, 1e-4f);
}

// --- ReadOnnxInput: the declared input, read from the protobuf by hand ---------------------

// A ModelProto whose graph declares `inputs` (name, dims; -1 symbolic) and holds initializers
// named `initializers`.
std::string ModelWithInputs(
    const std::vector<std::pair<std::string, std::vector<std::int64_t>>>& inputs,
    const std::vector<std::string>& initializers) {
  using namespace testing::onnx_wire;
  std::string graph;
  for (const auto& name : initializers) Len(&graph, 5, FloatTensor(name, {1}, {0.5f}));
  for (const auto& [name, dims] : inputs) Len(&graph, 11, ValueInfo(name, &dims, {"h", "w"}));
  std::string model;
  Int(&model, 1, 7);
  Len(&model, 7, graph);
  return model;
}

TEST(ReadOnnxInput, TheInputThatIsNotAnInitializer) {
  // Older IR versions list the initializers among the graph's inputs too.
  auto input = ReadOnnxInput(
      ModelWithInputs({{"w0", {1}}, {"image", {1, 3, -1, -1}}, {"b0", {1}}}, {"w0", "b0"}));
  ASSERT_TRUE(input.ok()) << input.status().ToString();
  EXPECT_EQ(input->name, "image");
  EXPECT_EQ(input->dims, (std::vector<std::int64_t>{1, 3, -1, -1}));

  auto fixed = ReadOnnxInput(ModelWithInputs({{"input", {1, 3, 320, 416}}}, {}));
  ASSERT_TRUE(fixed.ok());
  EXPECT_EQ(fixed->dims, (std::vector<std::int64_t>{1, 3, 320, 416}));

  auto two = ReadOnnxInput(ModelWithInputs({{"a", {1, 3, 32, 32}}, {"b", {1, 3, 32, 32}}}, {}));
  ASSERT_FALSE(two.ok());
  EXPECT_THAT(two.status().message(), HasSubstr("the model has 2 inputs"));
  auto none = ReadOnnxInput(ModelWithInputs({{"w0", {1}}}, {"w0"}));
  ASSERT_FALSE(none.ok());
  EXPECT_THAT(none.status().message(), HasSubstr("the model has 0 inputs"));
}

TEST(ReadOnnxInput, TruncatedOrDamagedBytesAreRefusedOrReadRight) {
  // Every prefix of a fixture is refused with a message, or read right: the one input, "input",
  // with its dimensions. Then the whole with each byte in turn damaged: the reader stays inside
  // the bytes whatever they say (a crash here; AddressSanitizer in the asan build).
  testing::OnnxFixture fixture;
  fixture.outputs = {{8, 80, true, {}, {}}, {8, 44, false, {}, {}}};
  const std::string bytes = testing::BuildOnnxFixture(&fixture);
  ASSERT_TRUE(ReadOnnxInput(bytes).ok());
  int accepted_prefixes = 0;
  for (std::size_t n = 0; n < bytes.size(); ++n) {
    auto input = ReadOnnxInput(std::string_view(bytes).substr(0, n));
    if (!input.ok()) {
      EXPECT_THAT(input.status().message(),
                  ::testing::AnyOf(StartsWith("not an ONNX model: "), StartsWith("the model has ")))
          << n;
      continue;
    }
    ++accepted_prefixes;
    EXPECT_EQ(input->name, "input") << n;
    EXPECT_EQ(input->dims, (std::vector<std::int64_t>{1, 3, 64, 64})) << n;
  }
  // A prefix that cuts a field is malformed. The graph is followed by the opset import alone, so
  // exactly one prefix, the one that ends with the graph, is a whole ModelProto.
  EXPECT_EQ(accepted_prefixes, 1);
  for (std::size_t i = 0; i < bytes.size(); ++i) {
    std::string damaged = bytes;
    damaged[i] = static_cast<char>(damaged[i] ^ 0x5a);
    (void)ReadOnnxInput(damaged);
  }
}

}  // namespace cnn_test
}  // namespace campos::engine::detect
