// Structured logs: one JSON object per line on stderr, one line per request and per event.
//   {"ts":"2026-12-12T05:20:33.120Z","level":"info","event":"http_request","method":"GET",...}
// Thread-safe: a line is written whole under a mutex.
//
// A line logged on a thread that does one camera's work (ScopedLogCamera: its capture thread)
// carries that camera, as "camera" (its id) and "name", unless the line names a camera itself.
#pragma once

#include <cstdint>
#include <cstdio>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

namespace campos::server {

enum class LogLevel { kDebug, kInfo, kWarn, kError };

std::string_view LogLevelName(LogLevel level);
std::optional<LogLevel> ParseLogLevel(std::string_view name);

// A camera as its log lines name it.
struct LogCamera {
  std::int64_t id = 0;  // 0: none
  std::string name;
};

// Makes the calling thread's lines carry `camera` until it goes (then the previous one again).
// One thread's: create and destroy it on the same thread.
class ScopedLogCamera {
 public:
  explicit ScopedLogCamera(const LogCamera& camera);
  ~ScopedLogCamera();
  ScopedLogCamera(const ScopedLogCamera&) = delete;
  ScopedLogCamera& operator=(const ScopedLogCamera&) = delete;

 private:
  const LogCamera* previous_;
};

// The camera of the calling thread's ScopedLogCamera, or null.
const LogCamera* CurrentLogCamera();

class Logger {
 public:
  explicit Logger(LogLevel min_level, std::FILE* out = stderr) : min_(min_level), out_(out) {}

  bool Enabled(LogLevel level) const { return level >= min_; }
  // `fields` is a JSON object whose members are added to the line.
  void Log(LogLevel level, std::string_view event, const nlohmann::json& fields = {}) const;

  void Debug(std::string_view e, const nlohmann::json& f = {}) const {
    Log(LogLevel::kDebug, e, f);
  }
  void Info(std::string_view e, const nlohmann::json& f = {}) const { Log(LogLevel::kInfo, e, f); }
  void Warn(std::string_view e, const nlohmann::json& f = {}) const { Log(LogLevel::kWarn, e, f); }
  void Error(std::string_view e, const nlohmann::json& f = {}) const {
    Log(LogLevel::kError, e, f);
  }

 private:
  LogLevel min_;
  std::FILE* out_;
  mutable std::mutex mutex_;
};

}  // namespace campos::server
