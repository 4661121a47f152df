#include <utility>  // first: g++ 12 with C++20 needs it before Boost.Asio (std::exchange)

#include "server/http/http_server.hpp"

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
#include "server/http/stream_hub.hpp"

namespace campos::server {
namespace {

namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;
using Clock = std::chrono::steady_clock;

constexpr std::size_t kMaxDrainBytes = 4 << 20;
constexpr std::chrono::seconds kDrainTimeout{2};

std::chrono::steady_clock::duration Seconds(double s) {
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

// A WebSocket of /api/v1/stream: sends what the hub queues for its client, one message at a time,
// and reads the client's subscribe messages. Ends on a close (either side), an error, a ping
// that gets no answer, or the hub's request (too slow, shutting down).
// The kernel send buffer of a WebSocket connection: some seconds of positions for a site.
constexpr int kStreamSendBufferBytes = 64 << 10;

class WsSession : public Connection, public std::enable_shared_from_this<WsSession> {
 public:
  WsSession(beast::tcp_stream&& stream, std::shared_ptr<Shared> shared, api::StreamFilter filter,
            std::string remote, http::request<http::string_body>&& request)
      : ws_(std::move(stream)),
        shared_(std::move(shared)),
        hub_(shared_->options.stream_hub),
        filter_(std::move(filter)),
        remote_(std::move(remote)),
        request_(std::move(request)),
        close_timer_(ws_.get_executor()) {
    ++shared_->active;
  }

  ~WsSession() override {
    Abandon();
    if (--shared_->active == 0 && shared_->on_idle) shared_->on_idle();
  }

  void Start() {
    net::dispatch(ws_.get_executor(), [self = shared_from_this()] { self->Accept(); });
  }

  void Shutdown() override {
    net::post(ws_.get_executor(), [self = shared_from_this()] {
      self->shutting_down_ = true;
      if (self->accepted_) self->StartClose({1001, "server shutting down"});
    });
  }

  void Abandon() override {
    if (client_) client_->Detach();
  }

 private:
  void Accept() {
    const StreamHubOptions& options = hub_->options();
    beast::get_lowest_layer(ws_).expires_never();  // the WebSocket keeps its own time
    websocket::stream_base::timeout timeout{};
    timeout.handshake_timeout = Seconds(options.close_timeout_s);
    // Beast pings after half the idle time without a frame from the client, and closes after the
    // whole of it: a ping every ping_interval_s, as long again for the answer.
    timeout.idle_timeout = Seconds(2 * options.ping_interval_s);
    timeout.keep_alive_pings = true;
    ws_.set_option(timeout);
    ws_.set_option(websocket::stream_base::decorator(
        [server = shared_->options.server_header](websocket::response_type& res) {
          res.set(http::field::server, server);
        }));
    ws_.read_message_max(api::kMaxStreamClientMessageBytes);
    // A small kernel send buffer, so that a client that stops reading shows as a write that does
    // not finish (and the hub coalesces, then closes it) rather than as megabytes Linux would
    // otherwise buffer for it by autotuning.
    beast::error_code ignored;
    beast::get_lowest_layer(ws_).socket().set_option(
        net::socket_base::send_buffer_size(kStreamSendBufferBytes), ignored);
    ws_.async_accept(request_, [self = shared_from_this()](beast::error_code ec) {
      self->request_ = {};
      if (ec) return self->Fail(ec, "ws_accept");
      self->OnAccepted();
    });
  }

  void OnAccepted() {
    accepted_ = true;
    std::weak_ptr<WsSession> weak = weak_from_this();
    auto executor = ws_.get_executor();
    client_ = hub_->Connect(filter_, [weak, executor] {
      net::post(executor, [weak] {
        if (auto self = weak.lock()) self->OnWake();
      });
    });
    shared_->logger->Info("ws_open",
                          {{"remote", remote_}, {"path", std::string(api::kStreamPath)}});
    ws_.text(true);
    if (shutting_down_) return StartClose({1001, "server shutting down"});
    Read();
    Pump();
  }

  void OnWake() {
    if (closing_ || !client_) return;
    if (writing_) {
      if (auto close = client_->TakeClose()) StartClose(*close);
      return;
    }
    Pump();
  }

  void Pump() {
    if (closing_ || writing_) return;
    std::optional<StreamClient::Item> item = client_->Next();
    if (!item) return;  // idle until the hub wakes us
    if (item->close) return StartClose(*item->close);
    writing_ = true;
    current_ = std::move(item->text);
    ws_.async_write(net::buffer(*current_),
                    [self = shared_from_this()](beast::error_code ec, std::size_t) {
                      self->writing_ = false;
                      self->current_.reset();
                      if (ec) return self->Fail(ec, "ws_write");
                      self->client_->Sent();
                      self->Pump();
                    });
  }

  void Read() {
    ws_.async_read(read_buffer_, [self = shared_from_this()](beast::error_code ec, std::size_t) {
      if (ec) return self->Fail(ec, "ws_read");
      std::string text = beast::buffers_to_string(self->read_buffer_.data());
      self->read_buffer_.consume(self->read_buffer_.size());
      if (!self->closing_) {
        if (self->ws_.got_text()) {
          self->client_->Receive(text);
        } else {
          self->client_->Receive("binary frame");  // answered as an error in words
        }
      }
      self->Read();
    });
  }

  // Sends the close frame (after a write in flight, if any); the socket goes when the client
  // answers, or after close_timeout_s in any case.
  void StartClose(const StreamClose& close) {
    if (closing_) return;
    closing_ = true;
    shared_->logger->Info("ws_closing",
                          {{"remote", remote_}, {"code", close.code}, {"reason", close.reason}});
    close_timer_.expires_after(Seconds(hub_->options().close_timeout_s));
    close_timer_.async_wait([self = shared_from_this()](beast::error_code ec) {
      if (ec) return;
      self->CloseSocket();
    });
    ws_.async_close(
        websocket::close_reason(static_cast<websocket::close_code>(close.code), close.reason),
        [self = shared_from_this()](beast::error_code ec) {
          if (ec) return self->Fail(ec, "ws_close");
          // The read loop sees the client's close answer and ends the session.
        });
  }

  void Fail(beast::error_code ec, const char* what) {
    if (ec != net::error::operation_aborted && ec != websocket::error::closed) {
      shared_->logger->Debug("ws_error",
                             {{"remote", remote_}, {"op", what}, {"error", ec.message()}});
    }
    if (ec == websocket::error::closed && !closing_) {
      shared_->logger->Info("ws_closed_by_client", {{"remote", remote_}});
    }
    CloseSocket();
  }

  void CloseSocket() {
    closing_ = true;
    close_timer_.cancel();
    beast::error_code ignored;
    auto& socket = beast::get_lowest_layer(ws_).socket();
    if (socket.is_open()) {
      socket.shutdown(tcp::socket::shutdown_both, ignored);
      socket.close(ignored);
    }
    if (client_) client_->Detach();
  }

  websocket::stream<beast::tcp_stream> ws_;
  std::shared_ptr<Shared> shared_;
  StreamHub* hub_;
  api::StreamFilter filter_;
  std::string remote_;
  http::request<http::string_body> request_;  // the upgrade request, until accepted
  net::steady_timer close_timer_;
  std::shared_ptr<StreamClient> client_;
  std::shared_ptr<const std::string> current_;  // the message being written
  beast::flat_buffer read_buffer_;
  bool accepted_ = false;
  bool writing_ = false;
  bool closing_ = false;
  bool shutting_down_ = false;
};

// A streamed response (api::Response::stream, the live MJPEG): the header and the prologue, then
// a part at each tick of the stream's rate while the client is within its byte rate and has
// taken the previous part; ticks are skipped (counted) otherwise, so a slow client gets fewer
// frames and never a backlog, and holds nothing but its socket. A read stays pending all along,
// so that a client that goes away is noticed (end of file, reset) even while no part is due.
// Ends when the client leaves, a write fails, the stream ends (kEnd) or the server stops.
constexpr int kPartsSendBufferBytes = 256 << 10;

class PartSession : public Connection, public std::enable_shared_from_this<PartSession> {
 public:
  PartSession(beast::tcp_stream&& stream, std::shared_ptr<Shared> shared, std::string remote,
              std::string target, std::shared_ptr<api::PartStream> parts, std::string header)
      : stream_(std::move(stream)),
        shared_(std::move(shared)),
        remote_(std::move(remote)),
        target_(std::move(target)),
        parts_(std::move(parts)),
        header_(std::move(header)),
        timer_(stream_.get_executor()),
        rate_(shared_->options.mjpeg_bytes_per_second),
        tokens_(rate_) {
    ++shared_->active;
    ++shared_->parts_total;
  }

  ~PartSession() override {
    double seconds = std::chrono::duration<double>(Clock::now() - opened_).count();
    shared_->logger->Info("mjpeg_closed", {{"remote", remote_},
                                           {"target", api::RedactTokens(target_).substr(0, 256)},
                                           {"parts", sent_},
                                           {"skipped", skipped_},
                                           {"bytes", bytes_},
                                           {"seconds", std::round(seconds * 1000) / 1000},
                                           {"reason", end_reason_}});
    --shared_->parts_open;  // taken by the Session that handed the connection over
    if (--shared_->active == 0 && shared_->on_idle) shared_->on_idle();
  }

  void Start() {
    net::dispatch(stream_.get_executor(), [self = shared_from_this()] { self->WriteHeader(); });
  }

  void Shutdown() override {
    net::post(stream_.get_executor(),
              [self = shared_from_this()] { self->End("server stopping"); });
  }

 private:
  void WriteHeader() {
    if (ended_) return;
    stream_.expires_never();  // the connection lasts as long as the client watches
    beast::error_code ignored;
    // Some frames' worth: a client that reads slower than the parts come shows as a write that
    // does not finish (its next ticks are skipped), not as megabytes buffered for it.
    stream_.socket().set_option(net::socket_base::send_buffer_size(kPartsSendBufferBytes), ignored);
    writing_ = true;
    net::async_write(stream_, net::buffer(header_),
                     [self = shared_from_this()](beast::error_code ec, std::size_t) {
                       self->writing_ = false;
                       if (ec) return self->End("write failed: " + ec.message());
                       self->last_refill_ = Clock::now();
                       self->Read();
                       self->Tick();  // the first picture at once, then on the shared ticks
                     });
  }

  // Bytes from the client are not expected (a browser sends none); they are read and dropped.
  void Read() {
    stream_.async_read_some(
        net::buffer(read_buffer_), [self = shared_from_this()](beast::error_code ec, std::size_t) {
          if (ec) {
            return self->End(ec == net::error::eof ? "client left" : "read: " + ec.message());
          }
          self->Read();
        });
  }

  // The next multiple of the period on the steady clock: clients at one rate tick together.
  void Schedule() {
    if (ended_) return;
    const double fps = parts_->parts_per_second();
    const double now_s = std::chrono::duration<double>(Clock::now().time_since_epoch()).count();
    const double next_s = (std::floor(now_s * fps) + 1) / fps;
    timer_.expires_at(Clock::time_point(
        std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(next_s))));
    timer_.async_wait([self = shared_from_this()](beast::error_code ec) {
      if (ec) return;
      self->Tick();
    });
  }

  void Tick() {
    if (ended_) return;
    // A token bucket of one second at the client's byte rate; a part may take it into debt, which
    // later ticks pay back by being skipped. So over any time T the client gets at most
    // rate * (T + 1 s) bytes plus one part.
    const auto now = Clock::now();
    tokens_ = std::min(rate_,
                       tokens_ + rate_ * std::chrono::duration<double>(now - last_refill_).count());
    last_refill_ = now;
    if (writing_ || tokens_ < 0) {
      ++skipped_;
      ++shared_->parts_skipped;
      return Schedule();
    }
    api::PartStream::Part part;
    api::PartStream::Poll poll = parts_->Next(&part);
    if (poll == api::PartStream::Poll::kEnd) return End("stream ended");
    if (poll == api::PartStream::Poll::kPart) Write(std::move(part));
    Schedule();
  }

  void Write(api::PartStream::Part&& part) {
    current_ = std::move(part);
    const std::size_t size =
        current_.head.size() + (current_.body ? current_.body->size() : 0) + current_.tail.size();
    tokens_ -= static_cast<double>(size);
    writing_ = true;
    std::array<net::const_buffer, 3> buffers{
        net::buffer(current_.head),
        current_.body ? net::buffer(*current_.body) : net::const_buffer(),
        net::buffer(current_.tail)};
    net::async_write(stream_, buffers,
                     [self = shared_from_this(), size](beast::error_code ec, std::size_t) {
                       self->writing_ = false;
                       self->current_ = {};
                       if (ec) return self->End("write failed: " + ec.message());
                       ++self->sent_;
                       self->bytes_ += static_cast<std::int64_t>(size);
                       ++self->shared_->parts_sent;
                       self->shared_->parts_bytes += static_cast<std::int64_t>(size);
                     });
  }

  // Closes the socket: what is pending (the read, a write, the timer) ends with an error and
  // lets go of the session.
  void End(std::string reason) {
    if (ended_) return;
    ended_ = true;
    end_reason_ = std::move(reason);
    timer_.cancel();
    beast::error_code ignored;
    stream_.socket().shutdown(tcp::socket::shutdown_both, ignored);
    stream_.socket().close(ignored);
  }

  beast::tcp_stream stream_;
  std::shared_ptr<Shared> shared_;
  std::string remote_;
  std::string target_;
  std::shared_ptr<api::PartStream> parts_;
  std::string header_;  // the response header and the body's prologue
  net::steady_timer timer_;
  api::PartStream::Part current_;  // the part being written
  std::array<char, 512> read_buffer_{};
  const double rate_;  // bytes per second
  double tokens_;      // bytes the client may be sent now
  Clock::time_point last_refill_ = Clock::now();
  const Clock::time_point opened_ = Clock::now();
  std::int64_t sent_ = 0;
  std::int64_t skipped_ = 0;
  std::int64_t bytes_ = 0;
  std::string end_reason_;
  bool writing_ = false;
  bool ended_ = false;
};

// 429 for a client over its rate; Retry-After in whole seconds (RFC 9110 10.2.3), at least 1.
api::Response TooManyRequests(Clock::duration wait) {
  auto seconds = std::max<long long>(1, std::chrono::ceil<std::chrono::seconds>(wait).count());
  api::Response r = api::Problem(
      api::ProblemKind::kTooManyRequests,
      "this client is over its request rate; retry in " + std::to_string(seconds) + " s");
  r.headers.emplace_back("Retry-After", std::to_string(seconds));
  return r;
}

// The answer to a connection beyond max_connections, written before it is closed.
const std::string& TooManyConnections() {
  static const std::string answer = [] {
    api::Response r =
        api::Problem(api::ProblemKind::kUnavailable, "too many open connections; retry later");
    return "HTTP/1.1 503 Service Unavailable\r\nContent-Type: " + r.content_type +
           "\r\nRetry-After: 1\r\nConnection: close\r\nContent-Length: " +
           std::to_string(r.body.size()) + "\r\n\r\n" + r.body;
  }();
  return answer;
}

class Session : public Connection, public std::enable_shared_from_this<Session> {
 public:
  Session(tcp::socket&& socket, std::shared_ptr<Shared> shared)
      : stream_(std::move(socket)), shared_(std::move(shared)), executor_(stream_.get_executor()) {
    ++shared_->active;
    beast::error_code ec;
    auto endpoint = stream_.socket().remote_endpoint(ec);
    if (!ec) {
      client_ = RateLimitKey(endpoint.address().to_string());
      remote_ = endpoint.address().to_string() + ":" + std::to_string(endpoint.port());
    }
  }

