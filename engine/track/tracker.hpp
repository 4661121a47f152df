// Multi-target tracking in one camera (the paper's section 3.2): a Kalman filter per target
// (kalman_box.hpp), optimal assignment of detections to predicted tracks, and a track life cycle.
// Two ways to feed it; one Tracker takes one of them for its whole life:
//
// 1. Update(boxes, frame): boxes of the motion detector, every frame (the `motion` kind). Pyramidal
// Lucas-Kanade flow on points inside a track's box may carry it through missed or merged
// detections, and the paper's life cycle applies:
//   tentative --(min_hits consecutive hits)--> confirmed --(no detection and no usable flow for
//   max_coast_frames, flow alone for max_flow_frames, or its centre leaves the image)--> ended.
// A confirmed track that loses its detections after it has been still (the target stopped and
// the background model is absorbing it) becomes *standing* instead of coasting: it keeps its box
// and identity, is reported every frame, and takes up the target again when it walks on, for up
// to max_standing_frames.
// A tentative track ends at its first miss. A detection lying mostly inside a confirmed track's
// box that another detection already explains (one body split in two blobs) starts no track.
//
// 2. Update(TrackerInput, frame): scored, classified detections of a CNN, on every frame or only
// on some (the `cnn` and `hybrid` kinds), made for good detections as ByteTrack (Zhang et al.,
// ECCV 2022) is. On a frame the detector ran:
//   stage 1: confirmed tracks, tracked and lost, take the high-score boxes (score >= high_score)
//            on the blended IoU + appearance cost, gated by IoU or Mahalanobis distance;
//   stage 2: the confirmed tracks tracked until now and still unmatched take the low-score boxes
//            (low_score <= score < high_score) and the continuation boxes by IoU alone
//            (>= second_iou): occluded people score low, and their boxes keep identities;
//   stage 3: tentative tracks take the high-score boxes left (gated as in stage 1);
//   a high-score box still left with score >= new_track_score starts a tentative track.
// A tentative track is confirmed by min_hits matches within confirm_window detector runs (its
// birth included), and ends as soon as it can no longer be. A confirmed track the detector
// misses is *lost*: predicted by its filter, reported for report_coasting_frames, and ended
// when no high-score box has updated it for max_lost_frames frames (low-score and continuation
// boxes carry it that long at most: alone, they are as likely a static object the detector half
// believes in) or its centre leaves the image; a high-score box found again on it (stage 1)
// takes it up, identity kept. Stage 2 is ByteTrack's: lost tracks take no low-score box.
// On a frame the detector skipped nothing counts a miss: tentative tracks wait, confirmed ones
// take the continuation boxes (stage 2's rule) or coast on their velocity, and with
// report_skipped are reported all the same, so that every frame has boxes.
// With an expected person height (SetExpectedHeight), a person or unknown box whose height is
// off the expected height at its foot by more than size_tolerance (a factor) is not a person and
// is dropped, and a continuation box of a person's height holding several persons' widths side
// by side is split into that many boxes. A track's class is the score-weighted vote of the
// classified boxes that updated it (unknown boxes do not vote).
//
// Ids are given at confirmation, from 1, so that output ids are dense. Not thread-safe: one
// Tracker per camera, fed in frame order.
#pragma once

#include <array>
#include <functional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "engine/detect/detection.hpp"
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

  // Update(TrackerInput) only; the defaults are ByteTrack's published ones where it has one
  // (MOT17: track_thresh 0.6, new tracks from track_thresh + 0.1, second match IoU 0.5,
  // track_buffer 30).
  double high_score = 0.6;       // boxes scoring at least this are stage 1's and start tracks
  double low_score = 0.1;        // boxes scoring under this are ignored
  double new_track_score = 0.7;  // a box left unmatched starts a track when scoring this
  double second_iou = 0.5;       // stage 2: low-score and continuation boxes by IoU >= this
  int confirm_window = 3;    // min_hits matches within this many detector runs (at least min_hits)
  int max_lost_frames = 30;  // frames a confirmed track lives without a high-score box
  bool report_skipped = true;  // confirmed tracks are reported on frames the detector skipped
  // With an expected height: the factor a person's box height may be off it (2: half to twice),
  // and a person's width as a share of the expected height (for splitting blobs).
  double size_tolerance = 2.0;
  double person_aspect = 0.4;

  bool IsValid(std::string* error) const;
};

struct TrackOutput {
  long id = 0;
  cv::Rect2f box_px;
  cv::Point2f velocity_px;  // pixels per frame
  // Index of the detection that updated it (Update(TrackerInput): in input.detections),
  // -1: flow, standing, coasting or a continuation box.
  int detection = -1;
  bool standing = false;                    // stopped: its box is held where the target stood
  bool coasting = false;                    // missed this frame: the box is the filter's prediction
  ObjectClass cls = ObjectClass::kUnknown;  // what its detections agree it is
  int continuation = -1;                    // index in input.continuation that updated it, or -1
};

