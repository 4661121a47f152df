#include <utility>  // first: g++ 12 with C++20 needs it before Boost.Asio (std::exchange)

#include "tests/support/tls_client.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <openssl/bn.h>
#include <openssl/err.h>
#include <openssl/ssl.h>
#include <openssl/x509v3.h>
#include <sys/socket.h>
#include <unistd.h>

#include <boost/asio.hpp>
#include <boost/asio/ssl.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/ssl.hpp>
#include <boost/beast/websocket.hpp>
#include <boost/beast/websocket/ssl.hpp>
#include <cctype>
#include <csignal>

namespace campos::testing {
namespace {

std::string OpenSslErrors() {
  std::string out;
  while (unsigned long code = ERR_get_error()) {
    char text[256];
    ERR_error_string_n(code, text, sizeof text);
    if (!out.empty()) out += "; ";
    out += text;
  }
  return out;
}

bool IsIpAddress(const std::string& name) {
  in6_addr v6{};
  in_addr v4{};
  return inet_pton(AF_INET, name.c_str(), &v4) == 1 || inet_pton(AF_INET6, name.c_str(), &v6) == 1;
}

// The client context: TLS 1.2 or later; the server's certificate checked against `ca_file`
// for `server_name` (a DNS name or an IP address), when a CA is given.
SSL_CTX* NewClientContext(const TlsClientOptions& options, std::string* error) {
  SSL_CTX* ctx = SSL_CTX_new(TLS_client_method());
  if (ctx == nullptr) {
    *error = "SSL_CTX_new: " + OpenSslErrors();
    return nullptr;
  }
  SSL_CTX_set_min_proto_version(ctx, TLS1_2_VERSION);
  if (options.tls12_only) SSL_CTX_set_max_proto_version(ctx, TLS1_2_VERSION);
  if (!options.tls12_ciphers.empty() &&
      SSL_CTX_set_cipher_list(ctx, options.tls12_ciphers.c_str()) != 1) {
    *error = "cipher list '" + options.tls12_ciphers + "': " + OpenSslErrors();
    SSL_CTX_free(ctx);
    return nullptr;
  }
  if (!options.ca_file.empty()) {
    if (SSL_CTX_load_verify_locations(ctx, options.ca_file.c_str(), nullptr) != 1) {
      *error = "cannot load the CA " + options.ca_file + ": " + OpenSslErrors();
      SSL_CTX_free(ctx);
      return nullptr;
    }
    SSL_CTX_set_verify(ctx, SSL_VERIFY_PEER, nullptr);
  }
  return ctx;
}

// Sets SNI and the name the certificate must hold on a new connection.
bool NameTheServer(SSL* ssl, const TlsClientOptions& options) {
  const bool ip = IsIpAddress(options.server_name);
  // SSL_set_tlsext_host_name, without the macro's C cast.
  if (!ip && SSL_ctrl(ssl, SSL_CTRL_SET_TLSEXT_HOSTNAME, TLSEXT_NAMETYPE_host_name,
                      const_cast<char*>(options.server_name.c_str())) != 1) {
    return false;
  }
  if (options.ca_file.empty()) return true;
  X509_VERIFY_PARAM* param = SSL_get0_param(ssl);
  return ip ? X509_VERIFY_PARAM_set1_ip_asc(param, options.server_name.c_str()) == 1
            : X509_VERIFY_PARAM_set1_host(param, options.server_name.c_str(), 0) == 1;
}

std::string Serial(X509* cert) {
  if (cert == nullptr) return "";
  BIGNUM* bn = ASN1_INTEGER_to_BN(X509_get_serialNumber(cert), nullptr);
  char* hex = BN_bn2hex(bn);
  std::string out = hex;
  OPENSSL_free(hex);
  BN_free(bn);
  return out;
}
}  // namespace

struct TlsConnection::Impl {
  ~Impl() {
    if (ssl != nullptr) SSL_free(ssl);
    if (ctx != nullptr) SSL_CTX_free(ctx);
    if (fd >= 0) close(fd);
  }

  // Reads more into buffer; false at the end of the connection, on an error or a timeout.
  bool Fill() {
    char chunk[16384];
    int n = SSL_read(ssl, chunk, sizeof chunk);
    if (n > 0) {
      buffer.append(chunk, static_cast<std::size_t>(n));
      return true;
    }
    if (SSL_get_error(ssl, n) == SSL_ERROR_ZERO_RETURN) got_close_notify = true;
    ERR_clear_error();
    return false;
  }

