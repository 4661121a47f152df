#include "server/live/ingest/ffmpeg_log.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdarg>
#include <map>
#include <mutex>

#include "api/source_url.hpp"

extern "C" {
#include <libavutil/log.h>
}

namespace campos::server::ingest {
namespace {

using Clock = std::chrono::steady_clock;

constexpr std::size_t kMaxPendingBytes = 4096;  // a line without its end is written past this
constexpr std::size_t kMaxRemembered = 64;      // distinct lines a thread remembers for repeats

std::atomic<const Logger*> g_logger{nullptr};
std::atomic<double> g_repeat_window_s{kFfmpegRepeatWindowS};
thread_local FfmpegLineCapture* t_capture = nullptr;
thread_local const ScopedFfmpegSecret* t_secret = nullptr;

// What one thread's FFmpeg lines need between calls.
struct ThreadLines {
  std::string pending;  // the start of a line FFmpeg has not ended yet
  int pending_level = AV_LOG_INFO;
  std::string pending_component;
  struct Seen {
    Clock::time_point written;
    long left_out = 0;
  };
  std::map<std::string, Seen> seen;  // by component and text, digits aside
};
thread_local ThreadLines t_lines;

LogLevel MapLevel(int level) {
  if (level <= AV_LOG_ERROR) return LogLevel::kError;
  if (level <= AV_LOG_WARNING) return LogLevel::kWarn;
  return LogLevel::kDebug;
}

std::string ComponentOf(void* avcl) {
  if (avcl == nullptr) return "";
  const AVClass* cls = *static_cast<const AVClass**>(avcl);
  if (cls == nullptr) return "";
  if (cls->item_name != nullptr) {
    const char* name = cls->item_name(avcl);
    if (name != nullptr) return name;
  }
  return cls->class_name != nullptr ? cls->class_name : "";
}

// The line as a repeat compares it: digits do not count ("RTP: missed 3 packets" repeats
// "RTP: missed 12 packets").
std::string RepeatKey(const std::string& component, const std::string& line) {
  std::string key = component;
  key += '|';
  bool in_digits = false;
  for (char c : line) {
    bool digit = c >= '0' && c <= '9';
    if (!digit) {
      key += c;
    } else if (!in_digits) {
      key += '#';
    }
    in_digits = digit;
  }
  return key;
}

// False when the line repeats one written on this thread within the window; `*left_out` is how
// many were left out since the last written.
bool ShouldWrite(const std::string& key, long* left_out) {
  const Clock::time_point now = Clock::now();
  const auto window = std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double>(g_repeat_window_s.load(std::memory_order_relaxed)));
  auto& seen = t_lines.seen;
  auto it = seen.find(key);
  if (it != seen.end()) {
    if (now - it->second.written < window) {
      ++it->second.left_out;
      return false;
    }
    *left_out = it->second.left_out;
    it->second = {now, 0};
    return true;
  }
  if (seen.size() >= kMaxRemembered) {
    auto oldest = seen.begin();
    for (auto i = seen.begin(); i != seen.end(); ++i) {
      if (i->second.written < oldest->second.written) oldest = i;
    }
    seen.erase(oldest);
  }
  seen.emplace(key, ThreadLines::Seen{now, 0});
  *left_out = 0;
  return true;
}

// Adds FFmpeg's piece of text to the thread's pending line; true with the whole line in `*line`
// (its end removed) when it is complete.
bool Complete(void* avcl, int level, const char* fmt, va_list vl, std::string* line,
              int* line_level, std::string* component) {
  char text[1024];
  int print_prefix = 0;  // no "[tcp @ 0x...]": the component is a field of its own
  av_log_format_line2(nullptr, level, fmt, vl, text, sizeof text, &print_prefix);
  if (t_lines.pending.empty()) {
    t_lines.pending_level = level;
    t_lines.pending_component = ComponentOf(avcl);
  } else {
    t_lines.pending_level = std::min(t_lines.pending_level, level);
  }
  t_lines.pending += text;
  std::string& pending = t_lines.pending;
  if (pending.empty() || (pending.back() != '\n' && pending.size() < kMaxPendingBytes)) {
    return false;
  }
  while (!pending.empty() && (pending.back() == '\n' || pending.back() == '\r')) {
    pending.pop_back();
  }
  *line = ScrubFfmpegLine(pending);
  *line_level = t_lines.pending_level;
  *component = std::move(t_lines.pending_component);
  pending.clear();
  t_lines.pending_component.clear();
  return !line->empty();
}

void Callback(void* avcl, int level, const char* fmt, va_list vl) {
  const Logger* logger = g_logger.load(std::memory_order_acquire);
  if (logger == nullptr) {
    // FFmpeg's own printing, as before; a capture still gets the lines that explain failures.
    if (t_capture != nullptr && level <= AV_LOG_WARNING) {
      va_list copy;
      va_copy(copy, vl);
      std::string line;
      int line_level = 0;
      std::string component;
      if (Complete(avcl, level, fmt, copy, &line, &line_level, &component)) {
        t_capture->Add(line);
      }
      va_end(copy);
    }
    av_log_default_callback(avcl, level, fmt, vl);
    return;
  }
  if (level > AV_LOG_INFO) return;  // verbose, debug, trace: per packet, never wanted here
  const bool to_capture = t_capture != nullptr && level <= AV_LOG_WARNING;
  if (!to_capture && !logger->Enabled(MapLevel(level))) return;
  std::string line;
  int line_level = 0;
  std::string component;
  if (!Complete(avcl, level, fmt, vl, &line, &line_level, &component)) return;
  if (t_capture != nullptr && line_level <= AV_LOG_WARNING) t_capture->Add(line);
  const LogLevel mapped = MapLevel(line_level);
  if (!logger->Enabled(mapped)) return;
  long left_out = 0;
  if (!ShouldWrite(RepeatKey(component, line), &left_out)) return;
  nlohmann::json fields = {{"component", component}, {"message", line}};
  if (left_out > 0) fields["repeated"] = left_out;
  logger->Log(mapped, "ffmpeg", fields);
}

}  // namespace

void InstallFfmpegLog() {
  static std::once_flag once;
  std::call_once(once, [] { av_log_set_callback(Callback); });
}

void SetFfmpegRepeatWindow(double seconds) {
  g_repeat_window_s.store(seconds, std::memory_order_relaxed);
}

void SetFfmpegLogger(const Logger* logger) { g_logger.store(logger, std::memory_order_release); }

FfmpegLineCapture::FfmpegLineCapture() : previous_(t_capture) { t_capture = this; }

FfmpegLineCapture::~FfmpegLineCapture() { t_capture = previous_; }

void FfmpegLineCapture::Add(std::string line) {
  if (lines_.size() < kMaxLines) lines_.push_back(std::move(line));
}

ScopedFfmpegSecret::ScopedFfmpegSecret(std::string url)
    : previous_(t_secret), url_(std::move(url)) {
  t_secret = this;
}

ScopedFfmpegSecret::~ScopedFfmpegSecret() { t_secret = previous_; }

std::string ScrubFfmpegLine(std::string_view line) {
  if (t_secret != nullptr) return api::ScrubSecrets(line, t_secret->url());
  return api::MaskCredentialsInText(line);
}

}  // namespace campos::server::ingest
