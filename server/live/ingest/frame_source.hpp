// Where a camera's frames come from: one FrameSource per open stream, made from a SourceSpec by
// MakeFrameSource. OpenCV's FFmpeg backend reads RTSP, HTTP MJPEG and files; V4L2 reads devices;
// CAP_IMAGES reads image sequences; sim:// renders the simulator (engine::sim::LiveScene).
//
// FFmpeg's lines during an open or a read (ffmpeg_log.hpp, installed by MakeFrameSource) say why
// it failed: the error message quotes the line that decided, and failure() gives its class.
//
// FFmpeg options: RTSP goes over TCP, and stream probing is cut to 0.2 s (an open takes 0.3 s
// instead of 1.2 s). OpenCV takes those only from the process-wide environment variable
// OPENCV_FFMPEG_CAPTURE_OPTIONS, so PrepareFfmpegEnvironment() sets it to
// "rtsp_transport;tcp|analyzeduration;200000" (unless the operator set it already). setenv is not
// safe while another thread reads the environment: the server should call it once at start-up,
// before any capture thread runs; MakeFrameSource calls it too (once), as a fallback.
#pragma once

#include <functional>
#include <memory>
#include <string>

#include "api/source_url.hpp"
#include "engine/sim/live_scene.hpp"
#include "engine/status.hpp"
#include "server/live/ingest/frame.hpp"
#include "server/live/ingest/stream_failure.hpp"

namespace campos::server::ingest {

// A source URL is parsed once, at the API's door (api/source_url.hpp); ingest opens what it says.
using api::MaskCredentials;
using api::ParseSourceUrl;
using api::ScrubSecrets;
using api::SourceKind;
using api::SourceKindName;
using api::SourceSpec;

struct SourceOptions {
  // Network streams (FFmpeg): the longest an open may take, and the longest one read may wait
  // for data before the stream counts as failed (CAP_PROP_OPEN_TIMEOUT_MSEC and
  // CAP_PROP_READ_TIMEOUT_MSEC; FFmpeg's own default is 30 s each). Seconds, in (0, 600].
  double open_timeout_s = 5;
  double read_timeout_s = 5;

  bool IsValid(std::string* error) const;
};

// One open stream. Used by one thread at a time (the camera's capture thread): not thread-safe.
class FrameSource {
 public:
  virtual ~FrameSource();

  // Opens the stream. NotFound (no such device or file), Unavailable (cannot connect, cannot
  // decode: worth retrying), InvalidArgument (a scene file that is wrong: retrying fails again),
  // each with the reason in words.
  virtual engine::Status Open() = 0;
  // Blocks until the next frame; files, image sequences and sims are paced to their frame rate.
  // OutOfRange when a stream that does not loop ended ("end of file after 250 frames");
  // Unavailable when the stream failed (read timeout, connection lost). Frame::seq counts the
  // frames read since Open.
  virtual engine::Result<Frame> Read() = 0;
  // Closes the stream (Open may follow). Idempotent.
  virtual void Close() = 0;
  // The URL, its password masked, for logs and messages.
  virtual std::string Describe() const = 0;
  // The class of the last failed Open or Read (stream_failure.hpp); kOther when the source
  // cannot tell.
  virtual StreamFailure failure() const { return StreamFailure::kOther; }
};

// A source for `spec`; does not open it. InvalidArgument for `options` that are not valid.
engine::Result<std::unique_ptr<FrameSource>> MakeFrameSource(const SourceSpec& spec,
                                                             const SourceOptions& options);

// Sets OPENCV_FFMPEG_CAPTURE_OPTIONS (see above) once per process; later calls do nothing.
void PrepareFfmpegEnvironment();

// The simulation that sim:// sources of `spec`'s scene share (a process-wide cache keyed by the
// scene and its scene options: `demo` with cameras and targets, or the scene file's path), built
// on first use. Every camera of one scene renders frame floor(unix_now x fps) of the same
// LiveScene, so they stay in step. The cache holds scenes while someone uses them (weak
// references): a scene file read again after all its cameras closed picks up its changes.
// Thread-safe. InvalidArgument for a spec that is not sim:// or a scene that is not valid; the
// scene file's read error otherwise.
engine::Result<std::shared_ptr<const engine::sim::LiveScene>> SharedLiveScene(
    const SourceSpec& spec);

// The scene a sim:// `spec` names, read and validated but not simulated (cheap next to
// SharedLiveScene): sim://demo's generated scene, or the scene file. InvalidArgument for a spec
// that is not sim:// or a scene that is not valid; the scene file's read error otherwise.
engine::Result<engine::sim::Scene> SimScene(const SourceSpec& spec);

// Ok when `scene` has the camera `spec` names (spec.sim_camera; empty: its first); NotFound
// naming the scene's cameras otherwise.
engine::Status CheckSimCamera(const engine::sim::Scene& scene, const SourceSpec& spec);

// The index in `scene` of the camera `spec` names (spec.sim_camera; empty: 0). NotFound naming
// the scene's cameras.
engine::Result<int> SimCameraIndex(const engine::sim::LiveScene& scene, const SourceSpec& spec);

}  // namespace campos::server::ingest
