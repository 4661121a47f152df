// One HTTP/1.1 connection, over plain TCP or TLS: reads requests, applies the limits, answers
// through the request handler, and hands a WebSocket upgrade or a streamed response to its own
// session; or, for a plain request on the TLS port, answers 308 to https://. Also the session
// that tells TLS from plain HTTP on the TLS port. Internal to server/http/http_server.cpp.
#pragma once

#include <utility>  // first: g++ 12 with C++20 needs it before Boost.Asio (std::exchange)

#include "server/http/connection.hpp"
#include "server/http/part_session.hpp"
#include "server/http/ws_session.hpp"

namespace campos::server::http_internal {

// 429 for a client over its rate; Retry-After in whole seconds (RFC 9110 10.2.3), at least 1.
inline api::Response TooManyRequests(Clock::duration wait) {
  auto seconds = std::max<long long>(1, std::chrono::ceil<std::chrono::seconds>(wait).count());
  api::Response r = api::Problem(
      api::ProblemKind::kTooManyRequests,
      "this client is over its request rate; retry in " + std::to_string(seconds) + " s");
  r.headers.emplace_back("Retry-After", std::to_string(seconds));
  return r;
}

// The answer to a connection beyond max_connections, written before it is closed.
inline const std::string& TooManyConnections() {
  static const std::string answer = [] {
    api::Response r =
        api::Problem(api::ProblemKind::kUnavailable, "too many open connections; retry later");
    return "HTTP/1.1 503 Service Unavailable\r\nContent-Type: " + r.content_type +
           "\r\nRetry-After: 1\r\nConnection: close\r\nContent-Length: " +
           std::to_string(r.body.size()) + "\r\n\r\n" + r.body;
  }();
  return answer;
}

// "address:port" of an endpoint, an IPv6 address in brackets (as in a URL's authority).
inline std::string Authority(const tcp::endpoint& endpoint) {
  const std::string address = endpoint.address().to_string();
  const std::string port = std::to_string(endpoint.port());
  return endpoint.address().is_v6() ? "[" + address + "]:" + port : address + ":" + port;
}

// What an HTTP session does with the requests it reads.
enum class SessionMode {
  kServe,     // answers them: the API and the dashboard, the stream, the live MJPEG
  kRedirect,  // a plain connection to the TLS port: 308 to https://, then closes
};

// Over a PlainStream (http://) or a TlsStream (https://: the TLS handshake first; at the end,
// close_notify within kDrainTimeout, and HSTS on every answer).
template <typename Stream>
class Session : public Connection, public std::enable_shared_from_this<Session<Stream>> {
 public:
  // `buffer`: what was read off the connection already (the bytes the TLS detection looked at).
  // `tls_context`: a TlsStream's context, kept as long as the stream (null for a PlainStream).
  Session(Stream&& stream, std::shared_ptr<Shared> shared, beast::flat_buffer&& buffer,
          SessionMode mode, std::shared_ptr<ssl::context> tls_context = nullptr)
      : tls_context_(std::move(tls_context)),
        stream_(std::move(stream)),
        shared_(std::move(shared)),
        executor_(stream_.get_executor()),
        buffer_(std::move(buffer)),
        mode_(mode) {
    ++shared_->active;
    beast::error_code ec;
    auto endpoint = Socket().remote_endpoint(ec);
    if (!ec) {
      client_ = RateLimitKey(endpoint.address().to_string());
      address_ = endpoint.address().to_string();
      remote_ = address_ + ":" + std::to_string(endpoint.port());
    }
    if (auto local = Socket().local_endpoint(ec); !ec) local_ = Authority(local);
  }

  ~Session() override {
    if (--shared_->active == 0 && shared_->on_idle) shared_->on_idle();
  }

  void Start() {
    net::dispatch(executor_, [self = this->shared_from_this()] {
      if constexpr (kIsTls<Stream>) {
        self->Handshake();
      } else {
        self->ReadHeader();
      }
    });
  }

