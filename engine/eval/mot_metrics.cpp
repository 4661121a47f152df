#include "engine/eval/mot_metrics.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <map>
#include <set>
#include <unordered_map>

#include "engine/assignment.hpp"
#include "engine/eval/detection_metrics.hpp"

namespace campos::engine::eval {
namespace {

// Boxes of one frame, with dense indices of their trajectories.
struct Frame {
  std::vector<int> gt;  // indices into the ground-truth id table
  std::vector<cv::Rect2f> gt_boxes;
  std::vector<int> tr;
  std::vector<cv::Rect2f> tr_boxes;
};

std::vector<double> IouMatrix(const std::vector<cv::Rect2f>& a, const std::vector<cv::Rect2f>& b) {
  std::vector<double> m(a.size() * b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    for (std::size_t j = 0; j < b.size(); ++j) m[i * b.size() + j] = IoU(a[i], b[j]);
  }
  return m;
}

// Solves with `valid` pairs only: invalid ones cost more than any sum of valid ones, and pairs
// the solver still gives an invalid cost are dropped.
std::vector<std::pair<int, int>> MatchValid(const std::vector<double>& cost,
                                            const std::vector<char>& valid, int rows, int cols) {
  const double forbidden = 2.0 * (rows + cols + 1);
  std::vector<double> c(cost.size());
  for (std::size_t k = 0; k < c.size(); ++k) c[k] = valid[k] ? cost[k] : forbidden;
  std::vector<int> match = SolveAssignment(c, rows, cols);
  std::vector<std::pair<int, int>> pairs;
  for (int i = 0; i < rows; ++i) {
    if (match[i] >= 0 && valid[static_cast<std::size_t>(i) * cols + match[i]]) {
      pairs.emplace_back(i, match[i]);
    }
  }
  return pairs;
}

// The two sequences with dense trajectory indices, frame by frame in frame order; within a
// frame, boxes by id (py-motmetrics' order, which decides ties in CLEAR MOT's first step).
struct Sequence {
  int num_gt = 0;
  int num_tr = 0;
  std::map<long, Frame> frames;
  std::vector<long> gt_count;  // frames in which each object appears
  std::vector<long> tr_count;  // frames in which each hypothesis appears
};

void SortById(std::vector<int>* ids, std::vector<cv::Rect2f>* boxes) {
  std::vector<std::size_t> order(ids->size());
  for (std::size_t k = 0; k < order.size(); ++k) order[k] = k;
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return (*ids)[a] < (*ids)[b]; });
  std::vector<int> sorted_ids;
  std::vector<cv::Rect2f> sorted_boxes;
  for (std::size_t k : order) {
    sorted_ids.push_back((*ids)[k]);
    sorted_boxes.push_back((*boxes)[k]);
  }
  *ids = std::move(sorted_ids);
  *boxes = std::move(sorted_boxes);
}

// Dense indices in id order, so that the result does not depend on the ids' values.
std::map<long, int> DenseIndex(const std::vector<MotBox>& boxes) {
  std::map<long, int> index;
  for (const MotBox& b : boxes) index.emplace(b.id, 0);
  int n = 0;
  for (auto& [id, i] : index) i = n++;
  return index;
}

Sequence Index(const std::vector<MotBox>& truth, const std::vector<MotBox>& tracks) {
  std::map<long, int> gt_index = DenseIndex(truth);
  std::map<long, int> tr_index = DenseIndex(tracks);
  Sequence seq;
  seq.num_gt = static_cast<int>(gt_index.size());
  seq.num_tr = static_cast<int>(tr_index.size());
  seq.gt_count.assign(seq.num_gt, 0);
  seq.tr_count.assign(seq.num_tr, 0);
  for (const MotBox& b : truth) {
    const int g = gt_index[b.id];
    seq.frames[b.frame].gt.push_back(g);
    seq.frames[b.frame].gt_boxes.push_back(b.box);
    ++seq.gt_count[g];
  }
  for (const MotBox& b : tracks) {
    const int t = tr_index[b.id];
    seq.frames[b.frame].tr.push_back(t);
    seq.frames[b.frame].tr_boxes.push_back(b.box);
    ++seq.tr_count[t];
  }
  for (auto& [frame_id, f] : seq.frames) {
    SortById(&f.gt, &f.gt_boxes);
    SortById(&f.tr, &f.tr_boxes);
  }
  return seq;
}

// CLEAR MOT's state across frames.
struct ClearState {
  std::vector<int> last_match;             // hypothesis an object was last matched to
  std::vector<std::vector<char>> tracked;  // per object, per frame present: matched?
  double distance_sum = 0;
};

