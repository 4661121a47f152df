// Runs the real `campos` binary for integration tests: a server on a free loopback port with its
// log captured, or a command run to completion. The binary's path comes from the build
// (test_paths.hpp). Not thread-safe, except the log capture inside.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <map>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "engine/thread_annotations.hpp"

namespace campos::testing {

struct RunResult {
  int exit_code = -1;  // 128 + signal when killed
  std::string output;  // stdout and stderr, interleaved
};

// Runs `campos args...` to completion (killed after `limit`).
RunResult RunCampos(const std::vector<std::string>& args,
                    const std::map<std::string, std::string>& env = {},
                    std::chrono::seconds limit = std::chrono::seconds(120));

class CamposServer {
 public:
  // Starts `campos serve --listen 127.0.0.1:0 --db DB extra...` and waits for its "listening"
  // log line. Returns null (and the log in `*failure`) when it exits or stays silent instead.
  static std::unique_ptr<CamposServer> Start(const std::string& db_path,
                                             const std::vector<std::string>& extra = {},
                                             const std::map<std::string, std::string>& env = {},
                                             std::string* failure = nullptr);
  ~CamposServer();

  int port() const { return port_; }
  pid_t pid() const { return pid_; }  // the server's process, for /proc
  // Everything the server wrote so far.
  std::string Log() const;
  // Waits until the log contains `text`; false after `limit`.
  bool WaitForLog(const std::string& text, std::chrono::seconds limit = std::chrono::seconds(60));
  // Sends `signal` and waits for the exit; returns the exit code (128 + signal when killed).
  int Stop(int signal = 15, std::chrono::seconds limit = std::chrono::seconds(60));

 private:
  CamposServer() = default;
  void ReadLoop(int fd);

  pid_t pid_ = -1;
  int port_ = 0;
  int exit_code_ = -1;
  std::thread reader_;
  mutable Mutex mutex_;
  CondVar changed_;  // log_ or eof_ changed
  std::string log_ GUARDED_BY(mutex_);
  bool eof_ GUARDED_BY(mutex_) = false;
};

}  // namespace campos::testing
