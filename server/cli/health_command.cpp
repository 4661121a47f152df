#include "server/cli/health_command.hpp"

#include <utility>  // before Boost (platform notes: g++ 12 and Asio)

#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/ssl.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/ssl.hpp>
#include <charconv>
#include <chrono>
#include <cstdio>

#include "server/cli/config.hpp"
#include "server/cli/flags.hpp"

namespace campos::server::cli {
namespace {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
using engine::InvalidArgument;
using engine::Result;

constexpr char kUsage[] =
    "Usage: campos health [--url URL] [--timeout SECONDS]\n\n"
    "Asks a running 'campos serve' whether it is ready: GET /readyz, which answers 200 once its\n"
    "database is open and migrated. Exits 0 when it is ready, 1 when it is not or does not\n"
    "answer in time, 2 for a usage error. The container image's HEALTHCHECK runs it.\n\n"
    "Options:\n"
    "  --url URL          http[s]://HOST:PORT/PATH to ask (default: the address 'campos serve'\n"
    "                     would listen on, from CAMPOS_LISTEN or CAMPOS_CONFIG, on loopback\n"
    "                     when it listens on every address, over HTTPS when it has\n"
    "                     CAMPOS_TLS_CERT; path /readyz; the certificate is not verified)\n"
    "  --timeout SECONDS  give up after this long (0.1-60; default 3)\n"
    "  -h, --help         show this help\n";

bool ParsePort(std::string_view text) {
  int port = 0;
  auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), port);
  return ec == std::errc() && end == text.data() + text.size() && port >= 1 && port <= 65535;
}

// GET target.path on an open stream (plain or TLS) and its answer; throws system_error.
template <typename Stream>
http::response<http::string_body> Ask(Stream& stream, const HealthTarget& target,
                                      std::chrono::steady_clock::time_point deadline) {
  http::request<http::empty_body> request(http::verb::get, target.path, 11);
  request.set(http::field::host, target.host);
  request.set(http::field::user_agent, "campos-health");
  request.set(http::field::connection, "close");
  beast::get_lowest_layer(stream).expires_at(deadline);
  http::write(stream, request);
  beast::flat_buffer buffer;
  http::response_parser<http::string_body> parser;
  parser.body_limit(64 * 1024);
  beast::get_lowest_layer(stream).expires_at(deadline);
  http::read(stream, buffer, parser);
  return parser.release();
}

}  // namespace

Result<HealthTarget> ParseHealthUrl(const std::string& url) {
  HealthTarget target;
  std::string_view rest;
  for (std::string_view scheme : {"http://", "https://"}) {
    if (url.compare(0, scheme.size(), scheme) == 0) {
      target.tls = scheme == "https://";
      rest = std::string_view(url).substr(scheme.size());
    }
  }
  if (rest.data() == nullptr) {
    return InvalidArgument("the health URL must start with http:// or https://, not '" + url + "'");
  }
  std::size_t slash = rest.find('/');
  std::string_view authority = rest.substr(0, slash);
  if (slash != std::string_view::npos) target.path = std::string(rest.substr(slash));
  std::string_view host = authority;
  std::string_view port = target.tls ? "443" : "80";
  if (!authority.empty() && authority.front() == '[') {
    std::size_t close = authority.find(']');
    if (close == std::string_view::npos) return InvalidArgument("unclosed '[' in '" + url + "'");
    host = authority.substr(1, close - 1);
    std::string_view after = authority.substr(close + 1);
    if (!after.empty()) {
      if (after.front() != ':')
        return InvalidArgument("expected ':PORT' after ']' in '" + url + "'");
      port = after.substr(1);
    }
  } else if (std::size_t colon = authority.rfind(':'); colon != std::string_view::npos) {
    host = authority.substr(0, colon);
    port = authority.substr(colon + 1);
  }
  if (host.empty()) return InvalidArgument("the health URL '" + url + "' names no host");
  if (!ParsePort(port)) return InvalidArgument("bad port in the health URL '" + url + "'");
  target.host = std::string(host);
  target.port = std::string(port);
  return target;
}

Result<HealthTarget> LocalHealthTarget(const std::string& listen_host, int listen_port, bool tls) {
  if (listen_port < 1 || listen_port > 65535) {
    return InvalidArgument("campos serve listens on a port chosen at start-up; pass --url");
  }
  HealthTarget target;
  if (listen_host.empty() || listen_host == "0.0.0.0") {
    target.host = "127.0.0.1";
  } else if (listen_host == "::") {
    target.host = "::1";
  } else {
    target.host = listen_host;
  }
  target.port = std::to_string(listen_port);
  target.tls = tls;
  return target;
}

int RunHealth(const std::vector<std::string>& args) {
  std::string url;
  double timeout_s = 3;
  Flags flags("health", kUsage);
  flags.Text("--url", "needs a value", &url);
  flags.Number("--timeout", "must be 0.1 to 60 seconds", &timeout_s,
               [](double t) { return t >= 0.1 && t <= 60; });
  if (auto exit = flags.ParseOrExit(args)) return *exit;

  Result<HealthTarget> target = [&]() -> Result<HealthTarget> {
    if (!url.empty()) return ParseHealthUrl(url);
    // The same resolution as `campos serve` with no flags: the environment, then the file.
    auto config = ResolveServeConfig(ConfigInputs{{}, ProcessEnvironment(), ReadTextFile});
    if (!config.ok()) return config.status();
    return LocalHealthTarget(config->config.listen_host, config->config.listen_port,
                             !config->config.tls_cert.empty());
  }();
  if (!target.ok()) {
    std::fprintf(stderr, "campos health: %s\n", target.status().message().c_str());
    return 2;
  }

  const std::string where =
      std::string(target->tls ? "https://" : "http://") +
      (target->host.find(':') != std::string::npos ? "[" + target->host + "]" : target->host) +
      ":" + target->port + target->path;
  try {
    asio::io_context io;
    const auto deadline = std::chrono::steady_clock::now() +
                          std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                              std::chrono::duration<double>(timeout_s));
    asio::ip::tcp::resolver resolver(io);
    auto endpoints = resolver.resolve(target->host, target->port);
    http::response<http::string_body> response;
    if (target->tls) {
      asio::ssl::context context(asio::ssl::context::tls_client);
      context.set_verify_mode(asio::ssl::verify_none);
      beast::ssl_stream<beast::tcp_stream> stream(io, context);
      beast::get_lowest_layer(stream).expires_at(deadline);
      beast::get_lowest_layer(stream).connect(endpoints);
      stream.handshake(asio::ssl::stream_base::client);
      response = Ask(stream, *target, deadline);
    } else {
      beast::tcp_stream stream(io);
      stream.expires_at(deadline);
      stream.connect(endpoints);
      response = Ask(stream, *target, deadline);
      beast::error_code ignored;
      stream.socket().shutdown(asio::ip::tcp::socket::shutdown_both, ignored);
    }
    std::string body = response.body();
    while (!body.empty() && (body.back() == '\n' || body.back() == '\r')) body.pop_back();
    if (response.result_int() == 200) {
      std::printf("%s: %s\n", where.c_str(), body.c_str());
      return 0;
    }
    std::fprintf(stderr, "campos health: %s answered %u: %s\n", where.c_str(),
                 response.result_int(), body.c_str());
    return 1;
  } catch (const boost::system::system_error& e) {
    std::fprintf(stderr, "campos health: %s: %s\n", where.c_str(),
                 e.code() == beast::error::timeout ? "no answer in time" : e.what());
    return 1;
  }
}

}  // namespace campos::server::cli