  ~Session() override {
    if (--shared_->active == 0 && shared_->on_idle) shared_->on_idle();
  }

  void Start() {
    net::dispatch(stream_.get_executor(), [self = shared_from_this()] { self->ReadHeader(); });
  }

  // Posted by the server on stop: a connection waiting for its next request closes now; one in
  // the middle of a request closes after its answer.
  void Shutdown() override {
    net::post(executor_, [self = shared_from_this()] {
      self->closing_ = true;
      if (self->idle_ && !self->upgraded_) self->stream_.socket().cancel();
    });
  }

 private:
  void ReadHeader() {
    parser_.emplace();
    parser_->body_limit(shared_->options.max_body_bytes);
    parser_->header_limit(static_cast<std::uint32_t>(shared_->options.max_header_bytes));
    stream_.expires_after(shared_->options.read_timeout);
    idle_ = true;
    http::async_read_header(
        stream_, buffer_, *parser_,
        [self = shared_from_this()](beast::error_code ec, std::size_t) { self->OnHeader(ec); });
  }

  void OnHeader(beast::error_code ec) {
    idle_ = false;
    if (ec) return OnReadError(ec);
    started_ = Clock::now();
    auto& req = parser_->get();
    if (api::EqualsIgnoreCase(std::string_view(req[http::field::expect]), "100-continue") &&
        !parser_->is_done()) {
      continue_.emplace(http::status::continue_, req.version());
      http::async_write(stream_, *continue_,
                        [self = shared_from_this()](beast::error_code wec, std::size_t) {
                          if (wec) return self->Fail(wec, "write 100-continue");
                          self->ReadBody();
                        });
      return;
    }
    ReadBody();
  }

