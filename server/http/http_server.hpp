// The HTTP/1.1 transport: Beast sessions with keep-alive, body and header limits, read timeouts
// and a graceful stop. Each request becomes an api::Request, handed to the RequestHandler; the
// handler's api::Response is written back. A WebSocket upgrade of /api/v1/stream (when a
// StreamHub is given) becomes a WebSocket session that drains its client's queue in the hub;
// Stop() closes those too (1001 going away). A response with a stream (api::Response::stream,
// the live MJPEG) becomes a session of its own that writes a part at each tick of the stream's
// rate, within a byte rate per client and a number of such clients per server; Stop() ends
// those at once. Beast stays inside http_server.cpp (it is costly to
// compile), so this header is plain C++.
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "api/auth.hpp"
#include "api/http.hpp"
#include "engine/status.hpp"
#include "server/http/rate_limiter.hpp"
#include "server/log.hpp"

namespace campos::server {

class StreamHub;  // server/stream_hub.hpp

struct HttpServerOptions {
  std::string host = "0.0.0.0";
  std::uint16_t port = 8080;                // 0: any free port; port() says which
  int threads = 1;                          // io threads running the sessions and the handler
  std::size_t max_body_bytes = 1 << 20;     // larger bodies get 413
  std::size_t max_header_bytes = 16 << 10;  // larger headers get 431
  // Open connections (HTTP and WebSocket) at most; one beyond gets 503 and is closed.
  int max_connections = 1000;
  // Requests per client address (WebSocket upgrades included); beyond it 429 with Retry-After.
  RateLimitOptions rate_limit;
  // A connection that sends nothing for this long is closed (also bounds a slow request).
  std::chrono::milliseconds read_timeout{30000};
  // After a stop, requests in flight get this long to finish before the server exits anyway.
  std::chrono::milliseconds shutdown_grace{10000};
  bool handle_signals = true;  // SIGINT and SIGTERM stop the server
  std::string server_header = "campos";
  // The live stream: GET /api/v1/stream with "Upgrade: websocket" becomes a WebSocket fed by this
  // hub (its options give the ping interval and the close timeout). Null: no stream; such
  // requests go to the handler like any other. The hub must outlive the server.
  StreamHub* stream_hub = nullptr;
  // When it holds tokens, the stream needs the viewer's or the operator's: "Authorization: Bearer
  // <token>" or ?token=<token>; 401 before the upgrade otherwise. Give it the API's
  // (api::ApiOptions::tokens). Null: the stream is open.
  std::shared_ptr<const api::TokenStore> tokens;
  // Streamed responses (the live MJPEG): at most this many at once, beyond which 503 with
  // Retry-After; and at most this many bytes a second to each, beyond which its frames are
  // skipped (over any time T a client gets at most this rate times T + 1 s, plus one part).
  int max_mjpeg_clients = 32;
  double mjpeg_bytes_per_second = 2e6;

  bool IsValid(std::string* error) const;
};

// The streamed responses (the live MJPEG) so far. Read from any thread.
struct HttpServerStats {
  int mjpeg_clients = 0;  // open now
  std::int64_t mjpeg_clients_total = 0;
  std::int64_t mjpeg_refused = 0;        // 503: beyond max_mjpeg_clients
  std::int64_t mjpeg_parts_sent = 0;     // frames written in full
  std::int64_t mjpeg_ticks_skipped = 0;  // a client over its byte rate, or still taking a frame
  std::int64_t mjpeg_bytes_sent = 0;
};

// Called on an io thread; must be thread-safe. Exceptions become a 500 answer.
using RequestHandler = std::function<api::Response(const api::Request&)>;

class HttpServer {
 public:
  // Binds and listens; kUnavailable with the reason ("address already in use") when it cannot.
  static engine::Result<std::unique_ptr<HttpServer>> Create(const HttpServerOptions& options,
                                                            RequestHandler handler,
                                                            const Logger* logger);
  ~HttpServer();
  HttpServer(const HttpServer&) = delete;
  HttpServer& operator=(const HttpServer&) = delete;

  // The port it listens on (the chosen one when options.port was 0).
  std::uint16_t port() const;

  // Serves on options.threads threads (this one among them) until Stop() or a signal, then lets
  // the requests in flight finish (at most shutdown_grace) and returns. On return no WebSocket
  // is attached to the stream hub any more.
  void Run();

  // Thread-safe; may be called before, during or after Run.
  void Stop();

  // Thread-safe.
  HttpServerStats Stats() const;

 private:
  struct Impl;
  explicit HttpServer(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace campos::server