  // Posted by the server on stop: a connection waiting for its next request (or its TLS
  // handshake) closes now; one in the middle of a request closes after its answer.
  void Shutdown() override {
    net::post(executor_, [self = this->shared_from_this()] {
      self->closing_ = true;
      if (self->idle_ && !self->upgraded_) {
        beast::error_code ignored;
        self->Socket().cancel(ignored);
      }
    });
  }

 private:
  tcp::socket& Socket() { return beast::get_lowest_layer(stream_).socket(); }

  // TLS: the handshake (given what the detection read already), within the read timeout.
  void Handshake() {
    beast::get_lowest_layer(stream_).expires_after(shared_->options.read_timeout);
    idle_ = true;
    stream_.async_handshake(
        ssl::stream_base::server, buffer_.data(),
        [self = this->shared_from_this()](beast::error_code ec, std::size_t used) {
          self->idle_ = false;
          self->buffer_.consume(used);
          if (ec) {
            if (ec != net::error::operation_aborted) {
              self->shared_->logger->Debug("tls_handshake_failed",
                                           {{"remote", self->remote_}, {"error", ec.message()}});
            }
            return CloseSocket(self->stream_);
          }
          self->handshaken_ = true;
          if (self->closing_) return self->Close(false);
          self->ReadHeader();
        });
  }