// One frame of CLEAR MOT, py-motmetrics' way: keep last frame's correspondences where they
// still hold, match the rest optimally, then count matches, misses, switches and false
// positives.
void MatchClearFrame(const Frame& f, double iou, ClearState* state, MotMetrics* m) {
  const int rows = static_cast<int>(f.gt.size());
  const int cols = static_cast<int>(f.tr.size());
  std::vector<double> ious = IouMatrix(f.gt_boxes, f.tr_boxes);
  std::vector<int>& last_match = state->last_match;
  std::vector<int> gt_match(rows, -1);
  std::vector<char> tr_used(cols, 0);
  // 1. Continue last frame's correspondences where they still hold.
  for (int i = 0; i < rows; ++i) {
    int prev = last_match[f.gt[i]];
    if (prev < 0) continue;
    for (int j = 0; j < cols; ++j) {
      if (f.tr[j] == prev && !tr_used[j] && ious[static_cast<std::size_t>(i) * cols + j] >= iou) {
        gt_match[i] = j;
        tr_used[j] = 1;
        break;
      }
    }
  }
  // 2. Match the rest optimally.
  std::vector<int> free_rows;
  std::vector<int> free_cols;
  for (int i = 0; i < rows; ++i) {
    if (gt_match[i] < 0) free_rows.push_back(i);
  }
  for (int j = 0; j < cols; ++j) {
    if (!tr_used[j]) free_cols.push_back(j);
  }
  const int fr = static_cast<int>(free_rows.size());
  const int fc = static_cast<int>(free_cols.size());
  std::vector<double> cost(static_cast<std::size_t>(fr) * fc);
  std::vector<char> valid(cost.size());
  for (int a = 0; a < fr; ++a) {
    for (int b = 0; b < fc; ++b) {
      double v = ious[static_cast<std::size_t>(free_rows[a]) * cols + free_cols[b]];
      cost[static_cast<std::size_t>(a) * fc + b] = 1.0 - v;
      valid[static_cast<std::size_t>(a) * fc + b] = v >= iou;
    }
  }
  for (auto [a, b] : MatchValid(cost, valid, fr, fc)) {
    int i = free_rows[a];
    int j = free_cols[b];
    int g = f.gt[i];
    if (last_match[g] >= 0 && last_match[g] != f.tr[j]) ++m->num_switches;
    gt_match[i] = j;
    tr_used[j] = 1;
  }
  for (int i = 0; i < rows; ++i) {
    int g = f.gt[i];
    if (gt_match[i] >= 0) {
      ++m->num_matches;
      state->distance_sum += 1.0 - ious[static_cast<std::size_t>(i) * cols + gt_match[i]];
      last_match[g] = f.tr[gt_match[i]];
      state->tracked[g].push_back(1);
    } else {
      ++m->num_misses;
      state->tracked[g].push_back(0);
    }
  }
  for (int j = 0; j < cols; ++j) m->num_false_positives += tr_used[j] ? 0 : 1;
}

// CLEAR MOT over the sequence: the counts, MOTA, MOTP, recall, precision, and per object
// mostly tracked / partially tracked / mostly lost and fragmentations.
void AddClearMot(const Sequence& seq, double iou, MotMetrics* m) {
  ClearState state;
  state.last_match.assign(seq.num_gt, -1);
  state.tracked.resize(seq.num_gt);
  for (const auto& [frame_id, f] : seq.frames) MatchClearFrame(f, iou, &state, m);

  for (const auto& tracked : state.tracked) {
    long hits = std::count(tracked.begin(), tracked.end(), 1);
    double ratio =
        tracked.empty() ? 0 : static_cast<double>(hits) / static_cast<double>(tracked.size());
    if (ratio >= 0.8) {
      ++m->mostly_tracked;
    } else if (ratio < 0.2) {
      ++m->mostly_lost;
    } else {
      ++m->partially_tracked;
    }
    auto first = std::find(tracked.begin(), tracked.end(), 1);
    if (first == tracked.end()) continue;
    auto last = std::find(tracked.rbegin(), tracked.rend(), 1).base();  // one past the last hit
    for (auto it = first + 1; it < last; ++it) {
      if (*it == 0 && *(it - 1) == 1) ++m->num_fragmentations;
    }
  }
  const double objects = static_cast<double>(m->num_objects);
  m->mota =
      objects > 0 ? 1.0 - (m->num_misses + m->num_false_positives + m->num_switches) / objects : 0;
  m->motp = m->num_matches > 0 ? state.distance_sum / static_cast<double>(m->num_matches) : 0;
  m->recall = objects > 0 ? m->num_matches / objects : 0;
  long detections = m->num_matches + m->num_false_positives;
  m->precision =
      detections > 0 ? static_cast<double>(m->num_matches) / static_cast<double>(detections) : 0;
}