// One frame's boxes for Update(TrackerInput).
struct TrackerInput {
  // Boxes that may start, confirm and continue tracks, any score: split by score into
  // ByteTrack's high and low sets (TrackerOptions::high_score, low_score).
  std::vector<detect::Detection> detections;
  // Boxes that may only continue existing tracks, never start one (the motion detector's, class
  // unknown, in the hybrid).
  std::vector<detect::Detection> continuation;
  // The detector of `detections` ran on this frame; false on a frame the CNN skipped: no track
  // counts a miss, tentative tracks wait, confirmed ones coast or follow continuation.
  bool detected = true;
};

struct TrackerStats {
  long frames = 0;
  long tracks_started = 0;  // confirmed
  long tracks_ended = 0;    // confirmed ones
  long flow_updates = 0;
  long split_fragments = 0;   // detections taken as parts of a tracked body
  long standing_started = 0;  // tracks that stopped and were held
  long standing_resumed = 0;  // standing tracks that took up their target again
  // Update(TrackerInput) only:
  long low_score_updates = 0;     // stage 2 matches of low-score boxes
  long continuation_updates = 0;  // matches of continuation boxes
  long lost_resumed = 0;          // lost tracks taken up again by a high-score box
  long size_rejected = 0;         // boxes dropped by the size gate
  long blobs_split = 0;           // continuation boxes split into several persons
};

class Tracker {
 public:
  explicit Tracker(const TrackerOptions& options) : options_(options) {}

  // One frame: its detections and the frame itself (BGR for appearance and flow, grey for flow
  // only, or empty for neither). Returns the confirmed tracks this frame updated.
  std::vector<TrackOutput> Update(const std::vector<cv::Rect2f>& detections,
                                  const cv::Mat& frame = cv::Mat());

  // One frame of scored, classified detections (see the top of this file), with the frame as
  // above (BGR for appearance). Returns the confirmed tracks updated this frame, the lost ones
  // within report_coasting_frames and, on a skipped frame with report_skipped, every confirmed
  // track not lost.
  std::vector<TrackOutput> Update(const TrackerInput& input, const cv::Mat& frame = cv::Mat());

  // Expected height in pixels of a standing person whose foot is at `foot_px`, known once the
  // camera is calibrated (an empty function: unknown, no size gate). Used to gate boxes and to
  // split motion blobs that hold several people side by side (Update(TrackerInput) only).
  void SetExpectedHeight(std::function<float(const cv::Point2f& foot_px)> expected_height_px) {
    expected_height_px_ = std::move(expected_height_px);
  }

  const TrackerStats& stats() const { return stats_; }

 private:
  struct Track {
    KalmanBox filter;
    cv::Rect2f last_box;  // the estimate after the last update
    long id = 0;          // 0 while tentative
    int hits = 0;
    int misses = 0;     // frames in a row with neither detection nor flow (Update(TrackerInput):
                        // detector runs in a row with no box)
    int flow_run = 0;   // frames in a row updated by flow alone
    cv::Mat histogram;  // appearance; empty without colour frames
    std::vector<cv::Point2f> recent;  // centres at the last standing_window hits, oldest first
    bool standing = false;
    int standing_frames = 0;
    cv::Point2f origin;  // centre at birth
    // Update(TrackerInput) only:
    int runs = 0;          // detector runs since birth, birth included (while tentative)
    int since_update = 0;  // frames since a box last updated it
    int since_high = 0;    // frames since a high-score box last updated it
    std::array<float, kObjectClassCount> votes{};  // score-weighted, by class
    ObjectClass cls = ObjectClass::kUnknown;
  };

  // A box of Update(TrackerInput) as the stages see it.
  struct Candidate {
    cv::Rect2f box;
    float score = 0;
    ObjectClass cls = ObjectClass::kUnknown;
    int detection = -1;     // index in input.detections, or -1
    int continuation = -1;  // index in input.continuation, or -1
    cv::Mat histogram;      // high-score boxes only; empty without colour frames
  };
  // Matches tracks_[rows] to candidates[cols] not yet used by the optimal assignment; appearance
  // true: stage 1's cost and gate, false: IoU >= min_iou alone. Sets track_match and used.
  void MatchStage(const std::vector<int>& rows, const std::vector<Candidate>& candidates,
                  bool appearance, double min_iou, std::vector<int>* track_match,
                  std::vector<char>* used) const;
  // The boxes of `input` by set (high, low, continuation), after the size gate and the split.
  void Candidates(const TrackerInput& input, const cv::Mat& frame, std::vector<Candidate>* high,
                  std::vector<Candidate>* low);
  bool PersonSized(const cv::Rect2f& box, ObjectClass cls, float* expected) const;
  // Absorb, plus the class vote (a box's score; unknown boxes do not vote).
  void AbsorbCandidate(Track* t, const Candidate& c);
  static void Vote(Track* t, const Candidate& c);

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
  std::function<float(const cv::Point2f&)> expected_height_px_;
};

}  // namespace campos::engine::track
