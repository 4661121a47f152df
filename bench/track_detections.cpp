// The image tracker on given detections, as the `cnn` and `hybrid` kinds feed it: reads a MOT
// detection file (frame,-1,left,top,width,height,score,...), keeps the boxes of every K-th frame
// only (the other frames are skipped: detected = false), optionally adds motion boxes from a
// second file as continuation, runs engine::track::Tracker over the video's frames (for the
// appearance) and writes MOT tracks (frame,id,left,top,width,height,conf,-1,-1,-1), to be scored
// by `campos eval mot`. With --legacy it runs the motion path (Update(boxes)) on the same boxes,
// as today's `campos track --detections` does: the "before" rows.
//
//   track_detections --det FILE --video FILE --out FILE [--every K] [--motion FILE]
//                    [--calib TSAI.xml] [--frames N] [--legacy] [--min-score S] [--set KEY=VALUE]
// KEY: high, low, new, second_iou, min_iou, min_hits, window, lost, appearance, coast,
// mahalanobis2, max_look, kalman_measurement, kalman_position, kalman_velocity, report_skipped,
// size_tolerance, aspect. Prints the tracker's counters on stderr.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>

#include "bench/detect_common.hpp"
#include "engine/calib/import.hpp"
#include "engine/track/tracker.hpp"

namespace {

using campos::engine::ObjectClass;
using campos::engine::detect::Detection;
namespace track = campos::engine::track;

// MOT rows by frame; every box is a person (PETS) unless `cls` says otherwise.
std::map<long, std::vector<Detection>> ReadDetections(const std::string& path, ObjectClass cls,
                                                      double min_score) {
  std::map<long, std::vector<Detection>> by_frame;
  if (!std::ifstream(path)) {
    std::fprintf(stderr, "track_detections: cannot read %s\n", path.c_str());
    std::exit(2);
  }
  for (const campos::bench::MotRow& r : campos::bench::ReadMotRows(path)) {
    if (r.score < min_score) continue;
    Detection d;
    d.box_px = r.box;
    d.score = static_cast<float>(r.score);
    d.foot_px = {d.box_px.x + d.box_px.width / 2, d.box_px.y + d.box_px.height};
    d.centroid_px = {d.box_px.x + d.box_px.width / 2, d.box_px.y + d.box_px.height / 2};
    d.cls = cls;
    by_frame[r.frame].push_back(d);
  }
  return by_frame;
}

std::string ReadText(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

bool Set(track::TrackerOptions* o, const std::string& kv) {
  const auto eq = kv.find('=');
  if (eq == std::string::npos) return false;
  const std::string k = kv.substr(0, eq);
  const double v = std::stod(kv.substr(eq + 1));
  if (k == "high") {
    o->high_score = v;
  } else if (k == "low") {
    o->low_score = v;
  } else if (k == "new") {
    o->new_track_score = v;
  } else if (k == "second_iou") {
    o->second_iou = v;
  } else if (k == "min_iou") {
    o->min_iou = v;
  } else if (k == "min_hits") {
    o->min_hits = static_cast<int>(v);
  } else if (k == "window") {
    o->confirm_window = static_cast<int>(v);
  } else if (k == "lost") {
    o->max_lost_frames = static_cast<int>(v);
  } else if (k == "appearance") {
    o->appearance_weight = v;
  } else if (k == "coast") {
    o->report_coasting_frames = static_cast<int>(v);
  } else if (k == "report_skipped") {
    o->report_skipped = v != 0;
  } else if (k == "size_tolerance") {
    o->size_tolerance = v;
  } else if (k == "kalman_measurement") {
    o->kalman.measurement_noise = v;
  } else if (k == "kalman_velocity") {
    o->kalman.velocity_noise = v;
  } else if (k == "kalman_position") {
    o->kalman.position_noise = v;
  } else if (k == "mahalanobis2") {
    o->max_mahalanobis2 = v;
  } else if (k == "max_look") {
    o->max_appearance_distance = v;
  } else if (k == "aspect") {
    o->person_aspect = v;
  } else {
    return false;
  }
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  std::string det_path, video_path, out_path, motion_path, calib_path;
  long every = 1;
  long frames_max = 450;
  bool legacy = false;
  double min_score = 0;
  track::TrackerOptions options;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "track_detections: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--det") {
      det_path = next();
    } else if (a == "--video") {
      video_path = next();
    } else if (a == "--out") {
      out_path = next();
    } else if (a == "--motion") {
      motion_path = next();
    } else if (a == "--calib") {
      calib_path = next();
    } else if (a == "--every") {
      every = std::stol(next());
    } else if (a == "--frames") {
      frames_max = std::stol(next());
    } else if (a == "--min-score") {
      min_score = std::stod(next());
    } else if (a == "--legacy") {
      legacy = true;
    } else if (a == "--set") {
      if (!Set(&options, next())) {
        std::fprintf(stderr, "track_detections: bad --set %s\n", argv[i]);
        return 2;
      }
    } else {
      std::fprintf(stderr, "track_detections: unknown argument %s (see the file's header)\n",
                   a.c_str());
      return 2;
    }
  }
  if (det_path.empty() || video_path.empty() || out_path.empty() || every < 1) {
    std::fprintf(stderr, "track_detections: needs --det, --video and --out (see the header)\n");
    return 2;
  }
  std::string error;
  if (!options.IsValid(&error)) {
    std::fprintf(stderr, "track_detections: %s\n", error.c_str());
    return 2;
  }
  const auto detections = ReadDetections(det_path, ObjectClass::kPerson, min_score);
  std::map<long, std::vector<Detection>> motion;
  if (!motion_path.empty()) motion = ReadDetections(motion_path, ObjectClass::kUnknown, 0);