  void ReadBody() {
    http::async_read(stream_, buffer_, *parser_,
                     [self = shared_from_this()](beast::error_code ec, std::size_t) {
                       if (ec) return self->OnReadError(ec);
                       self->HandleRequest();
                     });
  }

  void OnReadError(beast::error_code ec) {
    if (ec == http::error::end_of_stream || ec == net::error::operation_aborted ||
        ec == net::error::eof || ec == net::error::connection_reset) {
      return Close(false);
    }
    if (ec == beast::error::timeout) {
      shared_->logger->Debug("http_timeout", {{"remote", remote_}});
      return Close(false);
    }
    if (ec == http::error::partial_message) {
      shared_->logger->Info("http_truncated", {{"remote", remote_}});
      return Close(false);
    }
    // The request cannot be read; answer once, then close.
    std::string what = ec.message();
    api::Response problem;
    if (ec == http::error::body_limit) {
      problem = api::Problem(
          api::ProblemKind::kPayloadTooLarge,
          "the body is larger than " + std::to_string(shared_->options.max_body_bytes) + " bytes");
    } else if (ec == http::error::header_limit) {
      problem = api::Problem(api::ProblemKind::kHeaderTooLarge,
                             "the request header is larger than " +
                                 std::to_string(shared_->options.max_header_bytes) + " bytes");
    } else if (ec.category() == http::make_error_code(http::error::bad_target).category()) {
      problem = api::Problem(api::ProblemKind::kBadRequest, "malformed HTTP request: " + what);
    } else {
      return Fail(ec, "read");
    }
    shared_->logger->Info("http_rejected",
                          {{"remote", remote_}, {"status", problem.status}, {"reason", what}});
    started_ = Clock::now();
    std::string method = "-";
    std::string target = "-";
    if (parser_->is_header_done()) {
      method = std::string(parser_->get().method_string());
      target = std::string(parser_->get().target());
    }
    Write(problem, /*keep_alive=*/false, method, target);
  }

