#include "server/cli/progress.hpp"

#include <unistd.h>

#include <cstdio>

namespace campos::server::cli {

Progress::Progress(std::string label, long total)
    : label_(std::move(label)),
      total_(total),
      tty_(isatty(STDERR_FILENO) == 1),
      start_(std::chrono::steady_clock::now()),
      last_draw_(start_) {}

void Progress::Update(long done) {
  auto now = std::chrono::steady_clock::now();
  if (tty_) {
    if (now - last_draw_ < std::chrono::milliseconds(100)) return;
    last_draw_ = now;
    Draw(done, false);
  } else if (total_ > 0) {
    int decile = static_cast<int>(10 * done / total_);
    if (decile != last_decile_) {
      last_decile_ = decile;
      Draw(done, false);
    }
  }
}

void Progress::Finish(long done) { Draw(done, true); }

void Progress::Draw(long done, bool final) {
  double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  double rate = seconds > 0 ? done / seconds : 0;
  char line[256];
  if (total_ > 0) {
    constexpr int kWidth = 30;
    long shown = std::min(done, total_);
    int filled = static_cast<int>(kWidth * shown / total_);
    std::string bar(static_cast<std::size_t>(filled), '#');
    bar.resize(kWidth, '.');
    std::snprintf(line, sizeof line, "%s [%s] %3ld%% %ld/%ld, %.1f/s", label_.c_str(), bar.c_str(),
                  100 * shown / total_, done, total_, rate);
  } else {
    std::snprintf(line, sizeof line, "%s %ld, %.1f/s", label_.c_str(), done, rate);
  }
  if (tty_) {
    std::fprintf(stderr, "\r%s\033[K%s", line, final ? "\n" : "");
  } else {
    std::fprintf(stderr, "%s\n", line);
  }
  std::fflush(stderr);
}

}  // namespace campos::server::cli