  track::Tracker tracker(options);
  if (!calib_path.empty()) {
    auto calibration = campos::engine::calib::ImportTsaiXml(ReadText(calib_path), calib_path);
    if (!calibration.ok()) {
      std::fprintf(stderr, "track_detections: %s\n", calibration.status().message().c_str());
      return 2;
    }
    // A person 1.75 m tall standing on the ground at the foot: the pixel distance from the foot
    // to the projection of the point 1.75 m above its ground point.
    const campos::engine::calib::CameraModel camera = calibration->camera;
    const double ground = calibration->ground_z_m;
    tracker.SetExpectedHeight([camera, ground](const cv::Point2f& foot) -> float {
      auto on_ground = camera.BackProjectToPlane(Eigen::Vector2d(foot.x, foot.y), ground);
      if (!on_ground.ok()) return 0;
      auto head = camera.Project(*on_ground + Eigen::Vector3d(0, 0, 1.75));
      if (!head.ok()) return 0;
      return static_cast<float>((*head - Eigen::Vector2d(foot.x, foot.y)).norm());
    });
  }

  cv::VideoCapture capture(video_path);
  if (!capture.isOpened()) {
    std::fprintf(stderr, "track_detections: cannot open %s\n", video_path.c_str());
    return 2;
  }
  std::ofstream out(out_path);
  cv::Mat frame;
  char line[160];
  for (long f = 1; f <= frames_max && capture.read(frame) && !frame.empty(); ++f) {
    const bool detected = (f - 1) % every == 0;
    track::TrackerInput input;
    input.detected = detected;
    if (auto it = detections.find(f); detected && it != detections.end()) {
      input.detections = it->second;
    }
    if (auto it = motion.find(f); it != motion.end()) input.continuation = it->second;
    std::vector<track::TrackOutput> tracks;
    if (legacy) {
      std::vector<cv::Rect2f> boxes;
      for (const Detection& d : input.detections) boxes.push_back(d.box_px);
      tracks = tracker.Update(boxes, frame);
    } else {
      tracks = tracker.Update(input, frame);
    }
    for (const auto& t : tracks) {
      const double conf =
          t.detection >= 0 ? input.detections[static_cast<std::size_t>(t.detection)].score : 0.5;
      std::snprintf(line, sizeof line, "%ld,%ld,%.1f,%.1f,%.1f,%.1f,%.3f,-1,-1,-1\n", f, t.id,
                    t.box_px.x, t.box_px.y, t.box_px.width, t.box_px.height, conf);
      out << line;
    }
  }
  const auto& s = tracker.stats();
  std::fprintf(stderr,
               "track_detections: %ld frames, %ld tracks started, %ld ended; %ld low-score and "
               "%ld continuation updates, %ld lost resumed, %ld size-rejected, %ld blobs split\n",
               s.frames, s.tracks_started, s.tracks_ended, s.low_score_updates,
               s.continuation_updates, s.lost_resumed, s.size_rejected, s.blobs_split);
  return out ? 0 : 1;
}
