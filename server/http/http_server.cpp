#include <utility>  // first: g++ 12 with C++20 needs it before Boost.Asio (std::exchange)

#include "server/http/http_server.hpp"

#include "server/http/http_session.hpp"
#include "server/http/tls_context.hpp"

namespace campos::server {

using namespace http_internal;  // NOLINT: the sessions are this file's own parts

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
      if (std::shared_ptr<ssl::context> context = TlsContext()) {
        Open(std::make_shared<TlsDetector>(std::move(socket), shared, std::move(context)));
      } else {
        Open(std::make_shared<Session<PlainStream>>(PlainStream(std::move(socket)), shared,
                                                    beast::flat_buffer(), SessionMode::kServe));
      }
      Accept();
    });
  }

  template <typename S>
  void Open(const std::shared_ptr<S>& session) {
    bool open = shared->Register(session);
    session->Start();
    if (!open) session->Shutdown();
  }

  // A connection beyond the limit: a 503 into its empty send buffer (so it never blocks), then
  // closed; over TLS closed unanswered (an answer would need a handshake, the very cost the
  // limit saves). Logged at most once a second while it lasts.
  void RefuseConnection(tcp::socket socket) {
    beast::error_code ignored;
    socket.non_blocking(true, ignored);
    if (!shared->options.tls.enabled()) {
      socket.write_some(net::buffer(TooManyConnections()), ignored);
    }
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

  // The TLS context new connections get; null without TLS. Thread-safe.
  std::shared_ptr<ssl::context> TlsContext() {
    MutexLock lock(&tls_mutex);
    return tls_context;
  }

  // Loads the TLS files into a new context for the connections accepted from now on, and logs
  // the certificate (`event`: "tls_ready", "tls_reloaded"). The old one stays when they fail.
  engine::Status LoadTls(const char* event) {
    const TlsOptions& tls = shared->options.tls;
    TlsCertificateInfo info;
    auto context = MakeTlsContext(tls, &info);
    if (!context.ok()) return context.status();
    {
      MutexLock lock(&tls_mutex);
      tls_context = std::move(context).value();
    }
    shared->logger->Info(event, {{"cert", tls.cert_file},
                                 {"subject", info.subject},
                                 {"serial", info.serial},
                                 {"not_after", info.not_after}});
    if (info.expired) {
      shared->logger->Warn("tls_certificate_expired",
                           {{"cert", tls.cert_file},
                            {"not_after", info.not_after},
                            {"detail",
                             "browsers refuse an expired certificate: renew it, then "
                             "send SIGHUP"}});
    }
    return engine::Status::Ok();
  }

  // SIGHUP or HttpServer::Reload().
  engine::Status DoReload() {
    engine::Status status = engine::Status::Ok();
    if (shared->options.tls.enabled()) {
      status = LoadTls("tls_reloaded");
      if (!status.ok()) {
        shared->logger->Error("tls_reload_failed",
                              {{"error", status.message()},
                               {"detail", "the certificate loaded before stays in use"}});
      }
    }
    if (shared->options.on_reload) {
      try {
        shared->options.on_reload();
      } catch (const std::exception& e) {
        shared->logger->Error("reload_exception", {{"what", e.what()}});
      }
    }
    return status;
  }

  // SIGINT and SIGTERM stop; SIGHUP reloads, then waits for the next signal. On `strand`.
  void WaitForSignal() {
    signals.async_wait([this](beast::error_code ec, int signal) {
      if (ec) return;
      if (signal == SIGHUP) {
        shared->logger->Info("signal", {{"signal", "SIGHUP"}});
        (void)DoReload();
        if (!stopping) WaitForSignal();
        return;
      }
      shared->logger->Info("signal", {{"signal", signal == SIGINT ? "SIGINT" : "SIGTERM"}});
      DoStop();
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
  Mutex tls_mutex;
  std::shared_ptr<ssl::context> tls_context GUARDED_BY(tls_mutex);  // null without TLS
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
  if (tls.cert_file.empty() != tls.key_file.empty()) {
    *error = tls.cert_file.empty() ? "a TLS key needs its certificate file too"
                                   : "a TLS certificate needs its key file too";
    return false;
  }
  for (const std::string& origin : cors_origins) {
    std::string why;
    std::optional<std::string> normal = NormaliseOrigin(origin, &why);
    if (!normal) {
      *error = "CORS origin " + why;
      return false;
    }
    if (*normal != origin) {
      *error = "CORS origin '" + origin + "' is not written as browsers send it: '" + *normal + "'";
      return false;
    }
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
  if (options.tls.enabled()) {
    if (engine::Status s = impl->LoadTls("tls_ready"); !s.ok()) return s;
  }
  // The signals are the server's from here on: one that comes before Run() waits for it (a
  // SIGHUP during the start-up must not end the process, as it would by default).
  if (options.handle_signals) {
    for (int signal : {SIGINT, SIGTERM, SIGHUP}) {
      if (impl->signals.add(signal, ec); ec) {
        return engine::Internal("cannot handle signal " + std::to_string(signal) + ": " +
                                ec.message());
      }
    }
  }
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
    net::post(impl.strand, [&impl] {
      if (!impl.stopping) impl.WaitForSignal();  // a Stop() before Run() cancelled them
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

engine::Status HttpServer::Reload() { return impl_->DoReload(); }

void HttpServer::Stop() {
  Impl* impl = impl_.get();
  net::post(impl->strand, [impl] { impl->DoStop(); });
}

}  // namespace campos::server
