#include "server/live/model_file.hpp"

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <system_error>

#include "engine/sha256.hpp"

namespace campos::server {
namespace {

using engine::Result;
using engine::Status;

// The whole of a regular file, or why not.
Result<std::string> ReadWholeFile(const std::string& path, const std::string& what) {
  std::error_code ec;
  const auto status = std::filesystem::status(path, ec);
  if (ec || !std::filesystem::exists(status)) {
    return engine::NotFound(
        what + " " + path + " does not exist" +
        (what == "model file" ? " (scripts/setup installs the default one)" : ""));
  }
  if (!std::filesystem::is_regular_file(status)) {
    return engine::InvalidArgument(what + " " + path + " is not a regular file");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) return engine::Unavailable(what + " " + path + " cannot be opened for reading");
  std::ostringstream bytes;
  bytes << in.rdbuf();
  if (in.bad()) return engine::Unavailable(what + " " + path + " could not be read");
  return bytes.str();
}

// The hex digest of a sha256sum-style line: "<64 hex digits>", then optionally white space and a
// file name (with sha256sum's '*' binary marker or not).
Result<std::string> SidecarDigest(const std::string& sidecar_path, const std::string& text) {
  const std::string line = text.substr(0, text.find('\n'));
  const std::string hex = line.substr(0, 64);
  const std::string rest = line.size() > 64 ? line.substr(64) : std::string();
  const bool rest_ok = rest.empty() || rest == "\r" || rest[0] == ' ' || rest[0] == '\t';
  if (!engine::IsSha256Hex(hex) || !rest_ok) {
    return engine::InvalidArgument("checksum file " + sidecar_path +
                                   " is malformed: its first line must be 64 hexadecimal digits "
                                   "(the model's SHA-256), optionally followed by a space and "
                                   "the file's name");
  }
  return hex;
}

}  // namespace

std::string DefaultModelPath() {
  const char* env = std::getenv("CAMPOS_MODEL");
  if (env != nullptr && *env != '\0') return env;
  return kInstalledModelPath;
}

Result<std::shared_ptr<const engine::detect::CnnModel>> LoadModelFile(const std::string& path) {
  auto bytes = ReadWholeFile(path, "model file");
  if (!bytes.ok()) return bytes.status();

  std::string expected;
  const std::string sidecar = path + ".sha256";
  std::error_code ec;
  if (std::filesystem::exists(sidecar, ec)) {
    auto text = ReadWholeFile(sidecar, "checksum file");
    if (!text.ok()) return text.status();
    auto digest = SidecarDigest(sidecar, *text);
    if (!digest.ok()) return digest.status();
    expected = std::move(digest).value();
  }

  auto model = engine::detect::CnnModel::FromBytes(std::move(bytes).value(), expected);
  if (!model.ok()) {
    const Status s = model.status();
    std::string message = "model file " + path + ": " + s.message();
    if (s.code() == engine::StatusCode::kDataLoss) message += " (" + sidecar + ")";
    return Status(s.code(), message);
  }
  return model;
}

}  // namespace campos::server
