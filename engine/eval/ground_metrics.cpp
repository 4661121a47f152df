#include "engine/eval/ground_metrics.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <map>
#include <string>

#include "engine/assignment.hpp"

namespace campos::engine::eval {
namespace {

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const double pos = p * static_cast<double>(v.size() - 1);
  const auto lo = static_cast<std::size_t>(pos);
  const std::size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (pos - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

// One frame's matching of truth to predictions within radius_m: continuity first (a truth keeps
// last frame's prediction while it is in range), then the nearest total distance for the rest.
// match[a] is the prediction of truth a, or -1.
std::vector<int> MatchFrame(const std::vector<const GroundPoint*>& gs,
                            const std::vector<const GroundPoint*>& ps, double radius_m,
                            const std::map<long, long>& last_match) {
  const int r = static_cast<int>(gs.size());
  const int c = static_cast<int>(ps.size());
  std::vector<int> match(static_cast<std::size_t>(r), -1);
  std::vector<char> taken(static_cast<std::size_t>(c), 0);
  for (int a = 0; a < r; ++a) {
    auto it = last_match.find(gs[a]->id);
    if (it == last_match.end()) continue;
    for (int b = 0; b < c; ++b) {
      if (!taken[b] && ps[b]->id == it->second && (gs[a]->xy_m - ps[b]->xy_m).norm() <= radius_m) {
        match[a] = b;
        taken[b] = 1;
        break;
      }
    }
  }
  std::vector<int> rows;
  std::vector<int> cols;
  for (int a = 0; a < r; ++a) {
    if (match[a] < 0) rows.push_back(a);
  }
  for (int b = 0; b < c; ++b) {
    if (!taken[b]) cols.push_back(b);
  }
  if (!rows.empty() && !cols.empty()) {
    const int rr = static_cast<int>(rows.size());
    const int cc = static_cast<int>(cols.size());
    const double forbidden = 1e6;
    std::vector<double> cost(static_cast<std::size_t>(rr) * cc, forbidden);
    for (int a = 0; a < rr; ++a) {
      for (int b = 0; b < cc; ++b) {
        const double d = (gs[rows[a]]->xy_m - ps[cols[b]]->xy_m).norm();
        if (d <= radius_m) cost[static_cast<std::size_t>(a) * cc + b] = d;
      }
    }
    std::vector<int> best = SolveAssignment(cost, rr, cc);
    for (int a = 0; a < rr; ++a) {
      if (best[a] < 0 || cost[static_cast<std::size_t>(a) * cc + best[a]] >= forbidden) continue;
      match[rows[a]] = cols[best[a]];
    }
  }
  return match;
}

// IDF1: one global matching of ids maximising the frames together.
double IdentityF1(const std::map<std::pair<long, long>, long>& together, long boxes) {
  std::map<long, int> gt_index;
  std::map<long, int> pr_index;
  for (const auto& [pair, n] : together) {
    gt_index.emplace(pair.first, static_cast<int>(gt_index.size()));
    pr_index.emplace(pair.second, static_cast<int>(pr_index.size()));
  }
  const int r = static_cast<int>(gt_index.size());
  const int c = static_cast<int>(pr_index.size());
  std::vector<double> cost(static_cast<std::size_t>(r) * c, 0);
  for (const auto& [pair, n] : together) {
    cost[static_cast<std::size_t>(gt_index[pair.first]) * c + pr_index[pair.second]] =
        -static_cast<double>(n);
  }
  std::vector<int> best = SolveAssignment(cost, r, c);
  double idtp = 0;
  for (int a = 0; a < r; ++a) {
    if (best[a] >= 0) idtp -= cost[static_cast<std::size_t>(a) * c + best[a]];
  }
  return 2 * idtp / static_cast<double>(boxes);
}

}  // namespace

GroundMetrics EvaluateGround(const std::vector<GroundPoint>& truth,
                             const std::vector<GroundPoint>& predicted, double radius_m) {
  std::map<long, std::vector<const GroundPoint*>> gt_by_frame;
  std::map<long, std::vector<const GroundPoint*>> pr_by_frame;
  for (const auto& g : truth) gt_by_frame[g.frame].push_back(&g);
  for (const auto& p : predicted) pr_by_frame[p.frame].push_back(&p);
  std::vector<long> frames;
  for (const auto& [f, v] : gt_by_frame) frames.push_back(f);
  for (const auto& [f, v] : pr_by_frame) {
    if (!gt_by_frame.count(f)) frames.push_back(f);
  }
  std::sort(frames.begin(), frames.end());

  GroundMetrics m;
  m.num_truth = static_cast<long>(truth.size());
  m.num_predicted = static_cast<long>(predicted.size());
  std::vector<double> errors;
  double modp_sum = 0;
  std::map<long, long> last_match;                 // truth id -> prediction id
  std::map<std::pair<long, long>, long> together;  // (truth id, prediction id) -> frames in range
  for (long f : frames) {
    const auto& gs = gt_by_frame[f];
    const auto& ps = pr_by_frame[f];
    const int r = static_cast<int>(gs.size());
    const int c = static_cast<int>(ps.size());
    for (const auto* g : gs) {
      for (const auto* p : ps) {
        if ((g->xy_m - p->xy_m).norm() <= radius_m) ++together[{g->id, p->id}];
      }
    }
    const std::vector<int> match = MatchFrame(gs, ps, radius_m, last_match);
    int matched = 0;
    for (int a = 0; a < r; ++a) {
      if (match[a] < 0) continue;
      ++matched;
      const double d = (gs[a]->xy_m - ps[match[a]]->xy_m).norm();
      errors.push_back(d);
      modp_sum += 1 - d / radius_m;
      auto it = last_match.find(gs[a]->id);
      if (it != last_match.end() && it->second != ps[match[a]]->id) ++m.num_switches;
      last_match[gs[a]->id] = ps[match[a]]->id;
    }
    m.num_matches += matched;
    m.num_misses += r - matched;
    m.num_false_positives += c - matched;
  }
  if (m.num_truth > 0) {
    m.moda = 1 - static_cast<double>(m.num_misses + m.num_false_positives) /
                     static_cast<double>(m.num_truth);
    m.recall = static_cast<double>(m.num_matches) / static_cast<double>(m.num_truth);
  }
  if (m.num_predicted > 0) {
    m.precision = static_cast<double>(m.num_matches) / static_cast<double>(m.num_predicted);
  }
  if (m.num_matches > 0) {
    m.modp = modp_sum / static_cast<double>(m.num_matches);
    double s2 = 0;
    for (double e : errors) s2 += e * e;
    m.rmse_m = std::sqrt(s2 / static_cast<double>(errors.size()));
    m.median_error_m = Percentile(errors, 0.5);
    m.p90_error_m = Percentile(errors, 0.9);
  }
  if (!together.empty()) m.idf1 = IdentityF1(together, m.num_truth + m.num_predicted);
  return m;
}

Result<std::vector<GroundPoint>> ParseGroundCsv(std::string_view text) {
  std::vector<GroundPoint> out;
  std::size_t start = 0;
  long line = 0;
  while (start < text.size()) {
    std::size_t end = text.find('\n', start);
    if (end == std::string_view::npos) end = text.size();
    std::string row(text.substr(start, end - start));
    start = end + 1;
    ++line;
    if (!row.empty() && row.back() == '\r') row.pop_back();
    if (row.find_first_not_of(" \t") == std::string::npos || row[0] == '#') continue;
    double f[4];
    int got = 0;
    std::size_t pos = 0;
    for (; got < 4 && pos <= row.size(); ++got) {
      std::size_t comma = row.find(',', pos);
      if (comma == std::string::npos) comma = row.size();
      std::string field = row.substr(pos, comma - pos);
      field.erase(0, field.find_first_not_of(" \t"));
      field.erase(field.find_last_not_of(" \t") + 1);
      auto [ptr, ec] = std::from_chars(field.data(), field.data() + field.size(), f[got]);
      if (ec != std::errc() || ptr != field.data() + field.size() || !std::isfinite(f[got])) break;
      pos = comma + 1;
    }
    if (got < 4) {
      if (line == 1 && got == 0) continue;  // a header
      return InvalidArgument("line " + std::to_string(line) + ": expected frame,id,x,y (metres)");
    }
    out.push_back({static_cast<long>(f[0]), static_cast<long>(f[1]), {f[2], f[3]}});
  }
  return out;
}

}  // namespace campos::engine::eval