  void HandleRequest() {
    auto& req = parser_->get();
    api::Request request;
    request.method = std::string(req.method_string());
    // HEAD is GET without the body (RFC 9110 9.3.2), on every GET route: answered by the GET
    // handler, then written with the same headers and no body (see Write).
    const bool head = req.method() == http::verb::head;
    if (head) request.method = "GET";
    const std::string logged_method = head ? "HEAD" : request.method;
    request.target = std::string(req.target());
    for (const auto& field : req) {
      request.headers.emplace_back(std::string(field.name_string()), std::string(field.value()));
    }
    if (Clock::duration wait{}; !shared_->limiter.Allow(client_, Clock::now(), &wait)) {
      return Write(TooManyRequests(wait), req.keep_alive() && !closing_, logged_method,
                   request.target);
    }
    if (shared_->options.stream_hub != nullptr && websocket::is_upgrade(req) &&
        api::PathOf(request.target) == api::kStreamPath) {
      return Upgrade(request);
    }
    request.body = std::move(req.body());
    api::Response response;
    try {
      response = shared_->handler(request);
    } catch (const std::exception& e) {
      shared_->logger->Error("handler_exception", {{"target", request.target}, {"what", e.what()}});
      response = api::Problem(api::ProblemKind::kInternal, "internal error; see the server log");
    }
    const bool streamed = response.stream != nullptr;
    if (streamed) {
      // HEAD: the header alone (req's own method: HEAD is answered by the GET handler).
      if (head || response.status != 200) {
        response.stream.reset();
        response.body.clear();
      } else {
        return StreamParts(std::move(response), request.method, request.target);
      }
    }
    Write(response, req.keep_alive() && !closing_, logged_method, request.target, streamed);
  }

