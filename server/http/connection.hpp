// The HTTP server's sessions (server/http/http_server.cpp, their only includer) share this: the
// two streams a session runs over (plain TCP, or TLS over TCP), how either ends, the headers the
// transport adds to every answer, a connection as the server sees it on stop, and what every
// session shares with the server (its options, the request handler, the limiter, the CORS
// policy, the counters, the open connections).
#pragma once

#include <utility>  // first: g++ 12 with C++20 needs it before Boost.Asio (std::exchange)

#include <array>
#include <atomic>
#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/ssl.hpp>
#include <boost/beast/websocket.hpp>
#include <boost/beast/websocket/ssl.hpp>
#include <cmath>
#include <list>
#include <optional>
#include <string_view>
#include <thread>
#include <type_traits>
#include <vector>

#include "api/problem.hpp"
#include "api/router.hpp"
#include "api/stream_messages.hpp"
#include "engine/thread_annotations.hpp"
#include "server/http/http_server.hpp"
#include "server/http/origin.hpp"
#include "server/http/stream_hub.hpp"

namespace campos::server::http_internal {

namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
namespace ssl = net::ssl;
using tcp = net::ip::tcp;
using Clock = std::chrono::steady_clock;

// The two streams a session runs over. Each session is a template on its stream, so that a
// connection is handed on (HTTP to WebSocket or to a streamed response) without a copy.
using PlainStream = beast::tcp_stream;
using TlsStream = beast::ssl_stream<beast::tcp_stream>;
template <typename Stream>
inline constexpr bool kIsTls = std::is_same_v<Stream, TlsStream>;

constexpr std::size_t kMaxDrainBytes = 4 << 20;
// How long a closing connection waits for its client: to take an early answer (the drain of a
// plain connection) or to answer TLS's close_notify.
constexpr std::chrono::seconds kDrainTimeout{2};

// Closes the socket under a stream at once (no TLS close_notify): what is pending on it ends
// with operation_aborted.
template <typename Stream>
void CloseSocket(Stream& stream) {
  beast::error_code ignored;
  auto& socket = beast::get_lowest_layer(stream).socket();
  if (!socket.is_open()) return;
  socket.shutdown(tcp::socket::shutdown_both, ignored);
  socket.close(ignored);
}

// Sends TLS's close_notify (within kDrainTimeout), then calls `then()`. It does not wait for the
// client's own close_notify (TLS lets either side close without it): a browser holding an idle
// keep-alive connection would send it only when it next read, and a stop would wait for that.
// Nothing else may be pending on the stream. `then` keeps the session alive.
template <typename Then>
void SendCloseNotify(TlsStream& stream, Then then) {
  if (!beast::get_lowest_layer(stream).socket().is_open()) return then();
  // As if the client's had come: SSL_shutdown then sends ours and is done.
  SSL* ssl = stream.native_handle();
  SSL_set_shutdown(ssl, SSL_get_shutdown(ssl) | SSL_RECEIVED_SHUTDOWN);
  beast::get_lowest_layer(stream).expires_after(kDrainTimeout);
  stream.async_shutdown([then = std::move(then)](beast::error_code) mutable { then(); });
}

// The headers the transport sets on every answer, whatever the handler gave: browsers must not
// guess a type other than the one sent, nor tell other sites which page linked them; over TLS,
// browsers are to use HTTPS alone with this host for a year (RFC 6797). Not on a plain answer,
// where a browser ignores it (the redirect of the TLS port's plain requests).
inline std::vector<std::pair<std::string_view, std::string_view>> TransportHeaders(bool tls) {
  std::vector<std::pair<std::string_view, std::string_view>> headers = {
      {"X-Content-Type-Options", "nosniff"}, {"Referrer-Policy", "no-referrer"}};
  if (tls) headers.emplace_back("Strict-Transport-Security", "max-age=31536000");
  return headers;
}

inline std::chrono::steady_clock::duration Seconds(double s) {
  return std::chrono::duration_cast<std::chrono::steady_clock::duration>(
      std::chrono::duration<double>(s));
}

// An open connection, HTTP or WebSocket, as the server sees it on stop.
class Connection {
 public:
  virtual ~Connection() = default;
  // Thread-safe: the connection winds down on its own strand.
  virtual void Shutdown() = 0;
  // After the io threads ended: let go of everything outside the server (the stream hub).
  virtual void Abandon() {}
};

// What every session shares with the server. Lives as long as the longest session.
struct Shared {
  explicit Shared(const HttpServerOptions& o)
      : options(o), limiter(o.rate_limit), cors(o.cors_origins) {}

  HttpServerOptions options;
  RequestHandler handler;
  const Logger* logger = nullptr;
  RateLimiter limiter;
  const CorsPolicy cors;
  std::atomic<int> active{0};
  // Streamed responses (api::PartStream: the live MJPEG).
  std::atomic<int> parts_open{0};
  std::atomic<std::int64_t> parts_total{0};
  std::atomic<std::int64_t> parts_refused{0};
  std::atomic<std::int64_t> parts_sent{0};
  std::atomic<std::int64_t> parts_skipped{0};
  std::atomic<std::int64_t> parts_bytes{0};
  std::function<void()> on_idle;  // called (from any thread) when `active` drops to zero

  // False once the server is stopping: the caller shuts the connection down itself.
  bool Register(const std::shared_ptr<Connection>& connection) {
    MutexLock lock(&connections_mutex);
    std::erase_if(connections, [](const std::weak_ptr<Connection>& c) { return c.expired(); });
    connections.push_back(connection);
    return !stopping;
  }
  // Marks the server stopping; the connections open now.
  std::vector<std::shared_ptr<Connection>> Open(bool stop) {
    MutexLock lock(&connections_mutex);
    if (stop) stopping = true;
    std::vector<std::shared_ptr<Connection>> open;
    for (auto& weak : connections) {
      if (auto c = weak.lock()) open.push_back(std::move(c));
    }
    return open;
  }

  Mutex connections_mutex;
  std::list<std::weak_ptr<Connection>> connections GUARDED_BY(connections_mutex);
  bool stopping GUARDED_BY(connections_mutex) = false;
};

}  // namespace campos::server::http_internal
