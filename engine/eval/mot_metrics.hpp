// Multi-object tracking metrics, defined as py-motmetrics and TrackEval define them, so that our
// figures can be compared with published ones:
// - CLEAR MOT (Bernardin and Stiefelhagen 2008) as py-motmetrics computes it: per frame, a ground
//   truth keeps the hypothesis it was matched to last if they still overlap enough; the rest are
//   matched optimally (Hungarian) on 1 - IoU among pairs with IoU >= the threshold. A match to
//   another hypothesis than the object's last is an ID switch. MOTA = 1 - (FN + FP + IDSW) / GT;
//   MOTP = the mean 1 - IoU of the matches (py-motmetrics' convention, lower is better).
//   Fragmentations: per object, the changes from tracked to missed between its first and last
//   tracked frames. Mostly tracked: tracked in >= 80% of its frames; mostly lost: < 20%.
// - Identity metrics (Ristani et al. 2016): one global one-to-one matching of ground-truth and
//   hypothesis trajectories maximising the frames where they overlap (IoU >= threshold).
// - HOTA (Luiten et al. 2021) as TrackEval computes it, averaged over alpha = 0.05 .. 0.95.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include <opencv2/core/types.hpp>

#include "engine/status.hpp"

namespace campos::engine::eval {

struct MotBox {
  long frame = 0;
  long id = 0;
  cv::Rect2f box;  // left, top, width, height
};

struct MotMetrics {
  double mota = 0, motp = 0;
  double idf1 = 0, idp = 0, idr = 0;
  double recall = 0, precision = 0;
  long num_objects = 0;  // ground-truth boxes
  long num_unique_objects = 0;
  long num_matches = 0;
  long num_false_positives = 0, num_misses = 0, num_switches = 0, num_fragmentations = 0;
  long mostly_tracked = 0, partially_tracked = 0, mostly_lost = 0;
  double hota = 0, deta = 0, assa = 0, loca = 0;
};

// `iou` is the matching threshold of CLEAR MOT and the identity metrics (0.5 in MOTChallenge);
// HOTA uses its own range of thresholds.
MotMetrics EvaluateMot(const std::vector<MotBox>& truth, const std::vector<MotBox>& tracks,
                       double iou = 0.5);

// MOTChallenge text, "frame,id,left,top,width,height,..." one box a line; blank lines are skipped.
// kInvalidArgument naming the line that is not of that form.
Result<std::vector<MotBox>> ParseMot(std::string_view text);

}  // namespace campos::engine::eval
