// The HTTP/1.1 transport: Beast sessions with keep-alive, body and header limits, read timeouts
// and a graceful stop. Each request becomes an api::Request, handed to the RequestHandler; the
// handler's api::Response is written back. A WebSocket upgrade of /api/v1/stream (when a
// StreamHub is given) becomes a WebSocket session that drains its client's queue in the hub;
// Stop() closes those too (1001 going away). A response with a stream (api::Response::stream,
// the live MJPEG) becomes a session of its own that writes a part at each tick of the stream's
// rate, within a byte rate per client and a number of such clients per server; Stop() ends
// those at once. With TLS options the port speaks HTTPS and WSS (TLS 1.2 or later); a plain HTTP
// request reaching it is redirected to https:// or refused. Every answer carries the transport's
// headers (nosniff, no referrer, HSTS over TLS) and, for origins listed, CORS. Beast and OpenSSL
// stay inside http_server.cpp (they are costly to compile), so this header is plain C++.
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "api/auth.hpp"
#include "api/http.hpp"
#include "engine/status.hpp"
#include "server/http/rate_limiter.hpp"
#include "server/log.hpp"

namespace campos::server {

class StreamHub;  // server/stream_hub.hpp

// What a plain HTTP request on the TLS port gets.
enum class PlainHttpPolicy {
  kRedirect,  // 308 to https://<its Host><its target>, then the connection closes
  kRefuse,    // the connection closes without an answer
};

// HTTPS and WSS on the server's port. Off while both files are empty.
struct TlsOptions {
  // PEM files, read at Create() and again at each Reload() (SIGHUP). The certificate file holds
  // the server's certificate, then its chain (a Let's Encrypt fullchain.pem); the key file its
  // private key, unencrypted (privkey.pem).
  std::string cert_file;
  std::string key_file;
  PlainHttpPolicy plain_http = PlainHttpPolicy::kRedirect;

  bool enabled() const { return !cert_file.empty() || !key_file.empty(); }
};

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
  // SIGINT and SIGTERM stop the server; SIGHUP does what Reload() does. From Create() on: one
  // that comes before Run() is acted on once Run() starts.
  bool handle_signals = true;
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
  // TLS (both files, or neither).
  TlsOptions tls;
  // The origins whose pages may call the API from a browser (CORS), each "scheme://host[:port]"
  // as NormaliseOrigin (server/http/origin.hpp) gives it. Empty: no cross-origin access, and no
  // Access-Control-* header on any answer.
  std::vector<std::string> cors_origins;
  // Called at each SIGHUP (on an io thread) or Reload() (on its caller's thread), after the
  // certificate is reloaded, whether or not that worked: to re-read what else the process keeps
  // in files. Must be thread-safe; exceptions are logged and go no further.
  std::function<void()> on_reload;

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
  // Binds and listens; kUnavailable with the reason ("address already in use") when it cannot,
  // kInvalidArgument when the options are not valid or the TLS files cannot be loaded (the
  // message names the file).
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

  // Re-reads the TLS certificate and key (when TLS is on) into a new context that the
  // connections accepted from now on use (open ones keep theirs), then calls options.on_reload.
  // When the files cannot be loaded, the certificate in use stays: the error says why (naming
  // the file), and is logged. What SIGHUP does when handle_signals. Thread-safe.
  engine::Status Reload();

  // Thread-safe.
  HttpServerStats Stats() const;

 private:
  struct Impl;
  explicit HttpServer(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace campos::server
