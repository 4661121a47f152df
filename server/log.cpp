#include "server/log.hpp"

#include <chrono>

#include "api/camera.hpp"  // FormatTimestamp

namespace campos::server {

namespace {
thread_local const LogCamera* current_camera = nullptr;
}  // namespace

ScopedLogCamera::ScopedLogCamera(const LogCamera& camera) : previous_(current_camera) {
  current_camera = &camera;
}

ScopedLogCamera::~ScopedLogCamera() { current_camera = previous_; }

const LogCamera* CurrentLogCamera() { return current_camera; }

std::string_view LogLevelName(LogLevel level) {
  switch (level) {
    case LogLevel::kDebug:
      return "debug";
    case LogLevel::kInfo:
      return "info";
    case LogLevel::kWarn:
      return "warn";
    case LogLevel::kError:
      return "error";
  }
  return "info";
}

std::optional<LogLevel> ParseLogLevel(std::string_view name) {
  for (LogLevel level : {LogLevel::kDebug, LogLevel::kInfo, LogLevel::kWarn, LogLevel::kError}) {
    if (name == LogLevelName(level)) return level;
  }
  if (name == "warning") return LogLevel::kWarn;
  return std::nullopt;
}

void Logger::Log(LogLevel level, std::string_view event, const nlohmann::json& fields) const {
  if (!Enabled(level)) return;
  std::int64_t now = std::chrono::duration_cast<std::chrono::milliseconds>(
                         std::chrono::system_clock::now().time_since_epoch())
                         .count();
  nlohmann::ordered_json line;
  line["ts"] = api::FormatTimestamp(now);
  line["level"] = LogLevelName(level);
  line["event"] = event;
  const bool names_camera = fields.is_object() && fields.contains("camera");
  if (const LogCamera* camera = current_camera;
      camera != nullptr && camera->id != 0 && !names_camera) {
    line["camera"] = camera->id;
    line["name"] = camera->name;
  }
  if (fields.is_object()) {
    for (const auto& [key, value] : fields.items()) line[key] = value;
  }
  std::string text = line.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  text += '\n';
  std::lock_guard lock(mutex_);
  std::fwrite(text.data(), 1, text.size(), out_);
  std::fflush(out_);
}

}  // namespace campos::server
