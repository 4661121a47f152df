// The CNN detector's model file: read from disk, its checksum sidecar read beside it, handed to
// the engine (which reads no files) to check and load. Plain functions; thread-safe (they share
// nothing but the environment, read by DefaultModelPath).
#pragma once

#include <memory>
#include <string>

#include "engine/detect/cnn_detector.hpp"
#include "engine/status.hpp"

namespace campos::server {

// Where scripts/setup installs NanoDet-G (with nanodet-g.onnx.sha256 beside it).
inline constexpr const char* kInstalledModelPath = "/usr/local/share/campos/models/nanodet-g.onnx";

// The model file to use when none is named: $CAMPOS_MODEL when set and not empty, else
// kInstalledModelPath.
std::string DefaultModelPath();

// Loads the ONNX model at `path`:
// - the file must exist and be readable (kNotFound / kUnavailable naming the path);
// - when `<path>.sha256` exists, its first line must be "<64 hex digits>" optionally followed by
//   white space and a file name (as sha256sum writes it), and the model's SHA-256 must equal it
//   (a malformed sidecar is kInvalidArgument naming it; a mismatch is kDataLoss);
// - without a sidecar the model loads unchecked: another ONNX detector with NanoDet's inputs and
//   outputs that a user brings has no checksum to compare, and a corrupt file then still fails
//   the engine's parse and output checks;
// - then CnnModel::FromBytes (not ONNX, outputs not NanoDet's). Every error message starts with
//   the path.
engine::Result<std::shared_ptr<const engine::detect::CnnModel>> LoadModelFile(
    const std::string& path);

}  // namespace campos::server
