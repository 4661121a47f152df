// One camera's capture: a thread that opens the camera's source, reads it frame by frame and
// hands each frame on, reconnecting with exponential backoff when the stream fails or stalls.
// One CameraCapture per camera; one camera's failure never touches another's.
//
// States (api::CameraState):
//   connecting    from Start until the first frame
//   streaming     frames arrive
//   stalled       the source is open but gave no frame for stall_timeout_s; the capture closes it
//                 (as soon as the blocked read returns, at worst after the read timeout) and
//                 reconnects
//   reconnecting  waiting to reopen after a failure; the error says why and when the next try is.
//                 The wait starts at backoff_initial_s and doubles up to backoff_max_s; a frame
//                 read resets it
//   failed        permanent, the thread has ended: a URL that cannot be parsed or a scene file
//                 that is not valid (InvalidArgument), or a file or image sequence that does not
//                 loop and ended (error "end of file after N frames"). Sims and looping files never
//                 end. Restarting the camera means a new CameraCapture.
//   (disabled is the live service's, never set here)
//
// Threads: Start runs a capture thread (opens, reads, calls the sinks) and a watchdog thread
// (notices stalls). The sinks are called on those threads, one call at a time and in the order
// of the changes; they must return quickly and must not call Stop. Stop, Snapshot and the
// destructor are thread-safe.
//
// Credentials: the source is opened with the URL as given; whatever the capture says of it (the
// errors it hands the state sink and keeps, its log lines, FFmpeg's lines on its thread) has the
// URL's password scrubbed (api::ScrubSecrets), since FFmpeg and OpenCV may echo the URL.
#pragma once

#include <array>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <thread>

#include "api/live_view.hpp"
#include "engine/status.hpp"
#include "engine/thread_annotations.hpp"
#include "server/live/ingest/frame.hpp"
#include "server/live/ingest/frame_source.hpp"
#include "server/live/ingest/stream_failure.hpp"
#include "server/log.hpp"

namespace campos::server::ingest {

struct CaptureOptions {
  double backoff_initial_s = 0.5;  // the first wait before reopening after a failure, seconds
  // The wait doubles up to this. Short, so that a camera is back within seconds of its stream's
  // return however long it was gone (issue 11: within 5 s); a retry is one failed connect.
  double backoff_max_s = 3;
  double stall_timeout_s = 5;  // an open source that gives no frame this long has stalled
  SourceOptions source;        // open and read timeouts

  // backoff_initial_s in (0, 600], backoff_max_s in [backoff_initial_s, 3600],
  // stall_timeout_s in (0, 600], and `source` valid.
  bool IsValid(std::string* error) const;
};

struct CaptureSnapshot {
  api::CameraState state = api::CameraState::kConnecting;
  std::string last_error;     // the last failure in words; empty when none yet. Kept while
                              // streaming again, for diagnosis
  std::int64_t since_ms = 0;  // Unix ms: when it entered `state`
  long frames_in = 0;         // frames read since Start, across reconnects
  long reconnects = 0;        // reopen attempts after a failure or stall
  double fps_in = 0;          // frames read per second over the last ~5 s; 0 when none
  int width = 0;              // of the last frame; 0 before the first
  int height = 0;
  std::int64_t last_frame_ms = 0;  // Unix ms of the last frame read; 0: none
  // The class of last_error (stream_failure.hpp); nothing while last_error is empty.
  std::optional<StreamFailure> failure;
  // Failures since Start by class (index: the enum's value): each failed open or read that made
  // the capture reconnect or fail, and each stall (timeout).
  std::array<long, kStreamFailureCount> failures{};
};

// Makes the source of a URL (a seam: tests pass a fake). InvalidArgument is permanent (the
// capture fails); any other error is retried with backoff.
using SourceFactory = std::function<engine::Result<std::unique_ptr<FrameSource>>(
    const std::string& url, const SourceOptions& options)>;

// The default factory: ParseSourceUrl, then MakeFrameSource.
engine::Result<std::unique_ptr<FrameSource>> MakeFrameSourceForUrl(const std::string& url,
                                                                   const SourceOptions& options);

class CameraCapture {
 public:
  // Called on the capture thread for each frame; Frame::seq is the capture's count (0, 1, ...).
  using FrameSink = std::function<void(Frame&&)>;
  // Called on each change of state (and of the error while reconnecting), on the capture or the
  // watchdog thread; `error` is empty for connecting and streaming, and scrubbed of the URL's
  // password.
  using StateSink = std::function<void(api::CameraState, const std::string& error)>;

