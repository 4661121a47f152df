// A small synchronous WebSocket client for tests and benchmarks (Beast inside, plain C++ here):
// connect with optional headers, send text, read with a timeout, close. A slow client is one that
// stops calling Read; give it a small receive buffer so that the server's writes back up soon.
// Not thread-safe: one thread uses one client.
#pragma once

#include <chrono>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace campos::testing {

struct WsClientOptions {
  std::vector<std::pair<std::string, std::string>> headers;  // added to the upgrade request
  int receive_buffer_bytes = 0;  // SO_RCVBUF set before connecting; 0: the system's default
  std::chrono::milliseconds connect_timeout{10000};
};

class WsClient {
 public:
  // Connects to 127.0.0.1:port and upgrades `target` ("/api/v1/stream?camera=1"). When the
  // server refuses, connected() is false and status()/body() hold its answer (401, 400, ...).
  WsClient(int port, const std::string& target, WsClientOptions options = {});
  ~WsClient();
  WsClient(const WsClient&) = delete;
  WsClient& operator=(const WsClient&) = delete;

  bool connected() const;
  int status() const;                // of the upgrade answer: 101, or the refusal's status
  const std::string& body() const;   // of a refusal
  const std::string& error() const;  // what went wrong, in words; "" when nothing

  bool Send(const std::string& text);
  // The next text message. Nothing on timeout (the read stays pending: a later Read goes on
  // with it) or when the connection ended (closed() is then true).
  std::optional<std::string> Read(std::chrono::milliseconds timeout);
  // Reads and discards until the server closes; true when it did within the timeout.
  bool WaitClosed(std::chrono::milliseconds timeout);

  bool closed() const;
  int close_code() const;  // the server's close frame: 1000, 1001, 1008, ...; 0 without one
  const std::string& close_reason() const;

  // Sends a normal close and waits (at most `timeout`) for the server's answer.
  void Close(std::chrono::milliseconds timeout = std::chrono::seconds(5));

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace campos::testing
