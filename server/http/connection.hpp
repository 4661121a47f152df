// The HTTP server's sessions (server/http/http_server.cpp, their only includer) share this: a
// connection as the server sees it on stop, and what every session shares with the server (its
// options, the request handler, the limiter, the counters, the open connections).
#pragma once

#include <utility>  // first: g++ 12 with C++20 needs it before Boost.Asio (std::exchange)

#include <array>
#include <atomic>
#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <cmath>
#include <list>
#include <optional>
#include <thread>
#include <vector>

#include "api/problem.hpp"
#include "api/router.hpp"
#include "api/stream_messages.hpp"
#include "engine/thread_annotations.hpp"
#include "server/http/http_server.hpp"
#include "server/http/stream_hub.hpp"

namespace campos::server::http_internal {

namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;
using Clock = std::chrono::steady_clock;

constexpr std::size_t kMaxDrainBytes = 4 << 20;
constexpr std::chrono::seconds kDrainTimeout{2};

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
  explicit Shared(const HttpServerOptions& o) : options(o), limiter(o.rate_limit) {}

  HttpServerOptions options;
  RequestHandler handler;
  const Logger* logger = nullptr;
  RateLimiter limiter;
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
