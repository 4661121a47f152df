// A real RTSP server for tests: tests/support/rtsp_server (gst-rtsp-server) run as a child
// process on 127.0.0.1, serving a live test pattern (768x576, 25 fps, H.264) or a file. It can be
// killed (SIGKILL, as a crashing camera) and restarted on the same port. The binary's path comes
// from the build (test_paths.hpp). Not thread-safe.
#pragma once

#include <sys/types.h>

#include <memory>
#include <string>

namespace campos::testing {

class RtspServer {
 public:
  // Serves rtsp://127.0.0.1:PORT/`path` (`file` re-encoded, or the test pattern when empty) on a
  // free port, and waits until it listens. Null, with the reason in `*failure`, when it cannot.
  // With `credentials` ("user:password") it answers 401 Unauthorized to a client without them.
  static std::unique_ptr<RtspServer> Start(const std::string& path = "test",
                                           const std::string& file = "",
                                           std::string* failure = nullptr,
                                           const std::string& credentials = "");
  ~RtspServer();  // stops the server (SIGTERM, then SIGKILL after 10 s)

  RtspServer(const RtspServer&) = delete;
  RtspServer& operator=(const RtspServer&) = delete;

  int port() const { return port_; }
  std::string url() const;  // rtsp://127.0.0.1:PORT/PATH
  bool running() const { return pid_ > 0; }

  // SIGKILL, and waits for the exit: clients see the connection drop.
  void Kill();
  // Starts the server again on the same port (retrying for up to 30 s while the port is still
  // taken); false, with the reason in `*failure`, when it cannot.
  bool Restart(std::string* failure = nullptr);

 private:
  RtspServer(std::string path, std::string file, std::string credentials)
      : path_(std::move(path)), file_(std::move(file)), credentials_(std::move(credentials)) {}
  // Runs the binary on `port` and waits for its "ready PORT" line.
  bool Launch(int port, std::string* failure);

  std::string path_;
  std::string file_;
  std::string credentials_;
  pid_t pid_ = -1;
  int port_ = 0;
  int stdout_fd_ = -1;  // the child's stdout, kept open so that it never writes to a closed pipe
};

}  // namespace campos::testing
