// The camera resource: what an operator registers, how it is validated, and its JSON form.
//   {"id": 3, "name": "lobby", "url": "rtsp://admin:***@10.0.0.7/stream1", "enabled": true,
//    "description": "", "created_at": "2026-12-12T05:20:33.120Z", "updated_at": "..."}
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "api/problem.hpp"
#include "engine/status.hpp"

namespace campos::api {

inline constexpr std::size_t kMaxCameraNameBytes = 128;
inline constexpr std::size_t kMaxCameraUrlBytes = 2048;
inline constexpr std::size_t kMaxCameraDescriptionBytes = 2048;
inline constexpr double kMaxCameraRangeM = 100000;
// The bounds of CameraOptions::detect_fps and analysis_long_side.
inline constexpr double kMaxDetectFps = 1000;
inline constexpr int kMinAnalysisLongSide = 64;
inline constexpr int kMaxAnalysisLongSide = 8192;
// The values of CameraOptions::detector.
inline constexpr std::string_view kDetectorKinds[] = {"motion", "cnn", "hybrid"};

// What a camera's pipeline runs, as JSON
// {"detector": "hybrid", "model": "ours", "shadow": "both", "grey": false, "max_range_m": 0}.
// Every field has its default; a PATCH that sends "options" replaces them all.
struct CameraOptions {
  std::string model = "ours";   // background model: "ours" or "mog2"
  std::string shadow = "both";  // shadow tests: "none", "both" or names joined by '+'
  bool grey = false;  // force the grey model (ours only): about twice as fast, weaker on shadows
  // The farthest the camera sees anyone, on the ground from the point under it, in metres (a
  // wall, a fence, a view past the site): fusion counts it as seeing nothing beyond (0: only the
  // range its calibration gives, engine/fuse/coverage.hpp).
  double max_range_m = 0;
  // What finds the targets (kDetectorKinds): "motion" (the background model: anything that
  // moves, no classes), "cnn" (the packaged person and vehicle CNN on every analysed frame) or
  // "hybrid" (the CNN a few times a second, the motion model between). Where the model cannot
  // be loaded the camera runs "motion" and its status says why (CameraStatus::detector_note).
  std::string detector = "hybrid";
  // Frames analysed a second of the stream's time (0: the kind's default: every frame for
  // motion and cnn, the hybrid's CNN at 2.5 Hz). For the hybrid it is its CNN's rate (the motion
  // model runs on every frame); for motion and cnn the frames between are decoded and passed
  // over, the targets carried by fusion's filter.
  double detect_fps = 0;
  // The longer side of the working size the frames are analysed at, in pixels: the stream's
  // size divided by the smallest whole factor that brings it there (1080p at 800: 640x360);
  // 0: as the stream gives them. Positions are computed in the stream's own pixels.
  int analysis_long_side = kDefaultAnalysisLongSide;

  static constexpr int kDefaultAnalysisLongSide = 800;
  friend bool operator==(const CameraOptions&, const CameraOptions&) = default;
};

struct Camera {
  std::int64_t id = 0;  // assigned by the store, never reused
  std::string name;     // unique, compared without regard to ASCII case
  std::string url;      // see ValidateCameraUrl; as given, credentials included (the live
                        // pipeline opens it): shown only masked (MaskCredentials)
  bool enabled = true;
  std::string description;
  std::int64_t created_at_ms = 0;  // Unix time, milliseconds, UTC
  std::int64_t updated_at_ms = 0;
  CameraOptions options;
};

// The body of POST /cameras, validated.
struct CameraCreate {
  std::string name;
  std::string url;
  bool enabled = true;
  std::string description;
  CameraOptions options;
};

// The body of PATCH /cameras/{id}, validated: only the fields present change.
struct CameraPatch {
  std::optional<std::string> name;
  std::optional<std::string> url;
  std::optional<bool> enabled;
  std::optional<std::string> description;
  std::optional<CameraOptions> options;

  bool empty() const { return !name && !url && !enabled && !description && !options; }
};

// Checks a camera URL and says what is wrong with it. Accepted:
//   rtsp://, rtsps://, http://, https://   with a host (and optional user info and port 1-65535)
//   file:///absolute/path, file:relative/path
//   v4l2:///dev/videoN, /dev/videoN         (a V4L2 device; a query string carries options)
//   an image sequence: a path with one printf integer field and an image extension
//                      ("frames/%06d.jpg")
//   sim://SCENE                             (the simulator)
// No white space or control characters anywhere, at most kMaxCameraUrlBytes bytes; in a
// network URL no '@' after the host (a user or password writes it, and '/', '?', '#', encoded).
// The message never repeats the user info.
engine::Status ValidateCameraUrl(std::string_view url);

// Parses and validates request bodies. On failure the result is empty and `errors` names every
// field at fault (unknown fields, wrong types, out-of-range values, missing required fields).
// A create's url may not have "***" for its password (it keeps a stored one: there is none);
// a patch's url is taken as sent: the resource merges it with the stored one
// (MergeKeptCredentials).
std::optional<CameraCreate> ParseCameraCreate(const nlohmann::json& body,
                                              std::vector<FieldError>* errors);
std::optional<CameraPatch> ParseCameraPatch(const nlohmann::json& body,
                                            std::vector<FieldError>* errors);

// The camera as the API shows it, its url masked (MaskCredentials).
nlohmann::ordered_json CameraToJson(const Camera& camera);

nlohmann::ordered_json CameraOptionsToJson(const CameraOptions& options);
// `value` must be an object of the fields above; errors name them under `pointer` ("/options").
std::optional<CameraOptions> ParseCameraOptions(const nlohmann::json& value,
                                                const std::string& pointer,
                                                std::vector<FieldError>* errors);

// RFC 3339 in UTC with milliseconds: "2026-12-12T05:20:33.120Z".
std::string FormatTimestamp(std::int64_t unix_ms);

}  // namespace campos::api
