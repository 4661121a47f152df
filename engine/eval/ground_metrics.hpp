// Metrics of positions on the ground, as the WILDTRACK / MVDet evaluation defines them: per
// frame, predictions are matched one-to-one to ground-truth positions within `radius` metres
// (optimally, Hungarian on distance; a truth keeps the prediction it had last while it stays in
// range, as CLEAR MOT does, so that identity switches are counted);
//   MODA = 1 - (FN + FP) / GT,   MODP = mean over matches of 1 - d / radius,
// precision, recall, and the error distances of the matches (median, p90, RMS). The identity
// score IDF1 (Ristani et al.) takes one global one-to-one matching of truth and prediction ids
// maximising the frames where they are within the radius: IDF1 = 2 IDTP / (GT + predictions).
#pragma once

#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "engine/status.hpp"

namespace campos::engine::eval {

struct GroundPoint {
  long frame = 0;
  long id = 0;
  Eigen::Vector2d xy_m = Eigen::Vector2d::Zero();
};

struct GroundMetrics {
  double moda = 0, modp = 0, precision = 0, recall = 0;
  double median_error_m = 0, p90_error_m = 0, rmse_m = 0;
  double idf1 = 0;
  long num_truth = 0, num_predicted = 0, num_matches = 0;
  long num_false_positives = 0, num_misses = 0, num_switches = 0;
};

GroundMetrics EvaluateGround(const std::vector<GroundPoint>& truth,
                             const std::vector<GroundPoint>& predicted, double radius_m = 0.5);

// Rows "frame,id,x,y[,...]" (metres); blank lines, '#' comments and a header row are skipped.
// kInvalidArgument naming the line that is not of that form.
Result<std::vector<GroundPoint>> ParseGroundCsv(std::string_view text);

}  // namespace campos::engine::eval
