// Where a camera's calibrations are kept, versioned: every upload or applied solve adds a version
// (1, 2, ... per camera), the history is kept, and at most one version per camera is active (the
// one its worker positions with). The server implements it on SQLite
// (server/calibration_store.hpp); the API tests use an in-memory one
// (tests/support/memory_calibration_repository.hpp). Notifications of a change (to restart the
// camera's worker) are the caller's business: the server wraps this interface.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "engine/calib/calibration.hpp"
#include "engine/status.hpp"

namespace campos::api {

struct StoredCalibration {
  std::int64_t camera_id = 0;
  int version = 0;  // 1, 2, ... per camera, in the order they were added
  engine::calib::Calibration calibration;
  std::string method;        // how it was made: "upload", "points", "vanishing", ...
  std::string quality_json;  // a JSON object: the solver's summary and quality report; "" if none
  bool active = false;
  std::int64_t created_at_ms = 0;  // Unix time, milliseconds, UTC
};

// Implementations must be thread-safe: the HTTP server calls them from several threads.
// Every mutating call is atomic: it either applies in full or changes nothing.
class CalibrationRepository {
 public:
  virtual ~CalibrationRepository() = default;

  // Stores `calibration` as the camera's next version; with `activate` it becomes the active one
  // (and the previously active one is not any more). `calibration` must be valid
  // (Calibration::IsValid; kInvalidArgument otherwise). kNotFound when there is no such camera.
  virtual engine::Result<StoredCalibration> Add(std::int64_t camera_id,
                                                const engine::calib::Calibration& calibration,
                                                std::string method, std::string quality_json,
                                                bool activate) = 0;
  // The active version. kNotFound when there is no such camera or it has no active calibration
  // (the message says which).
  virtual engine::Result<StoredCalibration> Active(std::int64_t camera_id) = 0;
  // Every version, newest first; empty when the camera has none. kNotFound: no such camera.
  virtual engine::Result<std::vector<StoredCalibration>> History(std::int64_t camera_id) = 0;
  // Makes a stored version the active one (a roll back or forward); activating the active one
  // changes nothing. kNotFound when there is no such camera or version.
  virtual engine::Result<StoredCalibration> Activate(std::int64_t camera_id, int version) = 0;
  // A number that changes whenever which version is active changes for some camera (an Add that
  // activates, an Activate): what the camera list caches on. Empty when the store cannot tell.
  virtual std::optional<std::uint64_t> Revision() const { return std::nullopt; }
};

}  // namespace campos::api