  // `options` must be valid (see IsValid; invalid ones make the capture fail at Start with the
  // reason). `logger` may be null and must outlive the capture. `factory` empty: the default.
  // `camera`: who the capture's threads log as (ScopedLogCamera), so that its lines and FFmpeg's
  // carry the camera's id and name; id 0 leaves them unattributed.
  CameraCapture(std::string url, CaptureOptions options, FrameSink on_frame, StateSink on_state,
                const Logger* logger, SourceFactory factory = {}, LogCamera camera = {});
  ~CameraCapture();  // Stop()

  CameraCapture(const CameraCapture&) = delete;
  CameraCapture& operator=(const CameraCapture&) = delete;

  // Starts the threads; once (later calls do nothing).
  void Start() EXCLUDES(stop_mutex_);
  // Ends the threads and closes the source. Thread-safe, idempotent. Returns once a read in
  // progress returns (at worst after the read timeout; waits between tries are cut short).
  void Stop() EXCLUDES(stop_mutex_, mutex_);
  CaptureSnapshot Snapshot() const EXCLUDES(mutex_);  // thread-safe

 private:
  void Run();
  void Watch();
  // Reads `source` until it fails, stalls or Stop; returns the reason to reconnect (and its class
  // in `*failure`), or nothing when the capture is over (stopped, or failed for good). Each frame
  // resets `*backoff_s`.
  std::optional<std::string> ReadUntilFailure(FrameSource* source, double* backoff_s,
                                              StreamFailure* failure);
  // Counts a reconnect, says why and when, and waits; false when stopped meanwhile.
  bool Backoff(const std::string& reason, StreamFailure failure, double* backoff_s);
  void SetState(api::CameraState state, const std::string& error) EXCLUDES(sink_mutex_, mutex_);
  void Fail(const std::string& error, StreamFailure failure);
  // Counts a failure of `failure`'s class and makes it the class of the error to come.
  void CountFailure(StreamFailure failure) EXCLUDES(mutex_);
  bool stopping() const EXCLUDES(mutex_);
  // Logs `fields` (an object) with the masked URL; its text values scrubbed.
  void Log(LogLevel level, std::string_view event, nlohmann::json fields) const;

  const std::string url_;  // credentials included: for opening the source only
  const std::string masked_url_;
  const CaptureOptions options_;
  const FrameSink on_frame_;
  const StateSink on_state_;
  const Logger* const logger_;
  const SourceFactory factory_;
  const LogCamera camera_;

  Mutex stop_mutex_;  // serialises Start and Stop
  bool started_ GUARDED_BY(stop_mutex_) = false;
  std::thread capture_thread_;
  std::thread watchdog_thread_;

  // Held while a state changes and its sink runs, so that sinks see changes one at a time and in
  // order. Taken before mutex_, never after.
  Mutex sink_mutex_ ACQUIRED_BEFORE(mutex_);

  mutable Mutex mutex_;
  CondVar wake_;  // Stop, for the backoff wait and the watchdog
  bool stop_ GUARDED_BY(mutex_) = false;
  api::CameraState state_ GUARDED_BY(mutex_) = api::CameraState::kConnecting;
  std::string last_error_ GUARDED_BY(mutex_);
  std::int64_t since_ms_ GUARDED_BY(mutex_) = 0;
  long frames_in_ GUARDED_BY(mutex_) = 0;
  long reconnects_ GUARDED_BY(mutex_) = 0;
  int width_ GUARDED_BY(mutex_) = 0;
  int height_ GUARDED_BY(mutex_) = 0;
  std::int64_t last_frame_ms_ GUARDED_BY(mutex_) = 0;
  std::optional<StreamFailure> failure_ GUARDED_BY(mutex_);
  std::array<long, kStreamFailureCount> failures_ GUARDED_BY(mutex_){};
  // The steady times of the frames of the last ~5 s, oldest first.
  std::deque<std::chrono::steady_clock::time_point> recent_frames_ GUARDED_BY(mutex_);
  // The source is open; the last frame or the open, whichever is later; the watchdog saw a stall.
  bool open_ GUARDED_BY(mutex_) = false;
  std::chrono::steady_clock::time_point last_activity_ GUARDED_BY(mutex_);
  bool stalled_ GUARDED_BY(mutex_) = false;
};

}  // namespace campos::server::ingest