  int fd = -1;
  SSL_CTX* ctx = nullptr;
  SSL* ssl = nullptr;
  bool connected = false;
  bool got_close_notify = false;
  std::string error;
  std::string serial;
  std::string protocol;
  std::string cipher;
  std::string buffer;
};

TlsConnection::TlsConnection(int port, TlsClientOptions options) : impl_(std::make_unique<Impl>()) {
  Impl& d = *impl_;
  // OpenSSL writes with write(2): a server that closed while we still send would raise SIGPIPE
  // and end the test program. Ignored in the whole (test) process; the write fails instead.
  std::signal(SIGPIPE, SIG_IGN);
  d.fd = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (d.fd < 0) {
    d.error = "socket failed";
    return;
  }
  timeval tv{};
  tv.tv_sec = static_cast<time_t>(options.timeout.count() / 1000);
  tv.tv_usec = static_cast<suseconds_t>((options.timeout.count() % 1000) * 1000);
  setsockopt(d.fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  setsockopt(d.fd, SOL_SOCKET, SO_SNDTIMEO, &tv, sizeof tv);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<std::uint16_t>(port));
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (connect(d.fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
    d.error = "connect failed";
    return;
  }
  d.ctx = NewClientContext(options, &d.error);
  if (d.ctx == nullptr) return;
  d.ssl = SSL_new(d.ctx);
  if (d.ssl == nullptr || SSL_set_fd(d.ssl, d.fd) != 1 || !NameTheServer(d.ssl, options)) {
    d.error = "SSL setup: " + OpenSslErrors();
    return;
  }
  if (SSL_connect(d.ssl) != 1) {
    d.error = "handshake: " + OpenSslErrors();
    const long verify = SSL_get_verify_result(d.ssl);
    if (verify != X509_V_OK)
      d.error += " (" + std::string(X509_verify_cert_error_string(verify)) + ")";
    return;
  }
  d.connected = true;
  X509* peer = SSL_get1_peer_certificate(d.ssl);
  d.serial = Serial(peer);
  X509_free(peer);
  d.protocol = SSL_get_version(d.ssl);
  d.cipher = SSL_get_cipher_name(d.ssl);
}

TlsConnection::~TlsConnection() = default;

bool TlsConnection::connected() const { return impl_->connected; }
const std::string& TlsConnection::error() const { return impl_->error; }
const std::string& TlsConnection::peer_serial() const { return impl_->serial; }
const std::string& TlsConnection::protocol() const { return impl_->protocol; }
const std::string& TlsConnection::cipher() const { return impl_->cipher; }
bool TlsConnection::close_notify() const { return impl_->got_close_notify; }

bool TlsConnection::SendRaw(const std::string& bytes) {
  if (!impl_->connected) return false;
  std::size_t sent = 0;
  while (sent < bytes.size()) {
    int n = SSL_write(impl_->ssl, bytes.data() + sent, static_cast<int>(bytes.size() - sent));
    if (n <= 0) {
      ERR_clear_error();
      return false;
    }
    sent += static_cast<std::size_t>(n);
  }
  return true;
}

std::optional<HttpReply> TlsConnection::ReadReply() {
  Impl& d = *impl_;
  if (!d.connected) return std::nullopt;
  std::size_t end;
  while ((end = d.buffer.find("\r\n\r\n")) == std::string::npos) {
    if (!d.Fill()) return std::nullopt;
  }
  HttpReply reply;
  if (!ParseResponseHead(d.buffer.substr(0, end), &reply)) return std::nullopt;
  d.buffer.erase(0, end + 4);
  auto length = reply.headers.find("content-length");
  if (length != reply.headers.end()) {
    std::size_t want = std::stoul(length->second);
    while (d.buffer.size() < want) {
      if (!d.Fill()) return std::nullopt;
    }
    reply.body = d.buffer.substr(0, want);
    d.buffer.erase(0, want);
  } else if (reply.status != 204 && reply.status != 304) {
    while (d.Fill()) {
    }
    reply.body = std::move(d.buffer);
    d.buffer.clear();
  }
  return reply;
}

std::optional<HttpReply> TlsConnection::Request(
    const std::string& method, const std::string& target, const std::string& body,
    const std::vector<std::pair<std::string, std::string>>& headers) {
  if (!SendRaw(FormatRequest(method, target, "localhost", body, headers))) return std::nullopt;
  return ReadReply();
}

bool TlsConnection::WaitClosed() {
  Impl& d = *impl_;
  if (!d.connected) return false;
  while (true) {
    char chunk[4096];
    int n = SSL_read(d.ssl, chunk, sizeof chunk);
    if (n > 0) continue;
    const int error = SSL_get_error(d.ssl, n);
    const int saved_errno = errno;
    ERR_clear_error();
    if (error == SSL_ERROR_ZERO_RETURN) {
      d.got_close_notify = true;
      return true;
    }
    // A timeout shows as EAGAIN; anything else is the connection's end (EOF, reset).
    return !(error == SSL_ERROR_SYSCALL && (saved_errno == EAGAIN || saved_errno == EWOULDBLOCK));
  }
}

bool TlsConnection::Renegotiate() {
  Impl& d = *impl_;
  if (!d.connected) return false;
  const bool agreed = SSL_renegotiate(d.ssl) == 1 && SSL_do_handshake(d.ssl) == 1;
  ERR_clear_error();
  return agreed;
}

HttpReply Https(int port, const std::string& method, const std::string& target,
                const TlsClientOptions& options, const std::string& body,
                const std::vector<std::pair<std::string, std::string>>& headers) {
  TlsConnection connection(port, options);
  if (!connection.connected()) {
    HttpReply failed;
    failed.body = connection.error();
    return failed;
  }
  return connection.Request(method, target, body, headers).value_or(HttpReply{});
}

namespace beast = boost::beast;
namespace websocket = beast::websocket;
namespace net = boost::asio;
namespace ssl = net::ssl;
using tcp = net::ip::tcp;
using Clock = std::chrono::steady_clock;

struct WssClient::Impl {
  Impl() : context(ssl::context::tls_client), ws(ioc, context) {}

  // Runs the io_context until `done` or the deadline. False on timeout.
  bool RunUntil(const bool& done, Clock::time_point deadline) {
    while (!done) {
      auto now = Clock::now();
      if (now >= deadline) return false;
      if (ioc.stopped()) ioc.restart();
      ioc.run_one_for(deadline - now);
    }
    return true;
  }

  net::io_context ioc;
  ssl::context context;
  websocket::stream<beast::ssl_stream<beast::tcp_stream>> ws;
  beast::flat_buffer buffer;
  bool connected = false;
  int status = 0;
  std::string error;
  std::string hsts;
  bool reading = false;
  bool read_done = false;
  beast::error_code read_ec;
  bool closed = false;
  int close_code = 0;
};

WssClient::WssClient(int port, const std::string& target, TlsClientOptions options)
    : impl_(std::make_unique<Impl>()) {
  Impl& d = *impl_;
  SSL_CTX_set_min_proto_version(d.context.native_handle(), TLS1_2_VERSION);
  beast::error_code ec;
  if (!options.ca_file.empty()) {
    d.context.load_verify_file(options.ca_file, ec);
    if (ec) {
      d.error = "cannot load the CA: " + ec.message();
      return;
    }
    d.context.set_verify_mode(ssl::verify_peer);
  }
  SSL* ssl = d.ws.next_layer().native_handle();
  if (!NameTheServer(ssl, options)) {
    d.error = "SSL setup: " + OpenSslErrors();
    return;
  }
  auto& tcp_stream = beast::get_lowest_layer(d.ws);
  tcp_stream.socket().open(tcp::v4(), ec);
  if (!ec) {
    tcp_stream.socket().connect(
        tcp::endpoint(net::ip::address_v4::loopback(), static_cast<unsigned short>(port)), ec);
  }
  if (ec) {
    d.error = "connect: " + ec.message();
    return;
  }
  const auto deadline = Clock::now() + options.timeout;
  bool done = false;
  d.ws.next_layer().async_handshake(ssl::stream_base::client, [&](beast::error_code hec) {
    ec = hec;
    done = true;
  });
  if (!d.RunUntil(done, deadline) || ec) {
    d.error = "TLS handshake: " + (ec ? ec.message() : std::string("timed out"));
    return;
  }
  websocket::response_type response;
  done = false;
  d.ws.async_handshake(response, options.server_name + ":" + std::to_string(port), target,
                       [&](beast::error_code hec) {
                         ec = hec;
                         done = true;
                       });
  if (!d.RunUntil(done, deadline)) {
    d.error = "handshake: timed out";
    return;
  }
  d.status = static_cast<int>(response.result_int());
  d.hsts = std::string(response[beast::http::field::strict_transport_security]);
  if (ec) {
    d.error = "handshake: " + ec.message();
    return;
  }
  d.connected = true;
}

WssClient::~WssClient() {
  Impl& d = *impl_;
  beast::error_code ignored;
  beast::get_lowest_layer(d.ws).socket().close(ignored);
  if (d.reading) d.RunUntil(d.read_done, Clock::now() + std::chrono::seconds(5));
}

bool WssClient::connected() const { return impl_->connected; }
int WssClient::status() const { return impl_->status; }
const std::string& WssClient::error() const { return impl_->error; }
const std::string& WssClient::hsts() const { return impl_->hsts; }
bool WssClient::closed() const { return impl_->closed; }
int WssClient::close_code() const { return impl_->close_code; }

std::optional<std::string> WssClient::Read(std::chrono::milliseconds timeout) {
  Impl& d = *impl_;
  if (!d.connected || d.closed) return std::nullopt;
  if (!d.reading) {
    d.reading = true;
    d.read_done = false;
    d.ws.async_read(d.buffer, [&d](beast::error_code ec, std::size_t) {
      d.read_ec = ec;
      d.read_done = true;
    });
  }
  if (!d.RunUntil(d.read_done, Clock::now() + timeout)) return std::nullopt;
  d.reading = false;
  if (d.read_ec) {
    d.closed = true;
    if (d.ws.reason().code != websocket::close_code::none) d.close_code = d.ws.reason().code;
    if (d.read_ec != websocket::error::closed && d.error.empty()) d.error = d.read_ec.message();
    return std::nullopt;
  }
  std::string text = beast::buffers_to_string(d.buffer.data());
  d.buffer.consume(d.buffer.size());
  return text;
}

bool WssClient::WaitClosed(std::chrono::milliseconds timeout) {
  auto deadline = Clock::now() + timeout;
  while (!impl_->closed) {
    auto now = Clock::now();
    if (now >= deadline || !impl_->connected) return impl_->closed;
    (void)Read(std::chrono::duration_cast<std::chrono::milliseconds>(deadline - now));
  }
  return true;
}

}  // namespace campos::testing
