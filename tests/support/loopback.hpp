// TCP endpoints on 127.0.0.1 for the tests of connection failures: a port nobody listens on
// (connecting is refused) and a server that takes connections and never answers (a timeout).
#pragma once

namespace campos::testing {

// A loopback port that nothing listens on: bound to port 0, read back, closed. Another process
// could take it in between; the tests that use it only need it free for the next seconds.
int UnusedPort();

// A TCP server on 127.0.0.1 that lets clients connect and never says a word: it listens and
// never calls accept, the kernel completes each handshake from the backlog. Not copyable.
class SilentServer {
 public:
  SilentServer();
  ~SilentServer();
  SilentServer(const SilentServer&) = delete;
  SilentServer& operator=(const SilentServer&) = delete;

  int port() const { return port_; }

 private:
  int fd_ = -1;
  int port_ = 0;
};

}  // namespace campos::testing