// Identity metrics: the trajectory matching that maximises the frames in which a pair overlaps
// (IoU >= iou).
void AddIdentityMetrics(const Sequence& seq, double iou, double truth_boxes, double track_boxes,
                        MotMetrics* m) {
  const int num_tr = seq.num_tr;
  std::vector<double> overlap(static_cast<std::size_t>(seq.num_gt) * num_tr, 0);
  for (const auto& [frame_id, f] : seq.frames) {
    const int rows = static_cast<int>(f.gt.size());
    const int cols = static_cast<int>(f.tr.size());
    std::vector<double> ious = IouMatrix(f.gt_boxes, f.tr_boxes);
    for (int i = 0; i < rows; ++i) {
      for (int j = 0; j < cols; ++j) {
        if (ious[static_cast<std::size_t>(i) * cols + j] >= iou) {
          overlap[static_cast<std::size_t>(f.gt[i]) * num_tr + f.tr[j]] += 1;
        }
      }
    }
  }
  std::vector<double> cost(overlap.size());
  for (std::size_t k = 0; k < overlap.size(); ++k) cost[k] = -overlap[k];
  std::vector<int> match = SolveAssignment(cost, seq.num_gt, num_tr);
  double idtp = 0;
  for (int g = 0; g < seq.num_gt; ++g) {
    if (match[g] >= 0) idtp += overlap[static_cast<std::size_t>(g) * num_tr + match[g]];
  }
  double idfn = truth_boxes - idtp;
  double idfp = track_boxes - idtp;
  m->idp = idtp + idfp > 0 ? idtp / (idtp + idfp) : 0;
  m->idr = idtp + idfn > 0 ? idtp / (idtp + idfn) : 0;
  m->idf1 = 2 * idtp + idfp + idfn > 0 ? 2 * idtp / (2 * idtp + idfp + idfn) : 0;
}

// HOTA's global alignment score of each (object, hypothesis) pair: the sum over frames of the
// pair's similarity over its row and column sums, over the pair's union of frames.
std::vector<double> HotaAlignment(const Sequence& seq) {
  const int num_tr = seq.num_tr;
  const std::size_t cells = static_cast<std::size_t>(seq.num_gt) * num_tr;
  std::vector<double> potential(cells, 0);
  for (const auto& [frame_id, f] : seq.frames) {
    const int rows = static_cast<int>(f.gt.size());
    const int cols = static_cast<int>(f.tr.size());
    if (rows == 0 || cols == 0) continue;
    std::vector<double> sim = IouMatrix(f.gt_boxes, f.tr_boxes);
    std::vector<double> row_sum(rows, 0);
    std::vector<double> col_sum(cols, 0);
    for (int i = 0; i < rows; ++i) {
      for (int j = 0; j < cols; ++j) {
        row_sum[i] += sim[static_cast<std::size_t>(i) * cols + j];
        col_sum[j] += sim[static_cast<std::size_t>(i) * cols + j];
      }
    }
    for (int i = 0; i < rows; ++i) {
      for (int j = 0; j < cols; ++j) {
        double s = sim[static_cast<std::size_t>(i) * cols + j];
        double denom = row_sum[i] + col_sum[j] - s;
        if (denom > 1e-12)
          potential[static_cast<std::size_t>(f.gt[i]) * num_tr + f.tr[j]] += s / denom;
      }
    }
  }
  std::vector<double> alignment(cells, 0);
  for (int g = 0; g < seq.num_gt; ++g) {
    for (int t = 0; t < num_tr; ++t) {
      std::size_t k = static_cast<std::size_t>(g) * num_tr + t;
      alignment[k] = potential[k] / (seq.gt_count[g] + seq.tr_count[t] - potential[k]);
    }
  }
  return alignment;
}