  // A streamed response: within the server's limit of them, the connection goes to a
  // PartSession; beyond it, 503 with Retry-After.
  void StreamParts(api::Response response, const std::string& method, const std::string& target) {
    const int limit = shared_->options.max_mjpeg_clients;
    int open = shared_->parts_open.load();
    do {
      if (open >= limit || closing_) {
        ++shared_->parts_refused;
        api::Response busy =
            api::Problem(api::ProblemKind::kUnavailable,
                         closing_ ? "the server is stopping"
                                  : "this server already streams " + std::to_string(limit) +
                                        " live views, its most; retry later");
        busy.headers.emplace_back("Retry-After", "5");
        return Write(busy, parser_->get().keep_alive() && !closing_, method, target);
      }
    } while (!shared_->parts_open.compare_exchange_weak(open, open + 1));
    std::string header = "HTTP/1.1 200 OK\r\nServer: " + shared_->options.server_header +
                         "\r\nContent-Type: " + response.content_type + "\r\n";
    for (const auto& [name, value] : response.headers) header += name + ": " + value + "\r\n";
    header += "Connection: close\r\n\r\n" + response.body;
    double ms = std::chrono::duration<double, std::milli>(Clock::now() - started_).count();
    shared_->logger->Info("http_request", {{"method", method},
                                           {"target", api::RedactTokens(target).substr(0, 256)},
                                           {"status", 200},
                                           {"streamed", true},
                                           {"ms", std::round(ms * 1000) / 1000},
                                           {"remote", remote_}});
    upgraded_ = true;
    auto session = std::make_shared<PartSession>(std::move(stream_), shared_, remote_, target,
                                                 std::move(response.stream), std::move(header));
    bool registered = shared_->Register(session);
    session->Start();
    if (!registered || closing_) session->Shutdown();
  }

