// The inputs and outputs shared by the offline commands (detect, track): opening a video or
// image sequence, and the rows' destination (a file or standard output).
#pragma once

#include <fstream>
#include <iostream>
#include <string>

#include <opencv2/videoio.hpp>

#include "engine/status.hpp"

namespace campos::server::cli {

// Opens a file (optionally file://) with FFmpeg, or an image sequence ("frames/%06d.png") with
// OpenCV's image reader. The backend is named: without one OpenCV probes GStreamer first, which is
// slower to fail and leaks inside its plugins when the file is missing.
engine::Status OpenVideo(const std::string& video, cv::VideoCapture* capture);

// The frames to expect, for the progress bar: the container's count, capped by max_frames (> 0).
long ExpectedFrames(cv::VideoCapture& capture, long max_frames);

// Standard output, or a file when a path is given.
class RowOutput {
 public:
  engine::Status Open(const std::string& path);
  std::ostream& stream() { return file_.is_open() ? file_ : std::cout; }

 private:
  std::ofstream file_;
};

// The video in, the rows out and the frames to expect: what every offline command opens first.
struct OfflineRun {
  cv::VideoCapture capture;
  RowOutput output;
  long expected_frames = 0;
  // The stream's time of frame k (from 0), as the live service times frames (the hybrid's CNN
  // schedule follows it): k / fps, the container's rate, or 10 fps when it gives none.
  double fps = 10;
  double TimeOf(long k) const { return static_cast<double>(k) / fps; }
};
engine::Status OpenOfflineRun(const std::string& video, const std::string& out_path,
                              long max_frames, OfflineRun* run);

}  // namespace campos::server::cli
