// Where cameras are kept. The API reads and writes cameras only through this interface; the server
// implements it on SQLite (server/camera_store.hpp) and tests may use an in-memory one.
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include "api/camera.hpp"
#include "engine/status.hpp"

namespace campos::api {

// Implementations must be thread-safe: the HTTP server calls them from several threads.
// Every mutating call is atomic: it either applies in full or changes nothing.
class CameraRepository {
 public:
  virtual ~CameraRepository() = default;

  // All cameras, by id.
  virtual engine::Result<std::vector<Camera>> List() = 0;
  // kNotFound when there is no such camera.
  virtual engine::Result<Camera> Get(std::int64_t id) = 0;
  // kAlreadyExists when the name is taken (names compare without regard to ASCII case).
  virtual engine::Result<Camera> Create(const CameraCreate& camera) = 0;
  // kNotFound, kAlreadyExists. An empty patch changes nothing (not even updated_at).
  virtual engine::Result<Camera> Update(std::int64_t id, const CameraPatch& patch) = 0;
  // kNotFound.
  virtual engine::Status Delete(std::int64_t id) = 0;

  // A number that changes whenever the cameras may have changed, and differs between runs of the
  // process, so that what was built from List() can be kept (and given as an ETag) until it
  // does. A mutating call moves it on before it changes anything. Nothing: no such number; the
  // caller then lists the cameras every time.
  virtual std::optional<std::uint64_t> Revision() const { return std::nullopt; }
};

}  // namespace campos::api
