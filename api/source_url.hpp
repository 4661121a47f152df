// The one parser of camera source URLs: the forms ValidateCameraUrl accepts, with their options,
// parsed into a SourceSpec that says what to open and how. The API's door runs it on every url
// a camera is given (POST, PATCH: a wrong option is a 400 naming /url, before anything is
// stored), and ingest (server/live/ingest) opens what it says:
//   rtsp://, rtsps://          RTSP over TCP; the URL goes to FFmpeg as it is
//   http://, https://          MJPEG over HTTP; the URL goes to FFmpeg as it is
//   /dev/videoN, v4l2:///dev/videoN      a V4L2 device; options width=, height=, fps=
//   file:///abs/path, file:rel/path      a video file; options pace=realtime|fast (default
//                                        realtime: paced at the file's own frame rate), loop=1
//   frames/%06d.jpg (or file:frames/%06d.jpg)  an image sequence: one printf integer field;
//                                        options fps= (default 25), loop=1
//   sim://demo, sim://path/to/scene.json the simulator; option camera=NAME (default the scene's
//                                        first camera); for demo also cameras=N, targets=M
// Options come in a query string (`?a=1&b=2`, split by api::SplitQuery). For rtsp and http the
// query string belongs to the camera and is passed on untouched; for the other forms an unknown,
// repeated or malformed option is an InvalidArgument naming it. No percent-decoding: a source
// URL is not an HTTP query, and paths are taken literally.
#pragma once

#include <string>
#include <string_view>

#include "engine/status.hpp"

namespace campos::api {

enum class SourceKind { kRtsp, kHttp, kV4l2, kFile, kImageSequence, kSim };
const char* SourceKindName(SourceKind kind);  // "rtsp", "http", "v4l2", "file", ...

struct SourceSpec {
  SourceKind kind = SourceKind::kFile;
  std::string url;       // as given
  std::string location;  // what is opened: the network URL, the device or file path, the image
                         // pattern, or the scene ("demo" or a scene file's path)

  // V4L2: the size and rate asked of the device; 0 leaves the device's own.
  int width = 0;
  int height = 0;
  // V4L2: frames/s asked of the device (0: its own). Image sequences: the rate they are paced
  // at (default 25).
  double fps = 0;

  // Files: true (default) paces reads at the file's frame rate; false reads as fast as possible.
  bool realtime = true;
  // Files and image sequences: start again at the end (default: end of stream).
  bool loop = false;

  // sim://: the camera's name (empty: the scene's first camera), and for sim://demo the size of
  // the generated scene.
  std::string sim_camera;
  int sim_cameras = 4;
  int sim_targets = 6;
};

// Parses `url`; InvalidArgument saying what is wrong (an unsupported form, an unknown option, a
// value out of range).
engine::Result<SourceSpec> ParseSourceUrl(std::string_view url);

// `url` with the password of its user info replaced by "***" ("rtsp://admin:***@10.0.0.7/s"),
// for logs and messages. Other URLs come back unchanged.
std::string MaskUrlPassword(std::string_view url);

}  // namespace campos::api
