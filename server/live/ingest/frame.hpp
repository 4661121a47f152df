// One frame read from a camera's source, as the capture thread hands it on.
// A plain value: movable, thread-compatible; its image is owned (never a view into a capture
// buffer), so it may outlive the source and cross threads.
#pragma once

#include <chrono>
#include <limits>

#include <opencv2/core.hpp>

namespace campos::server::ingest {

struct Frame {
  cv::Mat image;  // BGR, 8 bits a channel (grey, one channel, for grey sources); owned
  // 0, 1, 2, ... per camera, counting every frame read since the capture started, across
  // reconnects (frames dropped downstream show as gaps).
  long seq = 0;
  // System clock when the frame was read, Unix seconds (for sim:// the frame's scheduled time,
  // frame / fps, so that the cameras of one scene agree exactly).
  double capture_unix_s = 0;
  // The stream's own timestamp in seconds (CAP_PROP_POS_MSEC / 1000) when the source gives one,
  // NaN otherwise. For sim:// the time inside the (looping) scene: (frame mod frame_count) / fps.
  double stream_time_s = std::numeric_limits<double>::quiet_NaN();
  // Steady clock at read, for latency measurement.
  std::chrono::steady_clock::time_point captured;
};

}  // namespace campos::server::ingest