// HOTA, TrackEval's way: the global alignment score weights each frame's matching, then
// detection and association accuracy at each alpha.
void AddHota(const Sequence& seq, MotMetrics* m) {
  const int num_tr = seq.num_tr;
  const std::size_t cells = static_cast<std::size_t>(seq.num_gt) * num_tr;
  const std::vector<double> alignment = HotaAlignment(seq);
  constexpr int kAlphas = 19;
  std::vector<double> tp(kAlphas, 0), fn(kAlphas, 0), fp(kAlphas, 0), loc(kAlphas, 0);
  std::vector<std::vector<double>> matches(kAlphas, std::vector<double>(cells, 0));
  for (const auto& [frame_id, f] : seq.frames) {
    const int rows = static_cast<int>(f.gt.size());
    const int cols = static_cast<int>(f.tr.size());
    if (rows == 0 || cols == 0) {
      for (int a = 0; a < kAlphas; ++a) {
        fn[a] += rows;
        fp[a] += cols;
      }
      continue;
    }
    std::vector<double> sim = IouMatrix(f.gt_boxes, f.tr_boxes);
    std::vector<double> cost(sim.size());
    for (int i = 0; i < rows; ++i) {
      for (int j = 0; j < cols; ++j) {
        std::size_t k = static_cast<std::size_t>(i) * cols + j;
        cost[k] = -alignment[static_cast<std::size_t>(f.gt[i]) * num_tr + f.tr[j]] * sim[k];
      }
    }
    std::vector<int> match = SolveAssignment(cost, rows, cols);
    for (int a = 0; a < kAlphas; ++a) {
      const double alpha = 0.05 * (a + 1);
      int count = 0;
      for (int i = 0; i < rows; ++i) {
        if (match[i] < 0) continue;
        double s = sim[static_cast<std::size_t>(i) * cols + match[i]];
        if (s < alpha - 1e-10) continue;
        ++count;
        loc[a] += s;
        matches[a][static_cast<std::size_t>(f.gt[i]) * num_tr + f.tr[match[i]]] += 1;
      }
      tp[a] += count;
      fn[a] += rows - count;
      fp[a] += cols - count;
    }
  }
  for (int a = 0; a < kAlphas; ++a) {
    double ass = 0;
    for (int g = 0; g < seq.num_gt; ++g) {
      for (int t = 0; t < num_tr; ++t) {
        std::size_t k = static_cast<std::size_t>(g) * num_tr + t;
        double c = matches[a][k];
        if (c == 0) continue;
        ass += c * c / std::max(1.0, seq.gt_count[g] + seq.tr_count[t] - c);
      }
    }
    double assa = ass / std::max(1.0, tp[a]);
    double deta = tp[a] / std::max(1.0, tp[a] + fn[a] + fp[a]);
    double loca = std::max(1e-10, loc[a]) / std::max(1e-10, tp[a]);
    m->assa += assa / kAlphas;
    m->deta += deta / kAlphas;
    m->loca += loca / kAlphas;
    m->hota += std::sqrt(deta * assa) / kAlphas;
  }
}

}  // namespace

MotMetrics EvaluateMot(const std::vector<MotBox>& truth, const std::vector<MotBox>& tracks,
                       double iou) {
  const Sequence seq = Index(truth, tracks);
  MotMetrics m;
  m.num_objects = static_cast<long>(truth.size());
  m.num_unique_objects = seq.num_gt;
  AddClearMot(seq, iou, &m);
  AddIdentityMetrics(seq, iou, static_cast<double>(truth.size()),
                     static_cast<double>(tracks.size()), &m);
  AddHota(seq, &m);
  return m;
}

Result<std::vector<MotBox>> ParseMot(std::string_view text) {
  std::vector<MotBox> boxes;
  long line_number = 0;
  while (!text.empty()) {
    std::size_t end = text.find('\n');
    std::string_view line = text.substr(0, end);
    text = end == std::string_view::npos ? std::string_view() : text.substr(end + 1);
    ++line_number;
    while (!line.empty() && (line.back() == '\r' || line.back() == ' ')) line.remove_suffix(1);
    if (line.empty()) continue;
    double v[6];
    int got = 0;
    std::string_view rest = line;
    while (got < 6) {
      std::size_t comma = rest.find(',');
      std::string_view cell = rest.substr(0, comma);
      while (!cell.empty() && cell.front() == ' ') cell.remove_prefix(1);
      auto [ptr, ec] = std::from_chars(cell.data(), cell.data() + cell.size(), v[got]);
      if (ec != std::errc() || ptr != cell.data() + cell.size()) break;
      ++got;
      if (comma == std::string_view::npos) break;
      rest = rest.substr(comma + 1);
    }
    if (got < 6 || !(v[4] >= 0) || !(v[5] >= 0) || v[0] != std::floor(v[0]) ||
        v[1] != std::floor(v[1])) {
      return InvalidArgument("line " + std::to_string(line_number) +
                             ": expected frame,id,left,top,width,height (integers frame and id, "
                             "width and height >= 0)");
    }
    boxes.push_back({static_cast<long>(v[0]), static_cast<long>(v[1]),
                     cv::Rect2f(static_cast<float>(v[2]), static_cast<float>(v[3]),
                                static_cast<float>(v[4]), static_cast<float>(v[5]))});
  }
  return boxes;
}

}  // namespace campos::engine::eval
