#include "server/live/ingest/source_check.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>

#include "server/live/ingest/frame_source.hpp"

namespace campos::server::ingest {
namespace {

namespace fs = std::filesystem;
using engine::InvalidArgument;
using engine::NotFound;
using engine::Status;

Status CheckFile(const std::string& path) {
  std::error_code ec;
  fs::file_status status = fs::status(path, ec);
  if (ec || !fs::exists(status)) {
    if (ec && ec != std::errc::no_such_file_or_directory && !fs::exists(status)) {
      return NotFound("file '" + path + "' cannot be reached: " + ec.message());
    }
    return NotFound("file '" + path + "' does not exist");
  }
  if (fs::is_directory(status)) {
    return InvalidArgument("file '" + path + "' is a directory, not a video");
  }
  if (!fs::is_regular_file(status)) {
    return InvalidArgument("file '" + path + "' is not a regular file");
  }
  int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NOCTTY);
  if (fd < 0) {
    int error = errno;
    return engine::FailedPrecondition("file '" + path +
                                      "' cannot be read by the server: " + std::strerror(error));
  }
  ::close(fd);
  return Status::Ok();
}

// "frames/%06d.jpg": the folder, the name's part before the field and after it.
struct Pattern {
  fs::path folder;
  std::string before;
  std::string after;
};

std::optional<Pattern> SplitPattern(const std::string& location) {
  fs::path path(location);
  std::string name = path.filename().string();
  for (std::size_t i = 0; i < name.size(); ++i) {
    if (name[i] != '%') continue;
    std::size_t j = i + 1;
    if (j < name.size() && name[j] == '%') {
      i = j;
      continue;
    }
    while (j < name.size() && name[j] >= '0' && name[j] <= '9') ++j;
    if (j < name.size() && name[j] == 'd') {
      fs::path folder = path.parent_path();
      return Pattern{folder.empty() ? fs::path(".") : folder, name.substr(0, i),
                     name.substr(j + 1)};
    }
  }
  return std::nullopt;
}

Status CheckImageSequence(const std::string& location) {
  std::optional<Pattern> pattern = SplitPattern(location);
  // The field in a folder's name ("run%02d/img.jpg"): OpenCV's reader handles it; not checked.
  if (!pattern) return Status::Ok();
  std::error_code ec;
  if (!fs::is_directory(pattern->folder, ec)) {
    return NotFound("image sequence '" + location + "': folder '" + pattern->folder.string() +
                    "' does not exist");
  }
  fs::directory_iterator it(pattern->folder, ec);
  if (ec) {
    return engine::FailedPrecondition("image sequence '" + location + "': folder '" +
                                      pattern->folder.string() +
                                      "' cannot be read by the server: " + ec.message());
  }
  for (const fs::directory_entry& entry : it) {
    std::string name = entry.path().filename().string();
    if (name.size() <= pattern->before.size() + pattern->after.size()) continue;
    if (!name.starts_with(pattern->before) || !name.ends_with(pattern->after)) continue;
    std::string_view digits(name);
    digits = digits.substr(pattern->before.size(),
                           name.size() - pattern->before.size() - pattern->after.size());
    if (digits.find_first_not_of("0123456789") == std::string_view::npos) return Status::Ok();
  }
  return NotFound("image sequence '" + location + "': no file in '" + pattern->folder.string() +
                  "' matches it");
}

Status CheckSim(const SourceSpec& spec) {
  auto scene = SimScene(spec);
  if (!scene.ok()) return scene.status();
  return CheckSimCamera(*scene, spec);
}

}  // namespace

engine::Status LocalSourceChecker::Check(const std::string& url) const {
  auto spec = ParseSourceUrl(url);
  if (!spec.ok()) return spec.status();
  switch (spec->kind) {
    case SourceKind::kFile:
      return CheckFile(spec->location);
    case SourceKind::kImageSequence:
      return CheckImageSequence(spec->location);
    case SourceKind::kSim:
      return CheckSim(*spec);
    case SourceKind::kRtsp:
    case SourceKind::kHttp:
    case SourceKind::kV4l2:
      break;
  }
  return Status::Ok();
}

}  // namespace campos::server::ingest
