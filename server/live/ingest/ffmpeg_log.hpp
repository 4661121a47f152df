// FFmpeg's own log (av_log), which OpenCV's FFmpeg backend leaves to FFmpeg's default printing
// on stderr, turned into the server's JSON lines (server/log.hpp):
//   {"ts":...,"level":"error","event":"ffmpeg","component":"tcp","message":"Connection to
//    tcp://127.0.0.1:1?timeout=0 failed: Connection refused","camera":3,"name":"gate"}
// - Levels: FFmpeg's panic, fatal and error are "error"; warning is "warn"; info is "debug";
//   verbose, debug and trace are dropped unformatted (FFmpeg calls the callback for every level:
//   the level OpenCV sets, AV_LOG_ERROR, only filters FFmpeg's default printing).
// - The camera: FFmpeg passes no context of ours, but it logs on the thread that calls it, and a
//   camera's capture thread opens and reads its stream under a ScopedLogCamera, so those lines
//   carry the camera. Lines FFmpeg logs on its own threads (its decoders' frame threads) carry
//   none.
// - Repeats: a line whose text, digits aside, was logged on the same thread within the last
//   kFfmpegRepeatWindowS (SetFfmpegRepeatWindow) is not written again; the next one written after
//   the window says how many were left out ("repeated": N).
// - Passwords in URLs ("rtsp://user:pass@") are masked, and on a thread with a
//   ScopedFfmpegSecret its URL's password is scrubbed wherever it appears (api::ScrubSecrets).
// - A line split over several calls (FFmpeg builds some from pieces) is written once complete.
// Lines at warning or worse are also handed to the thread's FfmpegLineCapture, if any, so that a
// failed open or read can say why (stream_failure.hpp).
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "server/log.hpp"

namespace campos::server::ingest {

inline constexpr double kFfmpegRepeatWindowS = 10;

// Installs the callback (av_log_set_callback), once per process; later calls do nothing.
// Thread-safe. OpenCV's OPENCV_FFMPEG_DEBUG or OPENCV_FFMPEG_LOGLEVEL environment variables make
// OpenCV install its own printing callback instead, at each open: set them only to debug FFmpeg.
void InstallFfmpegLog();

// Where the lines go from now on: `logger`, or, when null (the default, as in the offline
// commands), FFmpeg's own printing on stderr. `logger` must stay alive until this is called
// again with another one or null. Thread-safe.
void SetFfmpegLogger(const Logger* logger);

// The repeat window, seconds (default kFfmpegRepeatWindowS). Thread-safe.
void SetFfmpegRepeatWindow(double seconds);

// While one lives, the FFmpeg lines of warning level or worse logged on its thread (the first
// kMaxLines, prefix removed, passwords masked) are kept here as well. Nests (the innermost takes
// them). Not thread-safe: create, read and destroy it on one thread.
class FfmpegLineCapture {
 public:
  static constexpr std::size_t kMaxLines = 16;

  FfmpegLineCapture();
  ~FfmpegLineCapture();
  FfmpegLineCapture(const FfmpegLineCapture&) = delete;
  FfmpegLineCapture& operator=(const FfmpegLineCapture&) = delete;

  const std::vector<std::string>& lines() const { return lines_; }
  void Add(std::string line);  // used by the callback

 private:
  FfmpegLineCapture* previous_;
  std::vector<std::string> lines_;
};

// While one lives, the FFmpeg lines logged on its thread (written and captured) are scrubbed of
// `url`'s password (api::ScrubSecrets): a camera's capture thread opens its stream under one.
// Nests (the innermost counts). Not thread-safe: create and destroy it on one thread.
class ScopedFfmpegSecret {
 public:
  explicit ScopedFfmpegSecret(std::string url);
  ~ScopedFfmpegSecret();
  ScopedFfmpegSecret(const ScopedFfmpegSecret&) = delete;
  ScopedFfmpegSecret& operator=(const ScopedFfmpegSecret&) = delete;

  const std::string& url() const { return url_; }

 private:
  const ScopedFfmpegSecret* previous_;
  const std::string url_;
};

// An FFmpeg line as written: every URL's password masked, and the calling thread's
// ScopedFfmpegSecret's (if any) scrubbed.
std::string ScrubFfmpegLine(std::string_view line);

}  // namespace campos::server::ingest
