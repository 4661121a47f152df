// An in-memory TrackRepository: the test seam for the API's track routes, and the reference the
// SQLite store is checked against (tests/server/track_store_test.cpp). Thread-safe.
#pragma once

#include <algorithm>
#include <limits>
#include <map>
#include <set>

#include "api/track_repository.hpp"
#include "engine/thread_annotations.hpp"

namespace campos::testing {

class MemoryTrackRepository final : public api::TrackRepository {
 public:
  // Stores a track with these points (any order; at most one per millisecond); its summary is
  // derived from them as the SQLite writer derives it; `cls` is its class. Replaces a track of
  // the same id.
  void Add(std::int64_t id, std::vector<api::TrackSample> points,
           std::optional<std::int64_t> end_ms = std::nullopt,
           engine::ObjectClass cls = engine::ObjectClass::kUnknown) {
    MutexLock lock(&mutex_);
    std::sort(points.begin(), points.end(),
              [](const auto& a, const auto& b) { return a.time_ms < b.time_ms; });
    Stored& s = tracks_[id];
    s.summary = api::TrackSummary{};
    s.summary.id = id;
    s.summary.end_ms = end_ms;
    s.summary.cls = cls;
    s.summary.points = static_cast<std::int64_t>(points.size());
    std::set<std::int64_t> cameras;
    for (std::size_t i = 0; i < points.size(); ++i) {
      const api::TrackSample& p = points[i];
      auto& b = s.summary.bbox;
      if (i == 0) {
        s.summary.start_ms = p.time_ms;
        b = {p.x_m, p.y_m, p.x_m, p.y_m};
      }
      s.summary.last_ms = p.time_ms;
      b = {std::min(b[0], p.x_m), std::min(b[1], p.y_m), std::max(b[2], p.x_m),
           std::max(b[3], p.y_m)};
      cameras.insert(p.cameras.begin(), p.cameras.end());
    }
    s.summary.cameras.assign(cameras.begin(), cameras.end());
    s.points = std::move(points);
  }

  engine::Result<api::TrackPage> List(const api::TrackQuery& query) override {
    std::string error;
    if (!query.IsValid(&error)) return engine::InvalidArgument(error);
    std::int64_t after = query.cursor ? *api::DecodeTrackCursor(*query.cursor) : 0;
    MutexLock lock(&mutex_);
    api::TrackPage page;
    for (auto it = tracks_.upper_bound(after); it != tracks_.end(); ++it) {
      if (!Selected(it->second, query.from_ms, query.to_ms, query.bbox, query.camera,
                    query.classes)) {
        continue;
      }
      if (page.tracks.size() == static_cast<std::size_t>(query.limit)) {
        page.next_cursor = api::EncodeTrackCursor(page.tracks.back().id);
        break;
      }
      page.tracks.push_back(it->second.summary);
    }
    return page;
  }

  // The rule of api::PointsQuery written plainly: every point of the window, then the first of
  // each bucket and the last; the SQLite store's seeks must give the same.
  engine::Result<api::PointsPage> Points(const api::PointsQuery& query) override {
    std::string error;
    if (!query.IsValid(&error)) return engine::InvalidArgument(error);
    std::optional<api::PointsCursor> cursor;
    if (query.cursor) cursor = api::DecodePointsCursor(*query.cursor);
    MutexLock lock(&mutex_);
    api::PointsPage page;
    for (auto it = tracks_.lower_bound(cursor ? cursor->track_id : 0); it != tracks_.end(); ++it) {
      if (!Selected(it->second, query.from_ms, query.to_ms, query.bbox, query.camera,
                    query.classes)) {
        continue;
      }
      std::vector<const api::TrackSample*> window;
      for (const api::TrackSample& p : it->second.points) {
        if (p.time_ms >= query.from_ms && p.time_ms <= query.to_ms) window.push_back(&p);
      }
      for (std::size_t i = 0; i < window.size(); ++i) {
        const api::TrackSample& p = *window[i];
        bool keep = query.step_ms == 0 || i == 0 || i + 1 == window.size() ||
                    api::DecimationBucket(p.time_ms, query.from_ms, query.step_ms) !=
                        api::DecimationBucket(window[i - 1]->time_ms, query.from_ms, query.step_ms);
        if (!keep) continue;
        if (cursor && it->first == cursor->track_id && p.time_ms <= cursor->time_ms) continue;
        if (page.points == query.limit) {
          const api::TrackPoints& last = page.tracks.back();
          page.next_cursor = api::EncodePointsCursor({last.track.id, last.points.back().time_ms});
          return page;
        }
        if (page.tracks.empty() || page.tracks.back().track.id != it->first) {
          page.tracks.push_back({it->second.summary, {}});
        }
        page.tracks.back().points.push_back(p);
        ++page.points;
      }
    }
    return page;
  }

  engine::Result<api::TrackDetail> Get(std::int64_t id, std::optional<std::int64_t> from_ms,
                                       std::optional<std::int64_t> to_ms, int max_points) override {
    if (max_points < 1) return engine::InvalidArgument("max_points must be at least 1");
    MutexLock lock(&mutex_);
    auto it = tracks_.find(id);
    if (it == tracks_.end()) return engine::NotFound("no track with id " + std::to_string(id));
    api::TrackDetail detail;
    detail.track = it->second.summary;
    for (const api::TrackSample& p : it->second.points) {
      if (from_ms && p.time_ms < *from_ms) continue;
      if (to_ms && p.time_ms > *to_ms) continue;
      if (detail.points.size() == static_cast<std::size_t>(max_points)) {
        detail.truncated = true;
        break;
      }
      detail.points.push_back(p);
    }
    return detail;
  }

 private:
  struct Stored {
    api::TrackSummary summary;
    std::vector<api::TrackSample> points;
  };

  // The filters of api::TrackQuery on one track.
  static bool Selected(const Stored& s, std::optional<std::int64_t> from_ms,
                       std::optional<std::int64_t> to_ms,
                       const std::optional<std::array<double, 4>>& bbox,
                       std::optional<std::int64_t> camera,
                       const std::optional<api::ClassFilter>& classes) {
    std::int64_t from = from_ms.value_or(std::numeric_limits<std::int64_t>::min());
    std::int64_t to = to_ms.value_or(std::numeric_limits<std::int64_t>::max());
    const api::TrackSummary& t = s.summary;
    std::int64_t span_end = std::max(t.end_ms.value_or(t.last_ms), t.last_ms);
    if (span_end < from || t.start_ms > to) return false;
    if (camera && !std::binary_search(t.cameras.begin(), t.cameras.end(), *camera)) return false;
    if (classes && std::find(classes->begin(), classes->end(), t.cls) == classes->end()) {
      return false;
    }
    if (bbox) {
      const auto& b = *bbox;
      return std::any_of(s.points.begin(), s.points.end(), [&](const api::TrackSample& p) {
        return p.time_ms >= from && p.time_ms <= to && p.x_m >= b[0] && p.x_m <= b[2] &&
               p.y_m >= b[1] && p.y_m <= b[3];
      });
    }
    return true;
  }
  Mutex mutex_;
  std::map<std::int64_t, Stored> tracks_ GUARDED_BY(mutex_);
};

}  // namespace campos::testing
