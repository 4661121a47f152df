// Multi-target tracking in one camera (the paper's section 3.2): a Kalman filter per target
// (kalman_box.hpp), optimal assignment of detections to predicted tracks, pyramidal Lucas-Kanade
// flow on points inside a track's box to carry it through missed or merged detections, and the
// paper's life cycle:
//   tentative --(min_hits consecutive hits)--> confirmed --(no detection and no usable flow for
//   max_coast_frames, flow alone for max_flow_frames, or its centre leaves the image)--> ended.
// A confirmed track that loses its detections after it has been still (the target stopped and
// the background model is absorbing it) becomes *standing* instead of coasting: it keeps its box
// and identity, is reported every frame, and takes up the target again when it walks on, for up
// to max_standing_frames.
// A tentative track ends at its first miss. A detection lying mostly inside a confirmed track's
// box that another detection already explains (one body split in two blobs) starts no track.
// Ids are given at confirmation, from 1, so that output ids are dense. Not thread-safe: one
// Tracker per camera, fed in frame order.
#pragma once

#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "engine/object_class.hpp"
#include "engine/track/kalman_box.hpp"

namespace campos::engine::track {

struct TrackerOptions {
  int min_hits = 3;          // consecutive hits that confirm a track
  int max_coast_frames = 8;  // frames a confirmed track survives with neither detection nor flow
  int report_coasting_frames = 0;  // a coasting track is reported (predicted box) this many frames
  int max_flow_frames = 40;        // frames in a row a track may live on optical flow alone
  double min_iou = 0.2;            // a detection may match a track when IoU >= this ...
  double max_mahalanobis2 = 9.4877;  // ... or its squared Mahalanobis distance is under this
                                     // (chi-square, 4 degrees of freedom, 95%)
  double split_overlap = 0.7;        // share of a spare detection inside a matched confirmed track
  // Off by default: on PETS it has cost more false positives than it saved misses (docs/).
  bool optical_flow = false;  // needs the frames
  // Appearance: a hue-saturation histogram of each track's box, compared by Bhattacharyya
  // distance (0 alike .. 1 unlike). The assignment cost is
  //   (1 - appearance_weight) (1 - IoU) + appearance_weight d_B
  // and a pair with d_B > max_appearance_distance is not matched. It keeps identities apart where
  // targets cross, which position and overlap alone cannot. Needs colour frames.
  double appearance_weight = 0.5;
  double max_appearance_distance = 0.6;
  double appearance_learning = 0.2;  // how fast a track's histogram follows its detections
  // Standing: a track is still when its centre moved less than standing_speed box heights per
  // frame on average over its last standing_window hits.
  // Only a target that came from somewhere stands: a track that has not travelled
  // standing_min_travel box heights from where it began (clutter, a ghost, a swaying branch
  // taken for a target) ends as any other.
  double standing_speed = 0.008;
  int standing_window = 10;
  double standing_min_travel = 1.0;
  int max_standing_frames = 600;  // about a minute at 10 frames/s; 0 turns standing off
  int flow_points = 40;           // features seeded inside the box (never the whole frame)
  int min_flow_points = 6;
  KalmanBoxOptions kalman;

  bool IsValid(std::string* error) const;
};

struct TrackOutput {
  long id = 0;
  cv::Rect2f box_px;
  cv::Point2f velocity_px;  // pixels per frame
  int detection = -1;       // index of the detection that updated it, -1: flow or standing
  bool standing = false;    // stopped: its box is held where the target stood
  bool coasting = false;    // missed this frame: the box is the filter's prediction
  ObjectClass cls = ObjectClass::kUnknown;  // what its detections agree it is
};

struct TrackerStats {
  long frames = 0;
  long tracks_started = 0;  // confirmed
  long tracks_ended = 0;    // confirmed ones
  long flow_updates = 0;
  long split_fragments = 0;   // detections taken as parts of a tracked body
  long standing_started = 0;  // tracks that stopped and were held
  long standing_resumed = 0;  // standing tracks that took up their target again
};

class Tracker {
 public:
  explicit Tracker(const TrackerOptions& options) : options_(options) {}

  // One frame: its detections and the frame itself (BGR for appearance and flow, grey for flow
  // only, or empty for neither). Returns the confirmed tracks this frame updated.
  std::vector<TrackOutput> Update(const std::vector<cv::Rect2f>& detections,
                                  const cv::Mat& frame = cv::Mat());

  const TrackerStats& stats() const { return stats_; }

 private:
  struct Track {
    KalmanBox filter;
    cv::Rect2f last_box;  // the estimate after the last update
    long id = 0;          // 0 while tentative
    int hits = 0;
    int misses = 0;                   // frames in a row with neither detection nor flow
    int flow_run = 0;                 // frames in a row updated by flow alone
    cv::Mat histogram;                // appearance; empty without colour frames
    std::vector<cv::Point2f> recent;  // centres at the last standing_window hits, oldest first
    bool standing = false;
    int standing_frames = 0;
    cv::Point2f origin;  // centre at birth
  };

  bool IsStill(const Track& track) const;

  bool FlowStep(Track* track, const cv::Mat& grey);
  // The stages of Update: grey_ for the flow and the tracks' prediction; the assignment of
  // detections to tracks (marking `used` detections); one track's step, false when it ends; the
  // new tracks from the detections left.
  void PrepareFrame(const cv::Mat& frame);
  std::vector<int> Associate(const std::vector<cv::Rect2f>& detections,
                             const std::vector<cv::Mat>& det_hist, std::vector<char>* used) const;
  void Absorb(Track* t, const cv::Rect2f& detection, const cv::Mat& histogram);
  bool Advance(Track* t, int d, const std::vector<cv::Rect2f>& detections,
               const std::vector<cv::Mat>& det_hist, const cv::Mat& frame,
               std::vector<TrackOutput>* out);
  void StartTracks(const std::vector<cv::Rect2f>& detections, const std::vector<cv::Mat>& det_hist,
                   const std::vector<char>& used, std::vector<TrackOutput>* out);

  TrackerOptions options_;
  TrackerStats stats_;
  std::vector<Track> tracks_;
  cv::Mat previous_grey_;
  cv::Mat grey_;
  long next_id_ = 1;
};

}  // namespace campos::engine::track