  // Checks the token and the query, then hands the connection to a WebSocket session.
  void Upgrade(const api::Request& request) {
    api::Response rejection;
    std::optional<api::StreamFilter> filter =
        api::AcceptStreamRequest(request, shared_->options.stream_token, &rejection);
    if (!filter) {
      return Write(rejection, parser_->get().keep_alive() && !closing_, request.method,
                   request.target);
    }
    upgraded_ = true;
    auto ws = std::make_shared<WsSession>(std::move(stream_), shared_, std::move(*filter), remote_,
                                          parser_->release());
    bool open = shared_->Register(ws);
    ws->Start();
    if (!open || closing_) ws->Shutdown();
  }

  // `streamed`: the answer of a HEAD whose GET streams parts (it has no length to give).
  void Write(const api::Response& response, bool keep_alive, const std::string& method,
             const std::string& target, bool streamed = false) {
    auto res = std::make_shared<http::response<http::string_body>>();
    res->version(11);
    res->result(static_cast<unsigned>(response.status));
    res->set(http::field::server, shared_->options.server_header);
    if (!response.content_type.empty()) res->set(http::field::content_type, response.content_type);
    for (const auto& [name, value] : response.headers) res->insert(name, value);
    res->body() = response.body;
    res->keep_alive(keep_alive);
    res->prepare_payload();
    // RFC 9110 8.6: no Content-Length on 204 or 304.
    if (response.status == 204 || response.status == 304) res->erase(http::field::content_length);
    // A HEAD's answer: the GET's headers, its Content-Length included, and no body.
    if (method == "HEAD") {
      const std::size_t length = res->body().size();
      res->body().clear();
      if (streamed) {
        res->erase(http::field::content_length);
      } else if (response.status != 204 && response.status != 304) {
        res->content_length(length);
      }
    }
    double ms = std::chrono::duration<double, std::milli>(Clock::now() - started_).count();
    shared_->logger->Info("http_request", {{"method", method},
                                           {"target", api::RedactTokens(target).substr(0, 256)},
                                           {"status", response.status},
                                           {"bytes", response.body.size()},
                                           {"ms", std::round(ms * 1000) / 1000},
                                           {"remote", remote_}});
    response_ = res;
    http::async_write(stream_, *res,
                      [self = shared_from_this(), keep_alive](beast::error_code ec, std::size_t) {
                        self->response_.reset();
                        if (ec) return self->Fail(ec, "write");
                        if (!keep_alive || self->closing_) return self->Close(true);
                        self->ReadHeader();
                      });
  }

  void Fail(beast::error_code ec, const char* what) {
    if (ec != net::error::operation_aborted) {
      shared_->logger->Debug("http_error",
                             {{"remote", remote_}, {"op", what}, {"error", ec.message()}});
    }
    Close(false);
  }

  // Ends the connection. With `linger`, half-closes first and reads what the client still sends
  // (briefly), so that an early answer such as 413 is not lost to a TCP reset.
  void Close(bool linger) {
    beast::error_code ignored;
    if (!linger) {
      stream_.socket().shutdown(tcp::socket::shutdown_both, ignored);
      stream_.socket().close(ignored);
      return;
    }
    stream_.socket().shutdown(tcp::socket::shutdown_send, ignored);
    stream_.expires_after(kDrainTimeout);
    Drain();
  }

