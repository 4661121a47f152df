// Ground-position metrics on hand-built cases with known answers.
#include "engine/eval/ground_metrics.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace campos::engine::eval {
namespace {

std::vector<GroundPoint> Walk(long id, double y, long frames, double dx = 0) {
  std::vector<GroundPoint> out;
  for (long f = 1; f <= frames; ++f) out.push_back({f, id, {0.5 * f + dx, y}});
  return out;
}

TEST(GroundMetrics, PerfectPredictionsScoreOne) {
  auto gt = Walk(1, 0, 10);
  auto more = Walk(2, 5, 10);
  gt.insert(gt.end(), more.begin(), more.end());
  GroundMetrics m = EvaluateGround(gt, gt, 0.5);
  EXPECT_DOUBLE_EQ(m.moda, 1);
  EXPECT_DOUBLE_EQ(m.modp, 1);
  EXPECT_DOUBLE_EQ(m.idf1, 1);
  EXPECT_DOUBLE_EQ(m.median_error_m, 0);
  EXPECT_EQ(m.num_switches, 0);
}

TEST(GroundMetrics, ErrorsWithinTheRadiusCountAndBeyondDoNot) {
  auto gt = Walk(1, 0, 10);
  auto near = Walk(7, 0.2, 10);  // 0.2 m off: matched, MODP 1 - 0.2 / 0.5
  GroundMetrics m = EvaluateGround(gt, near, 0.5);
  EXPECT_DOUBLE_EQ(m.moda, 1);
  EXPECT_NEAR(m.modp, 0.6, 1e-12);
  EXPECT_NEAR(m.median_error_m, 0.2, 1e-12);
  EXPECT_NEAR(m.rmse_m, 0.2, 1e-12);
  auto far = Walk(7, 0.6, 10);  // beyond: 10 misses and 10 false positives
  GroundMetrics f = EvaluateGround(gt, far, 0.5);
  EXPECT_DOUBLE_EQ(f.moda, -1);
  EXPECT_EQ(f.num_misses, 10);
  EXPECT_EQ(f.num_false_positives, 10);
  EXPECT_DOUBLE_EQ(f.idf1, 0);
}

TEST(GroundMetrics, OneSwitchHalvesTheIdentityScore) {
  auto gt = Walk(1, 0, 10);
  std::vector<GroundPoint> pred;
  for (const auto& g : gt) pred.push_back({g.frame, g.frame <= 5 ? 10 : 11, g.xy_m});
  GroundMetrics m = EvaluateGround(gt, pred, 0.5);
  EXPECT_DOUBLE_EQ(m.moda, 1);
  EXPECT_EQ(m.num_switches, 1);
  EXPECT_NEAR(m.idf1, 0.5, 1e-12);  // 2 * 5 / (10 + 10)
}

TEST(GroundMetrics, ParsesCsvAndNamesBadLines) {
  auto ok = ParseGroundCsv("frame,id,x,y\n1,3,0.5,-2\n\n# c\n2,3,0.75,-2.5,extra\n");
  ASSERT_TRUE(ok.ok()) << ok.status().ToString();
  ASSERT_EQ(ok->size(), 2u);
  EXPECT_EQ((*ok)[1].id, 3);
  EXPECT_DOUBLE_EQ((*ok)[1].xy_m.y(), -2.5);
  auto bad = ParseGroundCsv("1,3,0.5,-2\n2,3,x,1\n");
  ASSERT_FALSE(bad.ok());
  EXPECT_THAT(bad.status().message(), ::testing::HasSubstr("line 2"));
}

}  // namespace
}  // namespace campos::engine::eval
