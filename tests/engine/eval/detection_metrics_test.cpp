#include "engine/eval/detection_metrics.hpp"

#include <gtest/gtest.h>

#include "engine/assignment.hpp"

namespace campos::engine {
namespace {

TEST(Assignment, FindsTheOptimumNotTheGreedyChoice) {
  // Greedy takes (0,0)=1 then (1,1)=10: 11. The optimum is (0,1)+(1,0) = 2 + 3 = 5.
  std::vector<double> cost = {1, 2, 3, 10};
  EXPECT_EQ(SolveAssignment(cost, 2, 2), (std::vector<int>{1, 0}));
}

TEST(Assignment, RectangularBothWays) {
  std::vector<double> wide = {5, 1, 9};  // one row, three columns
  EXPECT_EQ(SolveAssignment(wide, 1, 3), (std::vector<int>{1}));
  std::vector<double> tall = {5, 1, 9};  // three rows, one column
  EXPECT_EQ(SolveAssignment(tall, 3, 1), (std::vector<int>{-1, 0, -1}));
  EXPECT_TRUE(SolveAssignment({}, 0, 4).empty());
  EXPECT_EQ(SolveAssignment({}, 2, 0), (std::vector<int>{-1, -1}));
}

TEST(DetectionMetrics, CountsMatchesAtTheThreshold) {
  using eval::MatchFrame;
  std::vector<cv::Rect2f> truth = {{0, 0, 10, 10}, {100, 100, 10, 20}};
  std::vector<cv::Rect2f> found = {{1, 0, 10, 10}, {100, 105, 10, 20}, {300, 300, 5, 5}};
  // IoUs: 0.818 and 0.6; the third box matches nothing.
  auto c = MatchFrame(truth, found, 0.5);
  EXPECT_EQ(c.true_positives, 2);
  EXPECT_EQ(c.false_positives, 1);
  EXPECT_EQ(c.false_negatives, 0);
  auto strict = MatchFrame(truth, found, 0.7);
  EXPECT_EQ(strict.true_positives, 1);
  EXPECT_EQ(strict.false_negatives, 1);
  EXPECT_NEAR(strict.Precision(), 1.0 / 3, 1e-12);
  EXPECT_NEAR(strict.Recall(), 0.5, 1e-12);
  EXPECT_NEAR(strict.F1(), 0.4, 1e-12);
}

TEST(DetectionMetrics, OneDetectionCannotMatchTwoTruths) {
  std::vector<cv::Rect2f> truth = {{0, 0, 10, 10}, {1, 0, 10, 10}};
  std::vector<cv::Rect2f> found = {{0, 0, 10, 10}};
  auto c = eval::MatchFrame(truth, found, 0.5);
  EXPECT_EQ(c.true_positives, 1);
  EXPECT_EQ(c.false_negatives, 1);
}

TEST(DetectionMetrics, UnannotatedFramesAreNotScored) {
  std::map<long, std::vector<cv::Rect2f>> truth = {{1, {{0, 0, 4, 4}}}, {2, {}}};
  std::map<long, std::vector<cv::Rect2f>> found = {{2, {{0, 0, 4, 4}}}, {3, {{9, 9, 4, 4}}}};
  auto c = eval::MatchSequence(truth, found, 0.5);
  EXPECT_EQ(c.true_positives, 0);
  EXPECT_EQ(c.false_negatives, 1);  // frame 1
  EXPECT_EQ(c.false_positives, 1);  // frame 2; frame 3 has no truth entry
}

}  // namespace
}  // namespace campos::engine