  void Drain() {
    stream_.async_read_some(net::buffer(drain_),
                            [self = shared_from_this()](beast::error_code ec, std::size_t n) {
                              self->drained_ += n;
                              if (ec || self->drained_ > kMaxDrainBytes) {
                                beast::error_code ignored;
                                self->stream_.socket().close(ignored);
                                return;
                              }
                              self->Drain();
                            });
  }

  beast::tcp_stream stream_;
  std::shared_ptr<Shared> shared_;
  net::any_io_executor executor_;  // stream_'s, kept: stream_ is moved out on an upgrade
  beast::flat_buffer buffer_;
  std::optional<http::request_parser<http::string_body>> parser_;
  std::optional<http::response<http::empty_body>> continue_;
  std::shared_ptr<http::response<http::string_body>> response_;
  std::array<char, 8192> drain_{};
  std::size_t drained_ = 0;
  std::string remote_ = "?";
  std::string client_ = "?";  // the rate limiter's key
  Clock::time_point started_ = Clock::now();
  bool idle_ = false;      // waiting for the next request's header
  bool closing_ = false;   // the server is stopping
  bool upgraded_ = false;  // stream_ now belongs to a WsSession
};

}  // namespace

struct HttpServer::Impl {
  explicit Impl(int threads)
      : ioc(threads),
        strand(net::make_strand(ioc)),
        acceptor(strand),
        signals(strand),
        grace(strand) {}

  void Accept() {
    acceptor.async_accept(net::make_strand(ioc), [this](beast::error_code ec, tcp::socket socket) {
      if (ec) {
        if (ec == net::error::operation_aborted || stopping) return;
        shared->logger->Warn("http_accept_failed", {{"error", ec.message()}});
        // Out of file descriptors and the like: back off a little rather than spin.
        grace.expires_after(std::chrono::milliseconds(50));
        grace.async_wait([this](beast::error_code) {
          if (!stopping) Accept();
        });
        return;
      }
      if (shared->active.load() >= shared->options.max_connections) {
        RefuseConnection(std::move(socket));
        return Accept();
      }
      auto session = std::make_shared<Session>(std::move(socket), shared);
      bool open = shared->Register(session);
      session->Start();
      if (!open) session->Shutdown();
      Accept();
    });
  }

  // A connection beyond the limit: a 503 into its empty send buffer (so it never blocks), then
  // closed. Logged at most once a second while it lasts.
  void RefuseConnection(tcp::socket socket) {
    beast::error_code ignored;
    socket.non_blocking(true, ignored);
    socket.write_some(net::buffer(TooManyConnections()), ignored);
    socket.shutdown(tcp::socket::shutdown_both, ignored);
    socket.close(ignored);
    ++refused;
    auto now = Clock::now();
    if (now - last_refusal_log >= std::chrono::seconds(1)) {
      shared->logger->Warn(
          "http_connection_limit",
          {{"max_connections", shared->options.max_connections}, {"refused", refused}});
      last_refusal_log = now;
    }
  }

  // Runs on `strand`.
  void DoStop() {
    if (stopping) return;
    stopping = true;
    shared->logger->Info("http_stopping", {{"open_connections", shared->active.load()}});
    beast::error_code ignored;
    acceptor.close(ignored);
    signals.cancel(ignored);
    grace.cancel();
    for (auto& connection : shared->Open(/*stop=*/true)) connection->Shutdown();
    if (shared->active.load() == 0) return;
    grace.expires_after(shared->options.shutdown_grace);
    grace.async_wait([this](beast::error_code ec) {
      if (ec) return;  // every session ended in time
      shared->logger->Warn("http_stop_forced", {{"open_connections", shared->active.load()}});
      ioc.stop();
    });
  }

