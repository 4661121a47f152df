// Detection accuracy against ground-truth boxes: per frame, an optimal one-to-one matching that
// maximises the summed IoU among pairs with IoU >= the threshold; then precision, recall, F1.
#pragma once

#include <map>
#include <vector>

#include <opencv2/core/types.hpp>

namespace campos::engine::eval {

struct DetectionCounts {
  long true_positives = 0;
  long false_positives = 0;
  long false_negatives = 0;

  double Precision() const;
  double Recall() const;
  double F1() const;
  DetectionCounts& operator+=(const DetectionCounts& other);
};

double IoU(const cv::Rect2f& a, const cv::Rect2f& b);

// One frame.
DetectionCounts MatchFrame(const std::vector<cv::Rect2f>& truth,
                           const std::vector<cv::Rect2f>& detected, double min_iou);

// Boxes by frame number; frames in `truth` only are scored (a frame with no truth entry is not
// annotated, not empty). Pass every annotated frame in `truth`, even an empty one.
DetectionCounts MatchSequence(const std::map<long, std::vector<cv::Rect2f>>& truth,
                              const std::map<long, std::vector<cv::Rect2f>>& detected,
                              double min_iou);

}  // namespace campos::engine::eval
