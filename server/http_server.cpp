#include <utility>  // first: g++ 12 with C++20 needs it before Boost.Asio (std::exchange)

#include "server/http_server.hpp"

#include <array>
#include <atomic>
#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <cmath>
#include <list>
#include <mutex>
#include <optional>
#include <thread>
#include <vector>

#include "api/problem.hpp"

namespace campos::server {
namespace {

namespace beast = boost::beast;
namespace http = beast::http;
namespace net = boost::asio;
using tcp = net::ip::tcp;
using Clock = std::chrono::steady_clock;

constexpr std::size_t kMaxDrainBytes = 4 << 20;
constexpr std::chrono::seconds kDrainTimeout{2};

// What every session shares with the server. Lives as long as the longest session.
struct Shared {
  HttpServerOptions options;
  RequestHandler handler;
  const Logger* logger;
  std::atomic<int> active{0};
  std::function<void()> on_idle;  // called (from any thread) when `active` drops to zero
};

class Session : public std::enable_shared_from_this<Session> {
 public:
  Session(tcp::socket&& socket, std::shared_ptr<Shared> shared)
      : stream_(std::move(socket)), shared_(std::move(shared)) {
    ++shared_->active;
    beast::error_code ec;
    auto endpoint = stream_.socket().remote_endpoint(ec);
    if (!ec) remote_ = endpoint.address().to_string() + ":" + std::to_string(endpoint.port());
  }

  ~Session() {
    if (--shared_->active == 0 && shared_->on_idle) shared_->on_idle();
  }

  void Start() {
    net::dispatch(stream_.get_executor(), [self = shared_from_this()] { self->ReadHeader(); });
  }

  // Posted by the server on stop: a connection waiting for its next request closes now; one in
  // the middle of a request closes after its answer.
  void Shutdown() {
    net::post(stream_.get_executor(), [self = shared_from_this()] {
      self->closing_ = true;
      if (self->idle_) self->stream_.socket().cancel();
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
    request.target = std::string(req.target());
    for (const auto& field : req) {
      request.headers.emplace_back(std::string(field.name_string()), std::string(field.value()));
    }
    request.body = std::move(req.body());
    api::Response response;
    try {
      response = shared_->handler(request);
    } catch (const std::exception& e) {
      shared_->logger->Error("handler_exception", {{"target", request.target}, {"what", e.what()}});
      response = api::Problem(api::ProblemKind::kInternal, "internal error; see the server log");
    }
    Write(response, req.keep_alive() && !closing_, request.method, request.target);
  }

  void Write(const api::Response& response, bool keep_alive, const std::string& method,
             const std::string& target) {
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
    double ms = std::chrono::duration<double, std::milli>(Clock::now() - started_).count();
    shared_->logger->Info("http_request", {{"method", method},
                                           {"target", target.substr(0, 256)},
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
  beast::flat_buffer buffer_;
  std::optional<http::request_parser<http::string_body>> parser_;
  std::optional<http::response<http::empty_body>> continue_;
  std::shared_ptr<http::response<http::string_body>> response_;
  std::array<char, 8192> drain_{};
  std::size_t drained_ = 0;
  std::string remote_ = "?";
  Clock::time_point started_ = Clock::now();
  bool idle_ = false;     // waiting for the next request's header
  bool closing_ = false;  // the server is stopping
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
      auto session = std::make_shared<Session>(std::move(socket), shared);
      {
        std::lock_guard lock(sessions_mutex);
        sessions.remove_if([](const std::weak_ptr<Session>& s) { return s.expired(); });
        sessions.push_back(session);
      }
      session->Start();
      Accept();
    });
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
    std::list<std::weak_ptr<Session>> open;
    {
      std::lock_guard lock(sessions_mutex);
      open.swap(sessions);
    }
    for (auto& weak : open) {
      if (auto s = weak.lock()) s->Shutdown();
    }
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
  std::mutex sessions_mutex;
  std::list<std::weak_ptr<Session>> sessions;  // GUARDED_BY(sessions_mutex)
  bool stopping = false;                       // on `strand` only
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
  return true;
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
  impl->shared = std::make_shared<Shared>();
  impl->shared->options = options;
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
}

void HttpServer::Stop() {
  Impl* impl = impl_.get();
  net::post(impl->strand, [impl] { impl->DoStop(); });
}

}  // namespace campos::server
