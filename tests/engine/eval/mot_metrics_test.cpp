// The MOT evaluator reproduces py-motmetrics and TrackEval on real files, and known answers on
// hand-built cases.
#include "engine/eval/mot_metrics.hpp"
#include "tests/support/test_paths.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "tests/support/read_file.hpp"

namespace campos::engine::eval {
namespace {

using ::campos::testing::ReadFile;

std::vector<MotBox> ParseOrDie(const std::string& text) {
  auto boxes = ParseMot(text);
  EXPECT_TRUE(boxes.ok()) << boxes.status().message();
  return boxes.ok() ? *boxes : std::vector<MotBox>{};
}

TEST(MotMetrics, TudCampusMatchesPyMotmetricsAndTrackEval) {
  const std::string dir = campos::testing::TestDataDir() + "/metrics/";
  auto gt = ParseOrDie(ReadFile(dir + "gt.txt"));
  auto pred = ParseOrDie(ReadFile(dir + "test.txt"));
  ASSERT_EQ(gt.size(), 359u);
  ASSERT_EQ(pred.size(), 222u);
  MotMetrics m = EvaluateMot(gt, pred, 0.5);
  // py-motmetrics' published values (tests/test_metrics.py::test_motchallenge_files).
  EXPECT_NEAR(m.idf1, 0.557659, 1e-3);
  EXPECT_NEAR(m.idp, 0.72973, 1e-3);
  EXPECT_NEAR(m.idr, 0.451253, 1e-3);
  EXPECT_NEAR(m.recall, 0.582173, 1e-3);
  EXPECT_NEAR(m.precision, 0.941441, 1e-3);
  EXPECT_EQ(m.num_unique_objects, 8);
  EXPECT_EQ(m.mostly_tracked, 1);
  EXPECT_EQ(m.partially_tracked, 6);
  EXPECT_EQ(m.mostly_lost, 1);
  EXPECT_EQ(m.num_false_positives, 13);
  EXPECT_EQ(m.num_misses, 150);
  EXPECT_EQ(m.num_switches, 7);
  EXPECT_EQ(m.num_fragmentations, 7);
  EXPECT_NEAR(m.mota, 0.526462, 1e-3);
  EXPECT_NEAR(m.motp, 0.277201, 1e-3);
  // TrackEval on the same files.
  EXPECT_NEAR(m.hota, 0.3913974378451139, 1e-3);
  EXPECT_NEAR(m.deta, 0.418047030142763, 1e-3);
  EXPECT_NEAR(m.assa, 0.36912068120832836, 1e-3);
  EXPECT_NEAR(m.loca, 0.770052227022172, 1e-3);
}

// Two objects walking right for 10 frames.
std::vector<MotBox> Walkers() {
  std::vector<MotBox> boxes;
  for (long f = 1; f <= 10; ++f) {
    boxes.push_back({f, 1, cv::Rect2f(10.0f * f, 0, 20, 40)});
    boxes.push_back({f, 2, cv::Rect2f(10.0f * f, 100, 20, 40)});
  }
  return boxes;
}

TEST(MotMetrics, PerfectTracking) {
  auto gt = Walkers();
  auto pred = gt;
  for (auto& b : pred) b.id += 100;  // the ids need not be equal, only consistent
  MotMetrics m = EvaluateMot(gt, pred);
  EXPECT_DOUBLE_EQ(m.mota, 1.0);
  EXPECT_DOUBLE_EQ(m.motp, 0.0);
  EXPECT_DOUBLE_EQ(m.idf1, 1.0);
  EXPECT_NEAR(m.hota, 1.0, 1e-9);
  EXPECT_NEAR(m.deta, 1.0, 1e-9);
  EXPECT_NEAR(m.assa, 1.0, 1e-9);
  EXPECT_NEAR(m.loca, 1.0, 1e-9);
  EXPECT_EQ(m.mostly_tracked, 2);
  EXPECT_EQ(m.num_switches, 0);
  EXPECT_EQ(m.num_fragmentations, 0);
}

TEST(MotMetrics, AllMissed) {
  MotMetrics m = EvaluateMot(Walkers(), {});
  EXPECT_DOUBLE_EQ(m.mota, 0.0);
  EXPECT_EQ(m.num_misses, 20);
  EXPECT_EQ(m.mostly_lost, 2);
  EXPECT_DOUBLE_EQ(m.recall, 0.0);
  EXPECT_DOUBLE_EQ(m.idf1, 0.0);
  EXPECT_DOUBLE_EQ(m.hota, 0.0);
}

TEST(MotMetrics, OneSwitch) {
  auto gt = Walkers();
  auto pred = gt;
  // Object 1's track changes id from frame 6 on.
  for (auto& b : pred) {
    if (b.id == 1 && b.frame >= 6) b.id = 7;
  }
  MotMetrics m = EvaluateMot(gt, pred);
  EXPECT_EQ(m.num_switches, 1);
  EXPECT_EQ(m.num_false_positives, 0);
  EXPECT_EQ(m.num_misses, 0);
  EXPECT_DOUBLE_EQ(m.mota, 1.0 - 1.0 / 20);
  // Identity: object 1 keeps 5 of its 10 frames under one id.
  EXPECT_DOUBLE_EQ(m.idf1, 15.0 / 20);
  EXPECT_LT(m.assa, 1.0);
  EXPECT_NEAR(m.deta, 1.0, 1e-9);
}

TEST(MotMetrics, OneFragmentation) {
  auto gt = Walkers();
  std::vector<MotBox> pred;
  for (const auto& b : gt) {
    if (b.id == 1 && (b.frame == 4 || b.frame == 5)) continue;  // lost for two frames, then back
    pred.push_back(b);
  }
  MotMetrics m = EvaluateMot(gt, pred);
  EXPECT_EQ(m.num_fragmentations, 1);
  EXPECT_EQ(m.num_misses, 2);
  EXPECT_EQ(m.num_switches, 0);
  EXPECT_EQ(m.mostly_tracked, 2);  // 8 of 10 frames
}

TEST(MotMetrics, ExtraFalseTrack) {
  auto gt = Walkers();
  auto pred = gt;
  for (long f = 1; f <= 10; ++f) pred.push_back({f, 9, cv::Rect2f(500, 500, 20, 40)});
  MotMetrics m = EvaluateMot(gt, pred);
  EXPECT_EQ(m.num_false_positives, 10);
  EXPECT_DOUBLE_EQ(m.mota, 1.0 - 10.0 / 20);
  EXPECT_DOUBLE_EQ(m.precision, 20.0 / 30);
  EXPECT_DOUBLE_EQ(m.idp, 20.0 / 30);
  EXPECT_DOUBLE_EQ(m.idr, 1.0);
}

TEST(MotMetrics, PoorOverlapIsNotAMatch) {
  std::vector<MotBox> gt = {{1, 1, cv::Rect2f(0, 0, 10, 10)}};
  std::vector<MotBox> pred = {{1, 5, cv::Rect2f(6, 0, 10, 10)}};  // IoU 4/16 = 0.25
  MotMetrics m = EvaluateMot(gt, pred, 0.5);
  EXPECT_EQ(m.num_misses, 1);
  EXPECT_EQ(m.num_false_positives, 1);
  MotMetrics loose = EvaluateMot(gt, pred, 0.2);
  EXPECT_EQ(loose.num_matches, 1);
}

TEST(ParseMot, ReadsRowsAndNamesBadLines) {
  auto ok = ParseMot("1,2,3.5,4,5,6,1,-1,-1,-1\n\n2,3,0,0,1,1\r\n");
  ASSERT_TRUE(ok.ok());
  ASSERT_EQ(ok->size(), 2u);
  EXPECT_EQ((*ok)[0].frame, 1);
  EXPECT_EQ((*ok)[0].id, 2);
  EXPECT_FLOAT_EQ((*ok)[0].box.x, 3.5f);
  EXPECT_EQ((*ok)[1].frame, 2);
  auto bad = ParseMot("1,2,3,4,5,6\n1,2,three,4,5,6\n");
  ASSERT_FALSE(bad.ok());
  EXPECT_THAT(bad.status().message(), ::testing::HasSubstr("line 2"));
  EXPECT_FALSE(ParseMot("1,2,3,4,-5,6\n").ok());
  EXPECT_FALSE(ParseMot("1.5,2,3,4,5,6\n").ok());
  EXPECT_FALSE(ParseMot("1,2,3\n").ok());
}

}  // namespace
}  // namespace campos::engine::eval
