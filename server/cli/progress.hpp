// A progress bar on stderr for offline commands: redrawn in place on a terminal, a line every
// 10% otherwise (logs stay readable). Not thread-safe.
#pragma once

#include <chrono>
#include <string>

namespace campos::server::cli {

class Progress {
 public:
  // `total` <= 0: unknown (only the count is shown).
  Progress(std::string label, long total);
  void Update(long done);
  void Finish(long done);

 private:
  void Draw(long done, bool final);

  std::string label_;
  long total_;
  bool tty_;
  int last_decile_ = -1;
  std::chrono::steady_clock::time_point start_;
  std::chrono::steady_clock::time_point last_draw_;
};

}  // namespace campos::server::cli
