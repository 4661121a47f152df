// The door's check of a camera's source: before POST /cameras stores a camera, or PATCH changes
// its url, the API asks whether the source is there (a file that exists and can be read, a
// sim:// scene that has the camera). The API may not touch the filesystem or the simulator
// itself (design.md's layers): the server implements this (server/ingest/source_check.hpp) and
// API tests use a fake. Network sources are not probed at the door.
#pragma once

#include <string>

#include "engine/status.hpp"

namespace campos::api {

// Implementations must be thread-safe: the HTTP server calls them from several threads.
class CameraSourceChecker {
 public:
  virtual ~CameraSourceChecker() = default;

  // `url` has passed ValidateCameraUrl; it is the url as it will be stored, credentials
  // included (a PATCH's "***" already replaced by the stored password). Ok, or why the camera
  // could not read it, in words that follow "url " ("file '/videos/a.mp4' does not exist"); the
  // API answers 400 naming /url, the words scrubbed of the url's password (ScrubSecrets).
  virtual engine::Status Check(const std::string& url) const = 0;
};

}  // namespace campos::api
