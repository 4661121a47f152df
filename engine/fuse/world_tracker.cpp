#include "engine/fuse/world_tracker.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/LU>

#include "engine/assignment.hpp"

namespace campos::engine::fuse {

bool FusionOptions::IsValid(std::string* error) const {
  auto fail = [error](const char* why) {
    *error = why;
    return false;
  };
  if (!weights.IsValid(error)) return false;
  if (!(gate_chi2 > 0)) return fail("gate_chi2 must be positive");
  if (!(sticky_gate_chi2 >= gate_chi2)) return fail("sticky_gate_chi2 must be >= gate_chi2");
  if (!(min_similarity >= 0 && min_similarity < 1)) {
    return fail("min_similarity must be from 0 to below 1");
  }
  if (!(body_sigma_m >= 0 && body_sigma_m < 10)) return fail("body_sigma_m must be 0 to 10 m");
  if (!(acceleration_sigma > 0 && acceleration_sigma < 100)) {
    return fail("acceleration_sigma must be above 0 and below 100 m/s^2");
  }
  if (!(initial_speed_sigma > 0 && initial_speed_sigma < 100)) {
    return fail("initial_speed_sigma must be above 0 and below 100 m/s");
  }
  if (min_hits < 1 || min_hits > 1000) return fail("min_hits must be from 1 to 1000");
  if (!(max_gap_s > 0) || !(tentative_gap_s > 0) || tentative_gap_s > max_gap_s) {
    return fail("need 0 < tentative_gap_s <= max_gap_s");
  }
  if (!(seen_window_s >= 0)) return fail("seen_window_s must not be negative");
  if (!(merge_chi2 >= 0)) return fail("merge_chi2 must not be negative");
  if (!(recover_chi2 >= gate_chi2)) return fail("recover_chi2 must be >= gate_chi2");
  if (!(size_learning > 0 && size_learning <= 1)) {
    return fail("size_learning must be above 0 and at most 1");
  }
  return true;
}

double WorldTracker::LastUpdate(const Track& t) {
  if (t.seen.empty()) return t.time_s;
  double last = -std::numeric_limits<double>::infinity();
  for (const auto& [camera, when] : t.seen) last = std::max(last, when);
  return last;
}

void WorldTracker::Vote(Track* t, ObjectClass cls, int count) {
  if (cls == ObjectClass::kUnknown || count <= 0) return;
  t->votes[static_cast<std::size_t>(cls)] += count;
  // The current class wins ties, so that a class does not flicker on an even count.
  int best = t->cls == ObjectClass::kUnknown ? 0 : t->votes[static_cast<std::size_t>(t->cls)];
  for (int c = 1; c < kObjectClassCount; ++c) {
    if (t->votes[static_cast<std::size_t>(c)] > best) {
      best = t->votes[static_cast<std::size_t>(c)];
      t->cls = static_cast<ObjectClass>(c);
    }
  }
}

void WorldTracker::Predict(Track* t, double time_s) const {
  const double dt = time_s - t->time_s;
  if (!(dt > 0)) return;
  Eigen::Matrix4d f = Eigen::Matrix4d::Identity();
  f(0, 2) = dt;
  f(1, 3) = dt;
  // White acceleration a ~ N(0, s^2) over dt: per axis [dt^4/4, dt^3/2; dt^3/2, dt^2] s^2.
  const double s2 = options_.acceleration_sigma * options_.acceleration_sigma;
  Eigen::Matrix4d q = Eigen::Matrix4d::Zero();
  for (int a = 0; a < 2; ++a) {
    q(a, a) = dt * dt * dt * dt / 4 * s2;
    q(a, a + 2) = q(a + 2, a) = dt * dt * dt / 2 * s2;
    q(a + 2, a + 2) = dt * dt * s2;
  }
  t->x = f * t->x;
  t->p = f * t->p * f.transpose() + q;
  t->time_s = time_s;
}

double WorldTracker::Mahalanobis2(const Track& t, const WorldObservation& o) const {
  const Eigen::Matrix2d s =
      t.p.topLeftCorner<2, 2>() + o.covariance_m2 +
      options_.body_sigma_m * options_.body_sigma_m * Eigen::Matrix2d::Identity();
  const Eigen::Vector2d r = o.xy_m - t.x.head<2>();
  return r.dot(s.inverse() * r);
}

void WorldTracker::NoteViews(Track* t, double time_s) const {
  int views = 0;
  for (const auto& [camera, when] : t->seen) views += when >= time_s - options_.seen_window_s;
  if (views >= 2) t->corroborated_s = std::max(t->corroborated_s, time_s);
}

void WorldTracker::Update(Track* t, const WorldObservation& o) {
  const Eigen::Matrix2d r =
      o.covariance_m2 + options_.body_sigma_m * options_.body_sigma_m * Eigen::Matrix2d::Identity();
  Eigen::Matrix<double, 2, 4> h = Eigen::Matrix<double, 2, 4>::Zero();
  h(0, 0) = 1;
  h(1, 1) = 1;
  const Eigen::Matrix2d s = h * t->p * h.transpose() + r;
  const Eigen::Matrix<double, 4, 2> k = t->p * h.transpose() * s.inverse();
  t->x += k * (o.xy_m - h * t->x);
  // Joseph form: stays symmetric positive definite.
  const Eigen::Matrix4d ikh = Eigen::Matrix4d::Identity() - k * h;
  t->p = ikh * t->p * ikh.transpose() + k * r * k.transpose();
  auto learn = [this](double* value, double measured) {
    if (!std::isfinite(measured)) return;
    *value = std::isfinite(*value)
                 ? (1 - options_.size_learning) * *value + options_.size_learning * measured
                 : measured;
  };
  learn(&t->height_m, o.height_m);
  learn(&t->width_m, o.width_m);
  t->seen[o.camera_id] = o.time_s;
  NoteViews(t, o.time_s);
  Vote(t, o.cls, 1);
  ++t->hits;
  if (t->id == 0 && t->hits >= options_.min_hits) {
    t->id = next_id_++;
    ++stats_.tracks_confirmed;
  }
}

void WorldTracker::EndStale(double time_s) {
  std::vector<Track> kept;
  kept.reserve(tracks_.size());
  for (Track& t : tracks_) {
    const double gap = time_s - LastUpdate(t);
    if (gap > (t.id == 0 ? options_.tentative_gap_s : options_.max_gap_s)) {
      if (t.id != 0) ++stats_.tracks_ended;
      for (auto it = binding_.begin(); it != binding_.end();) {
        it = it->second == t.key ? binding_.erase(it) : std::next(it);
      }
      continue;
    }
    kept.push_back(std::move(t));
  }
  tracks_ = std::move(kept);
}

void WorldTracker::MergeDuplicates(double time_s) {
  if (options_.merge_chi2 <= 0) return;
  // Seen together: one camera updated both in one scan (the same time), so they are two.
  auto seen_with = [&](const Track& t, std::int64_t camera, double when) {
    auto it = t.seen.find(camera);
    return it != t.seen.end() && it->second == when;
  };
  for (std::size_t a = 0; a < tracks_.size(); ++a) {
    for (std::size_t b = a + 1; b < tracks_.size(); ++b) {
      Track& ta = tracks_[a];
      Track& tb = tracks_[b];
      bool together = false;
      for (const auto& [camera, when] : ta.seen) {
        if (when >= time_s - options_.max_gap_s && seen_with(tb, camera, when)) {
          together = true;
        }
      }
      if (together || !ClassesCompatible(ta.cls, tb.cls)) continue;
      const Eigen::Matrix2d s = ta.p.topLeftCorner<2, 2>() + tb.p.topLeftCorner<2, 2>();
      const Eigen::Vector2d d = ta.x.head<2>() - tb.x.head<2>();
      if (d.dot(s.inverse() * d) > options_.merge_chi2) continue;
      // Keep the better supported track (then the older id); fold the other in.
      const bool keep_a = (ta.id != 0) != (tb.id != 0) ? ta.id != 0
                          : ta.hits != tb.hits         ? ta.hits > tb.hits
                                                       : ta.key < tb.key;
      Track& keep = keep_a ? ta : tb;
      Track& drop = keep_a ? tb : ta;
      // Information-weighted combination of the two estimates.
      const Eigen::Matrix4d ik = keep.p.inverse();
      const Eigen::Matrix4d id = drop.p.inverse();
      keep.p = (ik + id).inverse();
      keep.x = keep.p * (ik * keep.x + id * drop.x);
      keep.hits += drop.hits;
      for (int c = 1; c < kObjectClassCount; ++c) {
        Vote(&keep, static_cast<ObjectClass>(c), drop.votes[static_cast<std::size_t>(c)]);
      }
      for (const auto& [camera, when] : drop.seen) {
        keep.seen[camera] = std::max(keep.seen[camera], when);
      }
      keep.corroborated_s = std::max(keep.corroborated_s, drop.corroborated_s);
      NoteViews(&keep, time_s);
      if (keep.id == 0 && keep.hits >= options_.min_hits) {
        keep.id = next_id_++;
        ++stats_.tracks_confirmed;
      }
      for (auto& [local, key] : binding_) {
        if (key == drop.key) key = keep.key;
      }
      ++stats_.merged;
      tracks_.erase(tracks_.begin() + static_cast<std::ptrdiff_t>(keep_a ? b : a));
      MergeDuplicates(time_s);  // indices moved: start over (tracks are few)
      return;
    }
  }
}

// The matching of one scan's observations to tracks_, built stage by stage by AddScan.
struct WorldTracker::Matching {
  std::vector<int> track_of;     // per observation: its index in tracks_, or -1
  std::vector<char> track_used;  // per track: matched in this scan
};

// 1. Sticky bindings: a (camera, local track) bound to a world track keeps it while the
// observation stays within the sticky gate.
void WorldTracker::KeepBindings(const std::vector<WorldObservation>& scan, Matching* m) {
  std::vector<int>& track_of = m->track_of;
  std::vector<char>& track_used = m->track_used;
  const int n = static_cast<int>(scan.size());
  auto index_of_key = [this](long key) {
    for (std::size_t i = 0; i < tracks_.size(); ++i) {
      if (tracks_[i].key == key) return static_cast<int>(i);
    }
    return -1;
  };
  for (int j = 0; j < n; ++j) {
    const WorldObservation& o = scan[static_cast<std::size_t>(j)];
    auto it = binding_.find({o.camera_id, o.local_track_id});
    if (it == binding_.end()) continue;
    const int i = index_of_key(it->second);
    if (i < 0 || track_used[static_cast<std::size_t>(i)] ||
        !ClassesCompatible(tracks_[static_cast<std::size_t>(i)].cls, o.cls) ||
        Mahalanobis2(tracks_[static_cast<std::size_t>(i)], o) > options_.sticky_gate_chi2) {
      continue;
    }
    track_of[static_cast<std::size_t>(j)] = i;
    track_used[static_cast<std::size_t>(i)] = 1;
    ++stats_.sticky_kept;
  }
}

// 2. Optimal assignment of the rest, confirmed tracks first.
void WorldTracker::AssignByCost(const std::vector<WorldObservation>& scan, Matching* m) {
  std::vector<int>& track_of = m->track_of;
  std::vector<char>& track_used = m->track_used;
  const int n = static_cast<int>(scan.size());
  for (bool confirmed : {true, false}) {
    std::vector<int> rows;
    for (int i = 0; i < static_cast<int>(tracks_.size()); ++i) {
      if (!track_used[static_cast<std::size_t>(i)] &&
          (tracks_[static_cast<std::size_t>(i)].id != 0) == confirmed) {
        rows.push_back(i);
      }
    }
    std::vector<int> cols;
    for (int j = 0; j < n; ++j) {
      if (track_of[static_cast<std::size_t>(j)] < 0) cols.push_back(j);
    }
    if (rows.empty() || cols.empty()) continue;
    const int r = static_cast<int>(rows.size());
    const int c = static_cast<int>(cols.size());
    const double forbidden = 2.0 * (r + c + 1);
    std::vector<double> cost(static_cast<std::size_t>(r) * c, forbidden);
    for (int a = 0; a < r; ++a) {
      const Track& t = tracks_[static_cast<std::size_t>(rows[a])];
      const TargetShape ts{t.x.head<2>(), t.width_m, t.height_m};
      for (int b = 0; b < c; ++b) {
        const WorldObservation& o = scan[static_cast<std::size_t>(cols[b])];
        if (!ClassesCompatible(t.cls, o.cls)) continue;
        const double d2 = Mahalanobis2(t, o);
        if (d2 > options_.gate_chi2) continue;
        const double f = Similarity(ts, {o.xy_m, o.width_m, o.height_m}, options_.weights);
        if (f < options_.min_similarity) continue;
        cost[static_cast<std::size_t>(a) * c + b] =
            (1 - f) + options_.distance_weight * d2 / options_.gate_chi2;
      }
    }
    std::vector<int> match = SolveAssignment(cost, r, c);
    for (int a = 0; a < r; ++a) {
      if (match[a] < 0 || cost[static_cast<std::size_t>(a) * c + match[a]] >= forbidden) continue;
      track_of[static_cast<std::size_t>(cols[match[a]])] = rows[a];
      track_used[static_cast<std::size_t>(rows[a])] = 1;
    }
  }
}

// 2b. A second chance, before anything new starts: confirmed tracks that no camera has updated
// lately (their prediction drifted when the target turned or stopped) take the remaining
// observations within the looser recover gate, nearest first. Without it such a target would
// be re-born under a new id.
void WorldTracker::RecoverDrifted(const std::vector<WorldObservation>& scan, double time,
                                  Matching* m) {
  std::vector<int>& track_of = m->track_of;
  std::vector<char>& track_used = m->track_used;
  const int n = static_cast<int>(scan.size());
  std::vector<int> rows;
  for (int i = 0; i < static_cast<int>(tracks_.size()); ++i) {
    const Track& t = tracks_[static_cast<std::size_t>(i)];
    if (track_used[static_cast<std::size_t>(i)] || t.id == 0) continue;
    if (LastUpdate(t) < time - options_.seen_window_s) rows.push_back(i);
  }
  std::vector<int> cols;
  for (int j = 0; j < n; ++j) {
    if (track_of[static_cast<std::size_t>(j)] < 0) cols.push_back(j);
  }
  if (!rows.empty() && !cols.empty()) {
    const int r = static_cast<int>(rows.size());
    const int c = static_cast<int>(cols.size());
    const double forbidden = 1e9;
    std::vector<double> cost(static_cast<std::size_t>(r) * c, forbidden);
    for (int a = 0; a < r; ++a) {
      const Track& t = tracks_[static_cast<std::size_t>(rows[a])];
      for (int b = 0; b < c; ++b) {
        const WorldObservation& o = scan[static_cast<std::size_t>(cols[b])];
        if (!ClassesCompatible(t.cls, o.cls)) continue;
        const double d2 = Mahalanobis2(t, o);
        if (d2 <= options_.recover_chi2) cost[static_cast<std::size_t>(a) * c + b] = d2;
      }
    }
    std::vector<int> match = SolveAssignment(cost, r, c);
    for (int a = 0; a < r; ++a) {
      if (match[a] < 0 || cost[static_cast<std::size_t>(a) * c + match[a]] >= forbidden) continue;
      track_of[static_cast<std::size_t>(cols[match[a]])] = rows[a];
      track_used[static_cast<std::size_t>(rows[a])] = 1;
      ++stats_.recovered;
    }
  }
}

// 3. Updates, new tracks and the bindings.
void WorldTracker::ApplyMatching(const std::vector<WorldObservation>& scan, double time,
                                 Matching* m) {
  std::vector<int>& track_of = m->track_of;
  std::vector<char>& track_used = m->track_used;
  const int n = static_cast<int>(scan.size());
  for (int j = 0; j < n; ++j) {
    const WorldObservation& o = scan[static_cast<std::size_t>(j)];
    int i = track_of[static_cast<std::size_t>(j)];
    if (i < 0) {
      Track t;
      t.x << o.xy_m, 0, 0;
      t.p.setZero();
      t.p.topLeftCorner<2, 2>() = o.covariance_m2 + options_.body_sigma_m * options_.body_sigma_m *
                                                        Eigen::Matrix2d::Identity();
      const double v2 = options_.initial_speed_sigma * options_.initial_speed_sigma;
      t.p(2, 2) = v2;
      t.p(3, 3) = v2;
      t.time_s = time;
      t.height_m = std::nan("");
      t.width_m = std::nan("");
      t.key = next_key_++;
      t.hits = 0;
      tracks_.push_back(t);
      i = static_cast<int>(tracks_.size()) - 1;
      track_used.push_back(1);
      // The first observation is the state: learn sizes and count the hit without a filter step.
      Track& nt = tracks_.back();
      nt.height_m = o.height_m;
      nt.width_m = o.width_m;
      nt.seen[o.camera_id] = o.time_s;
      Vote(&nt, o.cls, 1);
      nt.hits = 1;
      if (options_.min_hits <= 1) {
        nt.id = next_id_++;
        ++stats_.tracks_confirmed;
      }
    } else {
      Update(&tracks_[static_cast<std::size_t>(i)], o);
    }
    const auto key = std::make_pair(o.camera_id, o.local_track_id);
    auto it = binding_.find(key);
    const long track_key = tracks_[static_cast<std::size_t>(i)].key;
    if (it != binding_.end() && it->second != track_key) ++stats_.rebound;
    binding_[key] = track_key;
  }
}

void WorldTracker::AddScan(const std::vector<WorldObservation>& scan) {
  if (scan.empty()) return;
  const double time = scan.front().time_s;
  if (time < last_time_s_) {
    ++stats_.out_of_order;
    return;
  }
  last_time_s_ = time;
  ++stats_.scans;
  stats_.observations += static_cast<long>(scan.size());
  EndStale(time);
  for (Track& t : tracks_) Predict(&t, time);

  Matching m{std::vector<int>(scan.size(), -1), std::vector<char>(tracks_.size(), 0)};
  KeepBindings(scan, &m);
  AssignByCost(scan, &m);
  RecoverDrifted(scan, time, &m);
  ApplyMatching(scan, time, &m);
  MergeDuplicates(time);
}

std::vector<WorldTrack> WorldTracker::Tracks(double time_s) {
  EndStale(time_s);
  std::vector<WorldTrack> out;
  for (const Track& t : tracks_) {
    if (t.id == 0) continue;
    Track p = t;
    Predict(&p, time_s);
    WorldTrack w;
    w.id = t.id;
    w.xy_m = p.x.head<2>();
    w.velocity_mps = p.x.tail<2>();
    w.covariance_m2 = p.p.topLeftCorner<2, 2>();
    w.height_m = t.height_m;
    w.width_m = t.width_m;
    w.time_s = t.time_s;
    w.hits = t.hits;
    w.cls = t.cls;
    w.corroborated_s = std::isfinite(t.corroborated_s) ? t.corroborated_s : std::nan("");
    for (const auto& [camera, when] : t.seen) {
      if (when >= time_s - options_.seen_window_s) w.cameras.push_back(camera);
    }
    out.push_back(std::move(w));
  }
  std::sort(out.begin(), out.end(),
            [](const WorldTrack& a, const WorldTrack& b) { return a.id < b.id; });
  return out;
}

}  // namespace campos::engine::fuse
