#include "engine/track/tracker.hpp"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include "engine/assignment.hpp"

namespace campos::engine::track {
namespace {

double IoU(const cv::Rect2f& a, const cv::Rect2f& b) {
  double inter = (a & b).area();
  double uni = static_cast<double>(a.area()) + b.area() - inter;
  return uni > 0 ? inter / uni : 0.0;
}

cv::Point2f Centre(const cv::Rect2f& r) { return {r.x + r.width / 2, r.y + r.height / 2}; }

// Hue (16 bins) x saturation (4 bins) of the box's inner part (its edges hold background),
// normalised to sum 1; empty when the box leaves no pixels.
cv::Mat Histogram(const cv::Mat& bgr, const cv::Rect2f& box) {
  cv::Rect inner(cv::Point(static_cast<int>(box.x + 0.2f * box.width),
                           static_cast<int>(box.y + 0.1f * box.height)),
                 cv::Point(static_cast<int>(box.x + 0.8f * box.width),
                           static_cast<int>(box.y + 0.9f * box.height)));
  inner &= cv::Rect(0, 0, bgr.cols, bgr.rows);
  if (inner.area() < 4) return {};
  cv::Mat roi;
  cv::cvtColor(bgr(inner), roi, cv::COLOR_BGR2HSV);  // only the box: the frame is not converted
  int channels[] = {0, 1};
  int bins[] = {16, 4};
  float hue[] = {0, 180};
  float sat[] = {0, 256};
  const float* ranges[] = {hue, sat};
  cv::Mat hist;
  cv::calcHist(&roi, 1, channels, cv::Mat(), hist, 2, bins, ranges);
  hist /= std::max(1.0, cv::sum(hist)[0]);
  return hist;
}

double AppearanceDistance(const cv::Mat& a, const cv::Mat& b) {
  if (a.empty() || b.empty()) return 0;  // unknown: no evidence either way
  return cv::compareHist(a, b, cv::HISTCMP_BHATTACHARYYA);
}

}  // namespace

bool TrackerOptions::IsValid(std::string* error) const {
  auto fail = [error](const char* why) {
    *error = why;
    return false;
  };
  if (min_hits < 1 || min_hits > 100) return fail("min_hits must be from 1 to 100");
  if (max_coast_frames < 0 || max_coast_frames > 10000)
    return fail("max_coast_frames must be from 0 to 10000");
  if (report_coasting_frames < 0 || report_coasting_frames > max_coast_frames) {
    return fail("report_coasting_frames must be from 0 to max_coast_frames");
  }
  if (max_flow_frames < 0 || max_flow_frames > 100000)
    return fail("max_flow_frames must be from 0 to 100000");
  if (!(min_iou > 0 && min_iou <= 1)) return fail("min_iou must be above 0 and at most 1");
  if (!(max_mahalanobis2 >= 0)) return fail("max_mahalanobis2 must not be negative");
  if (!(split_overlap > 0 && split_overlap <= 1)) {
    return fail("split_overlap must be above 0 and at most 1");
  }
  if (!(appearance_weight >= 0 && appearance_weight <= 1)) {
    return fail("appearance_weight must be from 0 to 1");
  }
  if (!(max_appearance_distance > 0 && max_appearance_distance <= 1)) {
    return fail("max_appearance_distance must be above 0 and at most 1");
  }
  if (!(appearance_learning > 0 && appearance_learning <= 1)) {
    return fail("appearance_learning must be above 0 and at most 1");
  }
  if (!(standing_speed >= 0 && standing_speed < 1)) {
    return fail("standing_speed must be from 0 to below 1 (box heights per frame)");
  }
  if (standing_window < 2 || standing_window > 1000) {
    return fail("standing_window must be from 2 to 1000");
  }
  if (!(standing_min_travel >= 0)) return fail("standing_min_travel must not be negative");
  if (max_standing_frames < 0 || max_standing_frames > 1000000) {
    return fail("max_standing_frames must be from 0 to 1000000");
  }
  if (flow_points < 4 || min_flow_points < 3 || min_flow_points > flow_points) {
    return fail("need 3 <= min_flow_points <= flow_points, flow_points >= 4");
  }
  if (!(low_score >= 0 && low_score <= high_score && high_score <= 1)) {
    return fail("need 0 <= low_score <= high_score <= 1");
  }
  if (!(new_track_score >= high_score && new_track_score <= 1)) {
    return fail("new_track_score must be from high_score to 1");
  }
  if (!(second_iou > 0 && second_iou <= 1)) return fail("second_iou must be above 0 and at most 1");
  if (confirm_window < 1 || confirm_window > 1000) {
    return fail("confirm_window must be from 1 to 1000 (detector runs)");
  }
  if (max_lost_frames < 0 || max_lost_frames > 100000) {
    return fail("max_lost_frames must be from 0 to 100000");
  }
  if (report_coasting_frames > max_lost_frames) {
    return fail("report_coasting_frames must be at most max_lost_frames");
  }
  if (!(size_tolerance > 1 && size_tolerance <= 100)) {
    return fail("size_tolerance must be above 1 and at most 100 (a factor)");
  }
  if (!(person_aspect > 0 && person_aspect <= 2)) {
    return fail("person_aspect must be above 0 and at most 2 (width over height)");
  }
  return true;
}

bool Tracker::IsStill(const Track& track) const {
  const auto n = static_cast<int>(track.recent.size());
  if (options_.max_standing_frames == 0 || n < options_.standing_window) return false;
  const double h = std::max(1.0f, track.last_box.height);
  if (cv::norm(track.recent.back() - track.origin) < options_.standing_min_travel * h) return false;
  double moved = cv::norm(track.recent.back() - track.recent.front());
  return moved / (n - 1) < options_.standing_speed * h;
}

bool Tracker::FlowStep(Track* track, const cv::Mat& grey) {
  if (!options_.optical_flow || grey.empty() || previous_grey_.empty() ||
      grey.size() != previous_grey_.size()) {
    return false;
  }
  // Seed inside the box's inner part only (the edges hold background).
  cv::Rect2f b = track->last_box;
  cv::Rect inner(
      cv::Point(static_cast<int>(b.x + 0.2f * b.width), static_cast<int>(b.y + 0.1f * b.height)),
      cv::Point(static_cast<int>(b.x + 0.8f * b.width), static_cast<int>(b.y + 0.9f * b.height)));
  inner &= cv::Rect(0, 0, grey.cols, grey.rows);
  if (inner.width < 4 || inner.height < 4) return false;
  std::vector<cv::Point2f> points;
  cv::goodFeaturesToTrack(previous_grey_(inner), points, options_.flow_points, 0.01, 3);
  if (static_cast<int>(points.size()) < options_.min_flow_points) return false;
  for (auto& p : points) p += cv::Point2f(static_cast<float>(inner.x), static_cast<float>(inner.y));
  std::vector<cv::Point2f> moved;
  std::vector<cv::Point2f> back;
  std::vector<unsigned char> ok;
  std::vector<unsigned char> ok_back;
  std::vector<float> err;
  cv::calcOpticalFlowPyrLK(previous_grey_, grey, points, moved, ok, err, cv::Size(15, 15), 2);
  cv::calcOpticalFlowPyrLK(grey, previous_grey_, moved, back, ok_back, err, cv::Size(15, 15), 2);
  std::vector<float> dx;
  std::vector<float> dy;
  for (std::size_t k = 0; k < points.size(); ++k) {
    // Forward-backward check: a point that does not come back to where it started is lost.
    if (!ok[k] || !ok_back[k] || cv::norm(back[k] - points[k]) > 1.0) continue;
    dx.push_back(moved[k].x - points[k].x);
    dy.push_back(moved[k].y - points[k].y);
  }
  if (static_cast<int>(dx.size()) < options_.min_flow_points) return false;
  auto median = [](std::vector<float>& v) {
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
    return v[v.size() / 2];
  };
  cv::Point2f shift(median(dx), median(dy));
  // The flow must agree with the track's own motion: points that stand still under a walking
  // target's box are the background (or an occluder) showing through, not the target.
  cv::Point2f v = track->filter.Velocity();
  double speed = std::hypot(v.x, v.y);
  if (cv::norm(shift - v) > std::max(2.0, 0.5 * speed)) return false;
  track->filter.UpdateCentre(Centre(track->last_box) + shift);
  ++stats_.flow_updates;
  return true;
}

void Tracker::PrepareFrame(const cv::Mat& frame) {
  ++stats_.frames;
  if (!options_.optical_flow || frame.empty()) {
    grey_.release();
  } else if (frame.channels() == 3) {
    cv::cvtColor(frame, grey_, cv::COLOR_BGR2GRAY);
  } else {
    frame.copyTo(grey_);
  }
  for (Track& t : tracks_) {
    if (!t.standing) t.filter.Predict();  // a standing target is held, not extrapolated
  }
}

// Assignment on 1 - IoU (blended with the appearance distance) among gated pairs; confirmed
// tracks first, then tentative ones, each round over the detections still free.
std::vector<int> Tracker::Associate(const std::vector<cv::Rect2f>& detections,
                                    const std::vector<cv::Mat>& det_hist,
                                    std::vector<char>* used) const {
  const int nd = static_cast<int>(detections.size());
  std::vector<int> track_detection(tracks_.size(), -1);
  for (bool confirmed : {true, false}) {
    std::vector<int> rows;
    for (int i = 0; i < static_cast<int>(tracks_.size()); ++i) {
      if ((tracks_[i].id != 0) == confirmed) rows.push_back(i);
    }
    std::vector<int> cols;
    for (int j = 0; j < nd; ++j) {
      if (!(*used)[j]) cols.push_back(j);
    }
    if (rows.empty() || cols.empty()) continue;
    const int r = static_cast<int>(rows.size());
    const int c = static_cast<int>(cols.size());
    const double forbidden = 2.0 * (r + c + 1);
    std::vector<double> cost(static_cast<std::size_t>(r) * c);
    for (int a = 0; a < r; ++a) {
      const Track& t = tracks_[rows[a]];
      cv::Rect2f predicted = t.filter.Box();
      for (int b = 0; b < c; ++b) {
        const cv::Rect2f& d = detections[cols[b]];
        double iou = IoU(predicted, d);
        double look = AppearanceDistance(t.histogram, det_hist[cols[b]]);
        bool gate =
            (iou >= options_.min_iou || t.filter.Mahalanobis2(d) <= options_.max_mahalanobis2) &&
            look <= options_.max_appearance_distance;
        double w = t.histogram.empty() ? 0 : options_.appearance_weight;
        cost[static_cast<std::size_t>(a) * c + b] =
            gate ? (1 - w) * (1.0 - iou) + w * look : forbidden;
      }
    }
    std::vector<int> match = SolveAssignment(cost, r, c);
    for (int a = 0; a < r; ++a) {
      if (match[a] < 0 || cost[static_cast<std::size_t>(a) * c + match[a]] >= forbidden) continue;
      track_detection[rows[a]] = cols[match[a]];
      (*used)[cols[match[a]]] = 1;
    }
  }
  return track_detection;
}

void Tracker::Absorb(Track* t, const cv::Rect2f& detection, const cv::Mat& histogram) {
  t->filter.Update(detection);
  if (!histogram.empty()) {
    if (t->histogram.empty()) {
      t->histogram = histogram.clone();
    } else {
      cv::addWeighted(t->histogram, 1 - options_.appearance_learning, histogram,
                      options_.appearance_learning, 0, t->histogram);
    }
  }
  ++t->hits;
  t->misses = 0;
  t->flow_run = 0;
  if (t->standing) ++stats_.standing_resumed;
  t->standing = false;
  t->standing_frames = 0;
  t->recent.push_back(Centre(detection));
  if (static_cast<int>(t->recent.size()) > options_.standing_window) {
    t->recent.erase(t->recent.begin());
  }
}

bool Tracker::Advance(Track* t, int d, const std::vector<cv::Rect2f>& detections,
                      const std::vector<cv::Mat>& det_hist, const cv::Mat& frame,
                      std::vector<TrackOutput>* out) {
  bool updated = false;
  if (d >= 0) {
    Absorb(t, detections[d], det_hist[static_cast<std::size_t>(d)]);
    updated = true;
  } else if (t->id == 0) {
    return false;  // a tentative track ends at its first miss
  } else if (t->standing) {
    if (++t->standing_frames > options_.max_standing_frames) {
      ++stats_.tracks_ended;
      return false;
    }
    out->push_back({t->id, t->last_box, {0, 0}, -1, true});
    return true;
  } else if (t->misses == 0 && IsStill(*t)) {
    // Still, and now undetected: absorbed into the background, not gone. Hold it where it
    // stood, with a fresh filter (zero velocity, the birth covariance) to take it up again.
    t->standing = true;
    t->standing_frames = 1;
    t->filter = KalmanBox(t->last_box, options_.kalman);
    t->recent.clear();
    ++stats_.standing_started;
    out->push_back({t->id, t->last_box, {0, 0}, -1, true});
    return true;
  } else if (FlowStep(t, grey_)) {
    ++t->flow_run;
    t->misses = 0;
    updated = true;
  } else {
    ++t->misses;
  }
  cv::Point2f c = Centre(t->filter.Box());
  // The frame's size, when there is a frame, tells when a target has left the image.
  bool outside =
      frame.empty() ? false : (c.x < 0 || c.y < 0 || c.x >= frame.cols || c.y >= frame.rows);
  if (t->id != 0 && (t->misses > options_.max_coast_frames ||
                     t->flow_run > options_.max_flow_frames || outside)) {
    ++stats_.tracks_ended;
    return false;
  }
  if (t->id == 0 && t->hits >= options_.min_hits) {
    t->id = next_id_++;
    ++stats_.tracks_started;
  }
  if (updated) t->last_box = t->filter.Box();
  if (updated && t->id != 0) {
    out->push_back({t->id, t->last_box, t->filter.Velocity(), d});
  } else if (t->id != 0 && t->misses <= options_.report_coasting_frames) {
    out->push_back({t->id, t->filter.Box(), t->filter.Velocity(), -1, false, true});
  }
  return true;
}

// Unmatched detections start tentative tracks, unless they are a fragment of a tracked body.
void Tracker::StartTracks(const std::vector<cv::Rect2f>& detections,
                          const std::vector<cv::Mat>& det_hist, const std::vector<char>& used,
                          std::vector<TrackOutput>* out) {
  for (int j = 0; j < static_cast<int>(detections.size()); ++j) {
    if (used[j]) continue;
    const cv::Rect2f& det = detections[j];
    bool fragment = false;
    for (const TrackOutput& o : *out) {
      if (o.detection >= 0 && (det & o.box_px).area() >= options_.split_overlap * det.area()) {
        fragment = true;
        break;
      }
    }
    if (fragment) {
      ++stats_.split_fragments;
      continue;
    }
    Track t{KalmanBox(det, options_.kalman),
            det,
            0,
            0,
            0,
            0,
            cv::Mat(),
            {Centre(det)},
            false,
            0,
            Centre(det)};
    if (!det_hist[static_cast<std::size_t>(j)].empty())
      t.histogram = det_hist[static_cast<std::size_t>(j)].clone();
    t.hits = 1;
    if (options_.min_hits <= 1) {
      t.id = next_id_++;
      ++stats_.tracks_started;
      out->push_back({t.id, det, {0, 0}, j});
    }
    tracks_.push_back(std::move(t));
  }
}

std::vector<TrackOutput> Tracker::Update(const std::vector<cv::Rect2f>& detections,
                                         const cv::Mat& frame) {
  PrepareFrame(frame);
  const bool colour = !frame.empty() && frame.channels() == 3;
  std::vector<cv::Mat> det_hist(detections.size());
  if (colour && options_.appearance_weight > 0) {
    for (std::size_t j = 0; j < detections.size(); ++j)
      det_hist[j] = Histogram(frame, detections[j]);
  }
  std::vector<char> used(detections.size(), 0);
  const std::vector<int> track_detection = Associate(detections, det_hist, &used);

  std::vector<TrackOutput> out;
  std::vector<Track> kept;
  kept.reserve(tracks_.size());
  for (std::size_t i = 0; i < tracks_.size(); ++i) {
    Track& t = tracks_[i];
    if (Advance(&t, track_detection[i], detections, det_hist, frame, &out)) {
      kept.push_back(std::move(t));
    }
  }
  tracks_ = std::move(kept);
  StartTracks(detections, det_hist, used, &out);
  if (!grey_.empty()) grey_.copyTo(previous_grey_);
  return out;
}

// ---- Update(TrackerInput): scored, classified detections (see tracker.hpp). ----

bool Tracker::PersonSized(const cv::Rect2f& box, ObjectClass cls, float* expected) const {
  *expected = 0;
  if (!expected_height_px_ || (cls != ObjectClass::kPerson && cls != ObjectClass::kUnknown)) {
    return true;
  }
  // The foot of a box is its bottom centre (a CNN's box has no mask to take a foot from).
  const float e = expected_height_px_(cv::Point2f(box.x + box.width / 2, box.y + box.height));
  if (!(e > 1) || !std::isfinite(e)) return true;  // no usable expectation there
  *expected = e;
  const double ratio = box.height / e;
  return ratio <= options_.size_tolerance && ratio * options_.size_tolerance >= 1;
}

void Tracker::Candidates(const TrackerInput& input, const cv::Mat& frame,
                         std::vector<Candidate>* high, std::vector<Candidate>* low) {
  const bool colour = !frame.empty() && frame.channels() == 3 && options_.appearance_weight > 0;
  float expected = 0;
  if (input.detected) {
    for (std::size_t j = 0; j < input.detections.size(); ++j) {
      const detect::Detection& d = input.detections[j];
      if (!(d.score >= options_.low_score) || d.box_px.width <= 0 || d.box_px.height <= 0) continue;
      if (!PersonSized(d.box_px, d.cls, &expected)) {
        ++stats_.size_rejected;
        continue;
      }
      Candidate c{d.box_px, d.score, d.cls, static_cast<int>(j), -1, cv::Mat()};
      if (d.score >= options_.high_score) {
        if (colour) c.histogram = Histogram(frame, d.box_px);
        high->push_back(std::move(c));
      } else {
        low->push_back(std::move(c));
      }
    }
  }
  for (std::size_t k = 0; k < input.continuation.size(); ++k) {
    const detect::Detection& d = input.continuation[k];
    if (d.box_px.width <= 0 || d.box_px.height <= 0) continue;
    if (!PersonSized(d.box_px, d.cls, &expected)) {
      ++stats_.size_rejected;
      continue;
    }
    // A blob of one person's height but several persons' width: people side by side, whom the
    // background model merged. Cut it into that many equal columns.
    int parts = 1;
    if (expected > 0) {
      parts = static_cast<int>(std::lround(d.box_px.width / (options_.person_aspect * expected)));
      parts = std::clamp(parts, 1, 8);
    }
    if (parts > 1) ++stats_.blobs_split;
    const float w = d.box_px.width / static_cast<float>(parts);
    for (int p = 0; p < parts; ++p) {
      cv::Rect2f box(d.box_px.x + static_cast<float>(p) * w, d.box_px.y, w, d.box_px.height);
      low->push_back({box, d.score, d.cls, -1, static_cast<int>(k), cv::Mat()});
    }
  }
}

void Tracker::MatchStage(const std::vector<int>& rows, const std::vector<Candidate>& candidates,
                         bool appearance, double min_iou, std::vector<int>* track_match,
                         std::vector<char>* used) const {
  std::vector<int> cols;
  for (int j = 0; j < static_cast<int>(candidates.size()); ++j) {
    if (!(*used)[static_cast<std::size_t>(j)]) cols.push_back(j);
  }
  if (rows.empty() || cols.empty()) return;
  const int r = static_cast<int>(rows.size());
  const int c = static_cast<int>(cols.size());
  const double forbidden = 2.0 * (r + c + 1);
  std::vector<double> cost(static_cast<std::size_t>(r) * c, forbidden);
  for (int a = 0; a < r; ++a) {
    const Track& t = tracks_[static_cast<std::size_t>(rows[a])];
    const cv::Rect2f predicted = t.filter.Box();
    for (int b = 0; b < c; ++b) {
      const Candidate& d = candidates[static_cast<std::size_t>(cols[b])];
      const double iou = IoU(predicted, d.box);
      double& cell = cost[static_cast<std::size_t>(a) * c + b];
      if (!appearance) {
        if (iou >= min_iou) cell = 1.0 - iou;
        continue;
      }
      const double look = AppearanceDistance(t.histogram, d.histogram);
      const bool gate =
          (iou >= min_iou || t.filter.Mahalanobis2(d.box) <= options_.max_mahalanobis2) &&
          look <= options_.max_appearance_distance;
      const double w = t.histogram.empty() || d.histogram.empty() ? 0 : options_.appearance_weight;
      if (gate) cell = (1 - w) * (1.0 - iou) + w * look;
    }
  }
  const std::vector<int> match = SolveAssignment(cost, r, c);
  for (int a = 0; a < r; ++a) {
    if (match[a] < 0 || cost[static_cast<std::size_t>(a) * c + match[a]] >= forbidden) continue;
    (*track_match)[static_cast<std::size_t>(rows[a])] = cols[match[a]];
    (*used)[static_cast<std::size_t>(cols[match[a]])] = 1;
  }
}

void Tracker::Vote(Track* t, const Candidate& c) {
  if (c.cls == ObjectClass::kUnknown) return;
  t->votes[static_cast<std::size_t>(c.cls)] += std::max(c.score, 1e-3f);
  // The current class wins ties, so that it does not flicker.
  float best = t->cls == ObjectClass::kUnknown ? 0 : t->votes[static_cast<std::size_t>(t->cls)];
  for (int k = 1; k < kObjectClassCount; ++k) {
    if (t->votes[static_cast<std::size_t>(k)] > best) {
      best = t->votes[static_cast<std::size_t>(k)];
      t->cls = static_cast<ObjectClass>(k);
    }
  }
}

void Tracker::AbsorbCandidate(Track* t, const Candidate& c) {
  Absorb(t, c.box, c.histogram);
  t->last_box = t->filter.Box();
  t->since_update = 0;
  if (c.detection >= 0 && c.score >= options_.high_score) t->since_high = 0;
  Vote(t, c);
}

std::vector<TrackOutput> Tracker::Update(const TrackerInput& input, const cv::Mat& frame) {
  PrepareFrame(frame);
  std::vector<Candidate> high;
  std::vector<Candidate> low;  // low-score detections, then continuation boxes
  Candidates(input, frame, &high, &low);

  const std::size_t n = tracks_.size();
  std::vector<int> high_of(n, -1);
  std::vector<int> low_of(n, -1);
  std::vector<char> high_used(high.size(), 0);
  std::vector<char> low_used(low.size(), 0);
  std::vector<int> confirmed;
  std::vector<int> tracked;  // confirmed and matched at the last detector run
  std::vector<int> tentative;
  for (int i = 0; i < static_cast<int>(n); ++i) {
    const Track& t = tracks_[static_cast<std::size_t>(i)];
    if (t.id == 0) {
      tentative.push_back(i);
      continue;
    }
    confirmed.push_back(i);
    if (t.misses == 0) tracked.push_back(i);
  }
  if (input.detected) {
    MatchStage(confirmed, high, true, options_.min_iou, &high_of, &high_used);
    std::vector<int> rest;
    for (int i : tracked) {
      if (high_of[static_cast<std::size_t>(i)] < 0) rest.push_back(i);
    }
    MatchStage(rest, low, false, options_.second_iou, &low_of, &low_used);
    MatchStage(tentative, high, true, options_.min_iou, &high_of, &high_used);
  } else {
    MatchStage(tracked, low, false, options_.second_iou, &low_of, &low_used);
  }

  std::vector<TrackOutput> out;
  std::vector<Track> kept;
  kept.reserve(n + high.size());
  for (std::size_t i = 0; i < n; ++i) {
    Track& t = tracks_[i];
    const Candidate* c = high_of[i] >= 0  ? &high[static_cast<std::size_t>(high_of[i])]
                         : low_of[i] >= 0 ? &low[static_cast<std::size_t>(low_of[i])]
                                          : nullptr;
    if (c != nullptr) {
      if (t.id != 0 && t.misses > 0) ++stats_.lost_resumed;
      if (c->continuation >= 0) {
        ++stats_.continuation_updates;
      } else if (low_of[i] >= 0) {
        ++stats_.low_score_updates;
      }
      AbsorbCandidate(&t, *c);
    } else {
      ++t.since_update;
      if (input.detected) ++t.misses;
    }
    // Low-score and continuation boxes carry a track, within the lost buffer only: left on its
    // own, such a box is as likely clutter (a static object the detector half believes in).
    if (c == nullptr || c->detection < 0 || c->score < options_.high_score) ++t.since_high;
    if (t.id == 0 && input.detected) {
      ++t.runs;
      // Confirmed by min_hits matches within confirm_window runs; ended once it cannot be.
      if (t.hits >= options_.min_hits) {
        t.id = next_id_++;
        ++stats_.tracks_started;
      } else if (options_.min_hits - t.hits >
                 std::max(options_.confirm_window, options_.min_hits) - t.runs) {
        continue;
      }
    }
    const cv::Point2f centre = Centre(t.filter.Box());
    const bool outside = !frame.empty() && (centre.x < 0 || centre.y < 0 ||
                                            centre.x >= frame.cols || centre.y >= frame.rows);
    if (t.since_high > options_.max_lost_frames || outside) {
      if (t.id != 0) ++stats_.tracks_ended;
      continue;
    }
    if (t.id != 0) {
      if (c != nullptr) {
        out.push_back({t.id, t.last_box, t.filter.Velocity(), c->detection, false, false, t.cls,
                       c->continuation});
      } else if (t.since_update <= options_.report_coasting_frames ||
                 (!input.detected && options_.report_skipped && t.misses == 0)) {
        out.push_back({t.id, t.filter.Box(), t.filter.Velocity(), -1, false, true, t.cls, -1});
      }
    }
    kept.push_back(std::move(t));
  }
  tracks_ = std::move(kept);

  // Unmatched high-score boxes start tracks; continuation and low-score boxes never do.
  for (std::size_t j = 0; j < high.size() && input.detected; ++j) {
    const Candidate& c = high[j];
    if (high_used[j] || c.score < options_.new_track_score) continue;
    Track t{KalmanBox(c.box, options_.kalman),
            c.box,
            0,
            1,
            0,
            0,
            c.histogram.clone(),
            {Centre(c.box)},
            false,
            0,
            Centre(c.box)};
    t.runs = 1;
    Vote(&t, c);
    if (options_.min_hits <= 1) {
      t.id = next_id_++;
      ++stats_.tracks_started;
      out.push_back({t.id, c.box, {0, 0}, c.detection, false, false, t.cls, -1});
    }
    tracks_.push_back(std::move(t));
  }
  if (!grey_.empty()) grey_.copyTo(previous_grey_);
  return out;
}

}  // namespace campos::engine::track