  net::io_context ioc;
  net::strand<net::io_context::executor_type> strand;
  tcp::acceptor acceptor;
  net::signal_set signals;
  net::steady_timer grace;
  std::shared_ptr<Shared> shared;
  bool stopping = false;  // on `strand` only
  long refused = 0;       // connections refused over max_connections; on `strand`
  Clock::time_point last_refusal_log{};
  std::uint16_t port = 0;
};

bool HttpServerOptions::IsValid(std::string* error) const {
  if (threads < 1 || threads > 256) {
    *error = "threads must be from 1 to 256";
    return false;
  }
  if (max_body_bytes == 0 || max_header_bytes < 1024) {
    *error = "body and header limits are too small";
    return false;
  }
  if (max_connections < 1) {
    *error = "max_connections must be at least 1";
    return false;
  }
  if (max_mjpeg_clients < 1) {
    *error = "max_mjpeg_clients must be at least 1";
    return false;
  }
  if (!(mjpeg_bytes_per_second >= 1000)) {
    *error = "mjpeg_bytes_per_second must be at least 1000";
    return false;
  }
  return rate_limit.IsValid(error);
}

HttpServer::HttpServer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

HttpServer::~HttpServer() {
  if (impl_->shared) impl_->shared->on_idle = nullptr;
}

engine::Result<std::unique_ptr<HttpServer>> HttpServer::Create(const HttpServerOptions& options,
                                                               RequestHandler handler,
                                                               const Logger* logger) {
  std::string error;
  if (!options.IsValid(&error)) return engine::InvalidArgument(error);
  auto impl = std::make_unique<Impl>(options.threads);
  std::string where = options.host + ":" + std::to_string(options.port);
  beast::error_code ec;
  tcp::resolver resolver(impl->ioc);
  auto results = resolver.resolve(options.host, std::to_string(options.port),
                                  tcp::resolver::passive | tcp::resolver::numeric_service, ec);
  if (ec || results.empty()) {
    return engine::Unavailable("cannot listen on " + where + ": cannot resolve '" + options.host +
                               "': " + ec.message());
  }
  tcp::endpoint endpoint = results.begin()->endpoint();
  auto& acceptor = impl->acceptor;
  if (acceptor.open(endpoint.protocol(), ec); ec) {
    return engine::Unavailable("cannot listen on " + where + ": " + ec.message());
  }
  acceptor.set_option(net::socket_base::reuse_address(true), ec);
  if (acceptor.bind(endpoint, ec); ec) {
    return engine::Unavailable("cannot listen on " + where + ": " + ec.message());
  }
  if (acceptor.listen(net::socket_base::max_listen_connections, ec); ec) {
    return engine::Unavailable("cannot listen on " + where + ": " + ec.message());
  }
  impl->port = acceptor.local_endpoint().port();
  impl->shared = std::make_shared<Shared>(options);
  impl->shared->handler = std::move(handler);
  impl->shared->logger = logger;
  Impl* raw = impl.get();
  impl->shared->on_idle = [raw] {
    net::post(raw->strand, [raw] {
      if (raw->stopping) raw->grace.cancel();
    });
  };
  return std::unique_ptr<HttpServer>(new HttpServer(std::move(impl)));
}

std::uint16_t HttpServer::port() const { return impl_->port; }

void HttpServer::Run() {
  Impl& impl = *impl_;
  if (impl.shared->options.handle_signals) {
    impl.signals.add(SIGINT);
    impl.signals.add(SIGTERM);
    impl.signals.async_wait([&impl](beast::error_code ec, int signal) {
      if (ec) return;
      impl.shared->logger->Info("signal", {{"signal", signal == SIGINT ? "SIGINT" : "SIGTERM"}});
      impl.DoStop();
    });
  }
  net::post(impl.strand, [&impl] {
    if (!impl.stopping) impl.Accept();
  });
  std::vector<std::thread> threads;
  for (int i = 1; i < impl.shared->options.threads; ++i) {
    threads.emplace_back([&impl] { impl.ioc.run(); });
  }
  impl.ioc.run();
  for (auto& t : threads) t.join();
  // No io thread runs now: sessions left over (a forced stop) let go of the hub, so that it
  // never wakes a session of a finished io_context.
  for (auto& connection : impl.shared->Open(/*stop=*/false)) connection->Abandon();
}

HttpServerStats HttpServer::Stats() const {
  const Shared& s = *impl_->shared;
  HttpServerStats stats;
  stats.mjpeg_clients = s.parts_open.load();
  stats.mjpeg_clients_total = s.parts_total.load();
  stats.mjpeg_refused = s.parts_refused.load();
  stats.mjpeg_parts_sent = s.parts_sent.load();
  stats.mjpeg_ticks_skipped = s.parts_skipped.load();
  stats.mjpeg_bytes_sent = s.parts_bytes.load();
  return stats;
}

void HttpServer::Stop() {
  Impl* impl = impl_.get();
  net::post(impl->strand, [impl] { impl->DoStop(); });
}

}  // namespace campos::server
