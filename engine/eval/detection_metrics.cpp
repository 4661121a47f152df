#include "engine/eval/detection_metrics.hpp"

#include "engine/assignment.hpp"

namespace campos::engine::eval {

double DetectionCounts::Precision() const {
  long d = true_positives + false_positives;
  return d ? static_cast<double>(true_positives) / d : 0.0;
}

double DetectionCounts::Recall() const {
  long t = true_positives + false_negatives;
  return t ? static_cast<double>(true_positives) / t : 0.0;
}

double DetectionCounts::F1() const {
  double p = Precision();
  double r = Recall();
  return p + r > 0 ? 2 * p * r / (p + r) : 0.0;
}

DetectionCounts& DetectionCounts::operator+=(const DetectionCounts& o) {
  true_positives += o.true_positives;
  false_positives += o.false_positives;
  false_negatives += o.false_negatives;
  return *this;
}

double IoU(const cv::Rect2f& a, const cv::Rect2f& b) {
  double inter = (a & b).area();
  double uni = static_cast<double>(a.area()) + b.area() - inter;
  return uni > 0 ? inter / uni : 0.0;
}

DetectionCounts MatchFrame(const std::vector<cv::Rect2f>& truth,
                           const std::vector<cv::Rect2f>& detected, double min_iou) {
  const int rows = static_cast<int>(truth.size());
  const int cols = static_cast<int>(detected.size());
  // Cost 1 - IoU for a pair that may match, and a cost above any sum of real ones otherwise, so
  // that the solver never trades a valid pair for an invalid one.
  const double forbidden = 2.0 * (rows + cols + 1);
  std::vector<double> cost(static_cast<std::size_t>(rows) * cols);
  for (int i = 0; i < rows; ++i) {
    for (int j = 0; j < cols; ++j) {
      double iou = IoU(truth[i], detected[j]);
      cost[static_cast<std::size_t>(i) * cols + j] = iou >= min_iou ? 1.0 - iou : forbidden;
    }
  }
  std::vector<int> match = SolveAssignment(cost, rows, cols);
  DetectionCounts c;
  for (int i = 0; i < rows; ++i) {
    if (match[i] >= 0 && cost[static_cast<std::size_t>(i) * cols + match[i]] < forbidden) {
      ++c.true_positives;
    }
  }
  c.false_negatives = rows - c.true_positives;
  c.false_positives = cols - c.true_positives;
  return c;
}

DetectionCounts MatchSequence(const std::map<long, std::vector<cv::Rect2f>>& truth,
                              const std::map<long, std::vector<cv::Rect2f>>& detected,
                              double min_iou) {
  static const std::vector<cv::Rect2f> kNone;
  DetectionCounts total;
  for (const auto& [frame, boxes] : truth) {
    auto it = detected.find(frame);
    total += MatchFrame(boxes, it == detected.end() ? kNone : it->second, min_iou);
  }
  return total;
}

}  // namespace campos::engine::eval