  void ReadHeader() {
    parser_.emplace();
    parser_->body_limit(shared_->options.max_body_bytes);
    parser_->header_limit(static_cast<std::uint32_t>(shared_->options.max_header_bytes));
    beast::get_lowest_layer(stream_).expires_after(shared_->options.read_timeout);
    idle_ = true;
    http::async_read_header(stream_, buffer_, *parser_,
                            [self = this->shared_from_this()](beast::error_code ec, std::size_t) {
                              self->OnHeader(ec);
                            });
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
                        [self = this->shared_from_this()](beast::error_code wec, std::size_t) {
                          if (wec) return self->Fail(wec, "write 100-continue");
                          self->ReadBody();
                        });
      return;
    }
    ReadBody();
  }

  void ReadBody() {
    http::async_read(stream_, buffer_, *parser_,
                     [self = this->shared_from_this()](beast::error_code ec, std::size_t) {
                       if (ec) return self->OnReadError(ec);
                       self->HandleRequest();
                     });
  }

  void OnReadError(beast::error_code ec) {
    // A client may end a TLS connection without close_notify (stream_truncated): browsers do.
    if (ec == http::error::end_of_stream || ec == net::error::operation_aborted ||
        ec == net::error::eof || ec == net::error::connection_reset ||
        ec == ssl::error::stream_truncated) {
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
    request.client = address_;
    for (const auto& field : req) {
      request.headers.emplace_back(std::string(field.name_string()), std::string(field.value()));
    }
    if (Clock::duration wait{}; !shared_->limiter.Allow(client_, Clock::now(), &wait)) {
      return Write(TooManyRequests(wait), req.keep_alive() && !closing_, logged_method,
                   request.target);
    }
    if (mode_ == SessionMode::kRedirect) return Redirect(request.target, logged_method);
    if (std::optional<api::Response> preflight = shared_->cors.Preflight(request)) {
      return Write(*preflight, req.keep_alive() && !closing_, logged_method, request.target);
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
    const auto added = AddedHeaders();
    for (const auto& [name, value] : response.headers) {
      const bool replaced = std::any_of(added.begin(), added.end(), [&name = name](const auto& a) {
        return api::EqualsIgnoreCase(a.first, name);
      });
      if (!replaced) header += name + ": " + value + "\r\n";
    }
    for (const auto& [name, value] : added) header += name + ": " + value + "\r\n";
    header += "Connection: close\r\n\r\n" + response.body;
    double ms = std::chrono::duration<double, std::milli>(Clock::now() - started_).count();
    shared_->logger->Info("http_request", {{"method", method},
                                           {"target", api::RedactTokens(target).substr(0, 256)},
                                           {"status", 200},
                                           {"streamed", true},
                                           {"ms", std::round(ms * 1000) / 1000},
                                           {"remote", remote_}});
    upgraded_ = true;
    auto session = std::make_shared<PartSession<Stream>>(std::move(stream_), shared_, remote_,
                                                         target, std::move(response.stream),
                                                         std::move(header), tls_context_);
    bool registered = shared_->Register(session);
    session->Start();
    if (!registered || closing_) session->Shutdown();
  }

  // Checks the token and the query, then hands the connection to a WebSocket session.
  void Upgrade(const api::Request& request) {
    api::Response rejection;
    std::optional<api::StreamFilter> filter = api::AcceptStreamRequest(
        request, shared_->options.tokens ? *shared_->options.tokens->Current() : api::Tokens{},
        &rejection);
    if (!filter) {
      return Write(rejection, parser_->get().keep_alive() && !closing_, request.method,
                   request.target);
    }
    upgraded_ = true;
    auto ws = std::make_shared<WsSession<Stream>>(std::move(stream_), shared_, std::move(*filter),
                                                  remote_, parser_->release(), tls_context_);
    bool open = shared_->Register(ws);
    ws->Start();
    if (!open || closing_) ws->Shutdown();
  }

  // A plain request on the TLS port (kRedirect): 308 to the same host and target over https://,
  // or 400 when its Host header or target could not be trusted to name one; then the connection
  // closes.
  void Redirect(const std::string& target, const std::string& method) {
    const auto& req = parser_->get();
    std::optional<std::string_view> host;
    if (auto it = req.find(http::field::host); it != req.end()) host = it->value();
    std::string error;
    std::optional<std::string> location = HttpsRedirectLocation(host, local_, target, &error);
    api::Response answer;
    if (location) {
      answer.status = 308;
      answer.content_type = "text/plain; charset=utf-8";
      answer.body = "This port speaks HTTPS: " + *location + "\n";
      answer.headers.emplace_back("Location", *location);
    } else {
      answer = api::Problem(api::ProblemKind::kBadRequest,
                            "this port speaks HTTPS, and the request names no place to send it "
                            "to: " +
                                error);
    }
    Write(answer, /*keep_alive=*/false, method, target);
  }

  // The headers the transport adds to an answer of this connection's current request, over
  // what the handler set: TransportHeaders, and the CORS policy's for the request's Origin.
  std::vector<std::pair<std::string, std::string>> AddedHeaders() const {
    std::vector<std::pair<std::string, std::string>> headers;
    for (const auto& [name, value] : TransportHeaders(kIsTls<Stream>)) {
      headers.emplace_back(std::string(name), std::string(value));
    }
    if (mode_ == SessionMode::kServe && shared_->cors.enabled()) {
      std::string_view origin;
      if (parser_ && parser_->is_header_done()) origin = parser_->get()[http::field::origin];
      for (auto& header : shared_->cors.ResponseHeaders(origin)) headers.push_back(header);
    }
    return headers;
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
    for (const auto& [name, value] : AddedHeaders()) {
      std::string_view had = (*res)[name];
      if (api::EqualsIgnoreCase(name, "Vary") && !had.empty()) {
        if (had.find("Origin") == std::string_view::npos) {
          res->set(name, std::string(had) + ", " + value);
        }
      } else {
        res->set(name, value);
      }
    }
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
    http::async_write(
        stream_, *res,
        [self = this->shared_from_this(), keep_alive](beast::error_code ec, std::size_t) {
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
  // (briefly), so that an early answer such as 413 is not lost to a TCP reset; without, closes
  // at once. Over TLS, after close_notify.
  void Close(bool linger) {
    if constexpr (kIsTls<Stream>) {
      if (!handshaken_) return CloseSocket(stream_);
      SendCloseNotify(stream_, [self = this->shared_from_this(), linger] {
        if (!linger) return CloseSocket(self->stream_);
        self->HalfCloseAndDrain();
      });
    } else {
      if (!linger) return CloseSocket(stream_);
      HalfCloseAndDrain();
    }
  }

  // What the client sends now is read off the socket and dropped (TLS records undecrypted).
  void HalfCloseAndDrain() {
    beast::error_code ignored;
    Socket().shutdown(tcp::socket::shutdown_send, ignored);
    beast::get_lowest_layer(stream_).expires_after(kDrainTimeout);
    Drain();
  }

  void Drain() {
    beast::get_lowest_layer(stream_).async_read_some(
        net::buffer(drain_),
        [self = this->shared_from_this()](beast::error_code ec, std::size_t n) {
          self->drained_ += n;
          if (ec || self->drained_ > kMaxDrainBytes) return CloseSocket(self->stream_);
          self->Drain();
        });
  }

  std::shared_ptr<ssl::context> tls_context_;  // before stream_: outlives it
  Stream stream_;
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
  std::string address_;       // the peer's address, as the audit log keeps it
  std::string local_;         // the address and port the client connected to
  const SessionMode mode_;
  Clock::time_point started_ = Clock::now();
  bool idle_ = false;        // waiting for the next request's header (or the TLS handshake)
  bool closing_ = false;     // the server is stopping
  bool upgraded_ = false;    // stream_ now belongs to a WsSession or a PartSession
  bool handshaken_ = false;  // TLS: the handshake succeeded (close_notify may be sent)
};

// A new connection to the TLS port: tells TLS from plain HTTP by its first bytes (within the
// read timeout), then hands it to a Session of the one kind or the other: TLS with the context
// current when it was accepted; plain to a kRedirect session, or closed unanswered
// (PlainHttpPolicy::kRefuse).
class TlsDetector : public Connection, public std::enable_shared_from_this<TlsDetector> {
 public:
  TlsDetector(tcp::socket&& socket, std::shared_ptr<Shared> shared,
              std::shared_ptr<ssl::context> context)
      : stream_(std::move(socket)),
        executor_(stream_.get_executor()),
        shared_(std::move(shared)),
        context_(std::move(context)) {
    ++shared_->active;
    beast::error_code ec;
    if (auto endpoint = stream_.socket().remote_endpoint(ec); !ec) remote_ = Authority(endpoint);
  }

  ~TlsDetector() override {
    if (--shared_->active == 0 && shared_->on_idle) shared_->on_idle();
  }

  void Start() {
    net::dispatch(executor_, [self = shared_from_this()] {
      self->stream_.expires_after(self->shared_->options.read_timeout);
      beast::async_detect_ssl(self->stream_, self->buffer_, [self](beast::error_code ec, bool tls) {
        self->OnDetected(ec, tls);
      });
    });
  }

  void Shutdown() override {
    net::post(executor_, [self = shared_from_this()] {
      self->closing_ = true;
      if (self->handed_) return;  // the session it went to is shut down on its own
      beast::error_code ignored;
      self->stream_.socket().cancel(ignored);
    });
  }

 private:
  void OnDetected(beast::error_code ec, bool tls) {
    if (ec || closing_) return CloseSocket(stream_);
    if (tls) {
      auto session =
          std::make_shared<Session<TlsStream>>(TlsStream(std::move(stream_), *context_), shared_,
                                               std::move(buffer_), SessionMode::kServe, context_);
      return Hand(session);
    }
    if (shared_->options.tls.plain_http == PlainHttpPolicy::kRefuse) {
      shared_->logger->Debug("http_plain_refused", {{"remote", remote_}});
      return CloseSocket(stream_);
    }
    Hand(std::make_shared<Session<PlainStream>>(std::move(stream_), shared_, std::move(buffer_),
                                                SessionMode::kRedirect));
  }

  template <typename S>
  void Hand(const std::shared_ptr<S>& session) {
    handed_ = true;
    const bool open = shared_->Register(session);
    session->Start();
    if (!open) session->Shutdown();
  }

  PlainStream stream_;
  net::any_io_executor executor_;  // stream_'s, kept: stream_ is moved out to the session
  std::shared_ptr<Shared> shared_;
  std::shared_ptr<ssl::context> context_;
  beast::flat_buffer buffer_;
  std::string remote_ = "?";
  bool closing_ = false;  // the server is stopping
  bool handed_ = false;   // stream_ now belongs to a Session
};

}  // namespace campos::server::http_internal
