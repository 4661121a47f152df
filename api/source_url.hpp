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

#include <optional>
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

// Camera credentials: the user info of a network URL (rtsp, rtsps, http, https), as in
// "rtsp://USER:PASSWORD@10.0.0.5/stream". The password is write-only: the camera repository
// keeps the URL as given (the live pipeline opens it so), and everything else the service shows
// (the API's answers, the stream, status, logs, metrics, errors) shows it masked, with free text
// that may echo it scrubbed. These functions are that masking, in one place; pure and
// thread-safe. The other source forms (files, devices, image sequences, sim://) have no
// credentials: they come back unchanged.

// What a masked password reads as, and, in a URL a client sends, what stands for the stored one.
inline constexpr std::string_view kMaskedPassword = "***";

// A network URL's user info, as written (percent-encoded or not: never decoded here).
struct UrlCredentials {
  std::string user;
  std::optional<std::string> password;  // nullopt: no ':' (a user only); "" an empty password
};

// The user info of a network URL; nullopt when it has none or is not a network URL. The
// authority ends at the first '/', '?' or '#' after "://", and the user info at its last '@'
// (a raw '@' in a password is taken as part of it, as FFmpeg does); the user ends at the first
// ':'.
std::optional<UrlCredentials> ParseUrlCredentials(std::string_view url);

// `url` as the service shows it: the password replaced by "***" (an empty one too, so that the
// mask says nothing of it), the user kept: "rtsp://admin:***@10.0.0.5/stream". A URL with a
// user only, without user info, or of a form that has none comes back unchanged.
std::string MaskCredentials(std::string_view url);

// `text` with the password of every "scheme://user:password@" in it replaced by "***", whatever
// the scheme (free text names URLs FFmpeg and others build: "tcp://", "rtp://").
std::string MaskCredentialsInText(std::string_view text);

// `text` as the service may show it when it may echo `url` (an error from FFmpeg, GStreamer or
// OpenCV, a message naming the URL): MaskCredentialsInText, and then every occurrence of the
// url's password (not the user) replaced by "***": as written in the URL, percent-decoded, and
// percent-encoded (upper and lower case hex digits). A URL without a password leaves the second
// step out.
std::string ScrubSecrets(std::string_view text, std::string_view url);

// The URL to store when a client sends `sent` for a camera whose URL is `stored` (nullopt: a new
// camera). In a sent URL the password "***" stands for the stored password, so that the masked
// URL sent back (or edited in place: a new host, path or user) keeps it:
//   stored rtsp://admin:pw@10.0.0.5/s, sent rtsp://admin:***@10.0.0.9/s ->
//   rtsp://admin:pw@10.0.0.9/s
// Any other user info in `sent` replaces the stored one, and a sent URL without user info has no
// credentials; both come back as sent. InvalidArgument, in words that follow "url ", when
// `sent` says "***" and there is no stored password to keep (a new camera, or one without).
engine::Result<std::string> MergeKeptCredentials(std::string_view sent,
                                                 std::optional<std::string_view> stored);

}  // namespace campos::api
