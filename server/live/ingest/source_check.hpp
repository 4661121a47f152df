// The door's check of a camera's source on the machine the server runs on (api::
// CameraSourceChecker), by the source forms of api/source_url.hpp:
//   file:           the path exists, is a regular file (or a link to one), and can be opened for
//                   reading by the server's user (an open(2) and a close)
//   image sequence  its folder exists and holds at least one file its pattern matches
//   sim://          the URL's options are valid, the scene loads (sim://demo's, or the scene
//                   file, read and validated), and it has the camera named
//   anything the URL's options make invalid (an unknown option) is refused too.
// Not probed: rtsp://, rtsps://, http(s):// (a camera may be unreachable now and reachable
// later, and a probe would hold the request for up to the open timeout) and V4L2 devices (they
// come and go with USB). Their failures show in the camera's status instead.
// Does not decode anything: a file that exists but is not a video fails at run time, with the
// codec class (stream_failure.hpp). Thread-safe.
#pragma once

#include "api/camera_source_check.hpp"

namespace campos::server::ingest {

class LocalSourceChecker final : public api::CameraSourceChecker {
 public:
  engine::Status Check(const std::string& url) const override;
};

}  // namespace campos::server::ingest
