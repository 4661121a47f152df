// The transport over TLS, and the headers it adds: the real HttpServer on a loopback port with a
// certificate from a test CA (tests/support/test_ca.hpp), and real clients (OpenSSL, Beast's
// WebSocket over TLS, plain sockets). HTTPS with keep-alive, the protocol and cipher policy,
// renegotiation refused, plain HTTP redirected or refused, the certificate reloaded for new
// connections only, a failed reload that keeps the old one, the files' errors at start, WSS, the
// stop over TLS (idle connections, a WebSocket, a streamed response), an early 413, the
// transport headers and CORS.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <future>
#include <nlohmann/json.hpp>
#include <sstream>

#include "api/problem.hpp"
#include "api/stream_messages.hpp"
#include "server/http/http_server.hpp"
#include "server/http/stream_hub.hpp"
#include "server/log.hpp"
#include "tests/server/http/loopback_server.hpp"
#include "tests/support/http_client.hpp"
#include "tests/support/temp_dir.hpp"
#include "tests/support/test_ca.hpp"
#include "tests/support/tls_client.hpp"
#include "tests/support/wait_for.hpp"

namespace campos::server {
namespace tls_server_test {
namespace {

using ::campos::testing::HttpConnection;
using ::campos::testing::HttpReply;
using ::campos::testing::IssueOptions;
using ::campos::testing::KeyKind;
using ::campos::testing::SerialHex;
using ::campos::testing::TempDir;
using ::campos::testing::TestCa;
using ::campos::testing::TlsClientOptions;
using ::campos::testing::TlsConnection;
using ::campos::testing::WaitFor;
using ::campos::testing::WssClient;
using ::testing::HasSubstr;
using ::testing::Not;

IssueOptions Numbered(long serial, KeyKind key = KeyKind::kEcdsa, std::string passphrase = "") {
  IssueOptions options;
  options.serial = serial;
  options.key = key;
  options.passphrase = std::move(passphrase);
  return options;
}

TlsClientOptions Trust(const std::string& ca_file, const std::string& name = "localhost") {
  TlsClientOptions options;
  options.ca_file = ca_file;
  options.server_name = name;
  return options;
}

// Parts for as long as the client stays: a streamed response like the live MJPEG's.
class TickingParts final : public api::PartStream {
 public:
  double parts_per_second() const override { return 20; }
  Poll Next(Part* part) override {
    part->head = "--tick\r\nContent-Type: text/plain\r\n\r\n";
    part->body = std::make_shared<const std::string>("tick");
    part->tail = "\r\n";
    return Poll::kPart;
  }
};

class TlsServerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ca_ = std::make_unique<TestCa>(dir_.path().string());
    ASSERT_TRUE(ca_->ok()) << ca_->error();
    cert_ = dir_.File("server.pem");
    key_ = dir_.File("server.key");
    ASSERT_TRUE(ca_->Issue(cert_, key_, Numbered(16))) << ca_->error();
    log_path_ = dir_.File("server.log");
    log_file_ = std::fopen(log_path_.c_str(), "w");
    ASSERT_NE(log_file_, nullptr);
    logger_ = std::make_unique<Logger>(LogLevel::kDebug, log_file_);
  }

  void TearDown() override {
    if (server_.running()) {
      EXPECT_TRUE(server_.Stop());
    }
    server_.Reset();
    if (log_file_ != nullptr) std::fclose(log_file_);
  }

  // With `tls`, the test's certificate and key.
  void Start(HttpServerOptions options = {}, bool tls = true) {
    if (tls) {
      options.tls.cert_file = cert_;
      options.tls.key_file = key_;
    }
    options.on_reload = [this] { ++reloads_; };
    engine::Status started = server_.Start(
        options,
        [this](const api::Request& request) {
          ++handled_;
          api::Response r;
          if (request.target == "/hello" && request.method != "GET") {
            r = api::Problem(api::ProblemKind::kMethodNotAllowed, request.method);
          } else if (request.target == "/hello") {
            r.content_type = "application/json";
            r.body = R"({"hello":"tls"})";
            r.headers.emplace_back("X-Content-Type-Options", "nosniff");
          } else if (request.target == "/parts") {
            r.content_type = "multipart/x-mixed-replace; boundary=tick";
            r.stream = std::make_shared<TickingParts>();
          } else {
            r = api::Problem(api::ProblemKind::kNotFound, request.method + " " + request.target);
          }
          return r;
        },
        logger_.get());
    ASSERT_TRUE(started.ok()) << started.message();
  }

  int port() const { return server_->port(); }
  TlsClientOptions Trusting() const { return Trust(ca_->cert_file()); }

  std::string Log() const {
    std::ifstream in(log_path_);
    std::stringstream text;
    text << in.rdbuf();
    return text.str();
  }

  TempDir dir_;
  std::unique_ptr<TestCa> ca_;
  std::string cert_;
  std::string key_;
  std::string log_path_;
  std::FILE* log_file_ = nullptr;
  std::unique_ptr<Logger> logger_;
  std::atomic<int> handled_{0};
  std::atomic<int> reloads_{0};
  LoopbackServer server_;
};

TEST_F(TlsServerTest, ServesHttpsWithKeepAliveAndTheTransportHeaders) {
  Start();
  TlsConnection connection(port(), Trusting());
  ASSERT_TRUE(connection.connected()) << connection.error();
  EXPECT_EQ(connection.protocol(), "TLSv1.3");
  EXPECT_EQ(connection.peer_serial(), SerialHex(16));
  for (int i = 0; i < 2; ++i) {  // twice on the one connection
    std::optional<HttpReply> reply = connection.Request("GET", "/hello");
    ASSERT_TRUE(reply);
    EXPECT_EQ(reply->status, 200);
    EXPECT_EQ(reply->body, R"({"hello":"tls"})");
    EXPECT_EQ(reply->Header("strict-transport-security"), "max-age=31536000");
    EXPECT_EQ(reply->Header("x-content-type-options"), "nosniff");
    EXPECT_EQ(reply->Header("referrer-policy"), "no-referrer");
    EXPECT_EQ(reply->Header("access-control-allow-origin"), "");
    EXPECT_EQ(reply->Header("vary"), "");
  }
  // An error answer carries them too.
  HttpReply missing = testing::Https(port(), "GET", "/nothing", Trusting());
  EXPECT_EQ(missing.status, 404);
  EXPECT_EQ(missing.Header("strict-transport-security"), "max-age=31536000");
  EXPECT_EQ(missing.Header("referrer-policy"), "no-referrer");
  EXPECT_THAT(Log(), HasSubstr("\"event\":\"tls_ready\""));
  EXPECT_THAT(Log(), HasSubstr("\"serial\":\"" + SerialHex(16) + "\""));
}

TEST_F(TlsServerTest, AClientThatDoesNotTrustTheCaFailsTheHandshake) {
  Start();
  TempDir other_dir;
  TestCa other(other_dir.path().string());
  ASSERT_TRUE(other.ok()) << other.error();
  TlsConnection connection(port(), Trust(other.cert_file()));
  EXPECT_FALSE(connection.connected());
  EXPECT_THAT(connection.error(), HasSubstr("certificate verify failed"));
  // Nor one that asks for a name the certificate does not hold.
  TlsConnection wrong_name(port(), Trust(ca_->cert_file(), "cams.example"));
  EXPECT_FALSE(wrong_name.connected());
}

TEST_F(TlsServerTest, Tls12OnlyWithEcdheAeadSuitesInTheServersOrder) {
  Start();
  TlsClientOptions tls12 = Trusting();
  tls12.tls12_only = true;
  TlsConnection plain(port(), tls12);
  ASSERT_TRUE(plain.connected()) << plain.error();
  EXPECT_EQ(plain.protocol(), "TLSv1.2");
  EXPECT_EQ(plain.cipher(), "ECDHE-ECDSA-AES128-GCM-SHA256");
  // The client prefers ChaCha20, then AES-256: the server's order wins.
  tls12.tls12_ciphers =
      "ECDHE-ECDSA-CHACHA20-POLY1305:ECDHE-ECDSA-AES256-GCM-SHA384:ECDHE-ECDSA-AES128-GCM-SHA256";
  TlsConnection ordered(port(), tls12);
  ASSERT_TRUE(ordered.connected()) << ordered.error();
  EXPECT_EQ(ordered.cipher(), "ECDHE-ECDSA-AES128-GCM-SHA256");
  // CBC suites (not AEAD), even with ECDHE, are refused.
  tls12.tls12_ciphers = "ECDHE-ECDSA-AES128-SHA:ECDHE-ECDSA-AES256-SHA384";
  TlsConnection cbc(port(), tls12);
  EXPECT_FALSE(cbc.connected());
  EXPECT_THAT(cbc.error(), HasSubstr("handshake failure"));
  // Renegotiation is refused, and the connection can be used no further.
  tls12.tls12_ciphers.clear();
  TlsConnection renegotiating(port(), tls12);
  ASSERT_TRUE(renegotiating.connected()) << renegotiating.error();
  EXPECT_FALSE(renegotiating.Renegotiate());
}

TEST_F(TlsServerTest, PlainHttpIsRedirectedToHttps) {
  Start();
  const std::string authority = "cams.example:" + std::to_string(port());
  HttpConnection plain(port());
  ASSERT_TRUE(
      plain.SendRaw("GET /api/v1/cameras?limit=2 HTTP/1.1\r\nHost: " + authority + "\r\n\r\n"));
  std::optional<HttpReply> reply = plain.ReadReply();
  ASSERT_TRUE(reply);
  EXPECT_EQ(reply->status, 308);
  EXPECT_EQ(reply->Header("location"), "https://" + authority + "/api/v1/cameras?limit=2");
  EXPECT_EQ(reply->Header("connection"), "close");
  EXPECT_EQ(reply->Header("x-content-type-options"), "nosniff");
  EXPECT_EQ(reply->Header("strict-transport-security"), "");  // meaningless over plain HTTP
  EXPECT_TRUE(plain.WaitClosed());

  // HTTP/1.0 without a Host: the address the connection came in on.
  HttpConnection old(port());
  ASSERT_TRUE(old.SendRaw("GET /readyz HTTP/1.0\r\n\r\n"));
  reply = old.ReadReply();
  ASSERT_TRUE(reply);
  EXPECT_EQ(reply->status, 308);
  EXPECT_EQ(reply->Header("location"), "https://127.0.0.1:" + std::to_string(port()) + "/readyz");

  // A Host that names no host: 400, and no Location.
  HttpConnection bad(port());
  ASSERT_TRUE(bad.SendRaw("GET / HTTP/1.1\r\nHost: evil.example/phish\r\n\r\n"));
  reply = bad.ReadReply();
  ASSERT_TRUE(reply);
  EXPECT_EQ(reply->status, 400);
  EXPECT_EQ(reply->Header("location"), "");
  EXPECT_THAT(reply->Header("content-type"), HasSubstr("application/problem+json"));
  EXPECT_THAT(reply->body, HasSubstr("is not a host name"));
  EXPECT_EQ(handled_.load(), 0);  // the handler saw none of them
}

TEST_F(TlsServerTest, PlainHttpIsRefusedWhenSoConfigured) {
  HttpServerOptions options;
  options.tls.plain_http = PlainHttpPolicy::kRefuse;
  Start(options);
  HttpConnection plain(port());
  ASSERT_TRUE(plain.SendRaw("GET /hello HTTP/1.1\r\nHost: localhost\r\n\r\n"));
  EXPECT_FALSE(plain.ReadReply().has_value());  // not a byte of HTTP
  EXPECT_EQ(handled_.load(), 0);
  EXPECT_THAT(Log(), HasSubstr("http_plain_refused"));
  EXPECT_EQ(testing::Https(port(), "GET", "/hello", Trusting()).status, 200);
}

TEST_F(TlsServerTest, ReloadServesTheNewCertificateToNewConnectionsOnly) {
  Start();
  TlsConnection before(port(), Trusting());
  ASSERT_TRUE(before.connected()) << before.error();
  ASSERT_EQ(before.peer_serial(), SerialHex(16));
  ASSERT_TRUE(ca_->Issue(cert_, key_, Numbered(17))) << ca_->error();
  engine::Status reloaded = server_->Reload();
  ASSERT_TRUE(reloaded.ok()) << reloaded.message();
  EXPECT_EQ(reloads_.load(), 1);
  TlsConnection after(port(), Trusting());
  ASSERT_TRUE(after.connected()) << after.error();
  EXPECT_EQ(after.peer_serial(), SerialHex(17));
  // The connection opened before goes on with its own.
  std::optional<HttpReply> reply = before.Request("GET", "/hello");
  ASSERT_TRUE(reply);
  EXPECT_EQ(reply->status, 200);
  EXPECT_THAT(Log(), HasSubstr("\"event\":\"tls_reloaded\""));
  EXPECT_THAT(Log(), HasSubstr("\"serial\":\"" + SerialHex(17) + "\""));
}

TEST_F(TlsServerTest, AFailedReloadKeepsTheCertificateInUse) {
  Start();
  std::ofstream(cert_) << "-----BEGIN CERTIFICATE-----\nnot base64 at all\n";
  engine::Status broken = server_->Reload();
  EXPECT_FALSE(broken.ok());
  EXPECT_THAT(broken.message(), HasSubstr("cannot load the TLS certificate '" + cert_ + "'"));
  EXPECT_THAT(Log(), HasSubstr("\"event\":\"tls_reload_failed\""));
  EXPECT_THAT(Log(), HasSubstr("the certificate loaded before stays in use"));
  TlsConnection still(port(), Trusting());
  ASSERT_TRUE(still.connected()) << still.error();
  EXPECT_EQ(still.peer_serial(), SerialHex(16));

  // A new certificate whose key is not the one in the key file.
  ASSERT_TRUE(ca_->Issue(cert_, dir_.File("other.key"), Numbered(18)));
  engine::Status mismatched = server_->Reload();
  EXPECT_FALSE(mismatched.ok());
  EXPECT_THAT(mismatched.message(), HasSubstr("does not match the certificate"));
  TlsConnection again(port(), Trusting());
  ASSERT_TRUE(again.connected()) << again.error();
  EXPECT_EQ(again.peer_serial(), SerialHex(16));
  EXPECT_EQ(reloads_.load(), 2);  // on_reload runs whatever became of the certificate
}

TEST_F(TlsServerTest, ReloadWithoutTlsCallsOnReloadOnly) {
  Start({}, /*tls=*/false);
  EXPECT_TRUE(server_->Reload().ok());
  EXPECT_EQ(reloads_.load(), 1);
  EXPECT_THAT(Log(), Not(HasSubstr("tls_")));
}

engine::Status CreateWith(const std::string& cert, const std::string& key, const Logger* logger) {
  HttpServerOptions options;
  options.host = "127.0.0.1";
  options.port = 0;
  options.handle_signals = false;
  options.tls.cert_file = cert;
  options.tls.key_file = key;
  auto server = HttpServer::Create(
      options, [](const api::Request&) { return api::Response{}; }, logger);
  return server.ok() ? engine::Status::Ok() : server.status();
}

TEST_F(TlsServerTest, CreateNamesTheFileThatCannotBeUsed) {
  EXPECT_TRUE(CreateWith(cert_, key_, logger_.get()).ok());

  engine::Status missing = CreateWith(dir_.File("none.pem"), key_, logger_.get());
  EXPECT_EQ(missing.code(), engine::StatusCode::kInvalidArgument);
  EXPECT_THAT(missing.message(), HasSubstr("cannot read the TLS certificate '" +
                                           dir_.File("none.pem") + "': No such file or directory"));
  EXPECT_THAT(CreateWith(cert_, dir_.File("none.key"), logger_.get()).message(),
              HasSubstr("cannot read the TLS key '" + dir_.File("none.key") + "'"));
  EXPECT_THAT(
      CreateWith(dir_.path().string(), key_, logger_.get()).message(),
      HasSubstr("cannot read the TLS certificate '" + dir_.path().string() + "': Is a directory"));
  // The files swapped: the key file is no certificate, the certificate no key.
  EXPECT_THAT(CreateWith(key_, cert_, logger_.get()).message(),
              HasSubstr("cannot load the TLS certificate '" + key_ + "'"));
  EXPECT_THAT(CreateWith(cert_, cert_, logger_.get()).message(),
              HasSubstr("cannot load the TLS key '" + cert_ + "'"));
  // Another certificate's key.
  ASSERT_TRUE(ca_->Issue(dir_.File("b.pem"), dir_.File("b.key"), Numbered(30)));
  EXPECT_THAT(CreateWith(cert_, dir_.File("b.key"), logger_.get()).message(),
              HasSubstr("the TLS key '" + dir_.File("b.key") +
                        "' does not match the certificate '" + cert_ + "'"));
  // An encrypted key: refused, and nothing waits for a passphrase.
  ASSERT_TRUE(
      ca_->Issue(dir_.File("c.pem"), dir_.File("c.key"), Numbered(31, KeyKind::kEcdsa, "secret")));
  EXPECT_THAT(CreateWith(dir_.File("c.pem"), dir_.File("c.key"), logger_.get()).message(),
              HasSubstr("the TLS key '" + dir_.File("c.key") + "' is encrypted"));
  // One file without the other.
  HttpServerOptions half;
  half.tls.cert_file = cert_;
  std::string error;
  EXPECT_FALSE(half.IsValid(&error));
  EXPECT_THAT(error, HasSubstr("a TLS certificate needs its key file too"));
  half.tls = {};
  half.tls.key_file = key_;
  EXPECT_FALSE(half.IsValid(&error));
  EXPECT_THAT(error, HasSubstr("a TLS key needs its certificate file too"));
  // A CORS origin not written as a browser sends it.
  HttpServerOptions cors;
  cors.cors_origins = {"https://Ops.Example"};
  EXPECT_FALSE(cors.IsValid(&error));
  EXPECT_THAT(error, HasSubstr("'https://ops.example'"));
  cors.cors_origins = {"*"};
  EXPECT_FALSE(cors.IsValid(&error));
  EXPECT_THAT(error, HasSubstr("is not an origin"));
}

TEST_F(TlsServerTest, AnRsaCertificateServesToo) {
  ASSERT_TRUE(ca_->Issue(cert_, key_, Numbered(40, KeyKind::kRsa)));
  Start();
  TlsClientOptions tls12 = Trusting();
  tls12.tls12_only = true;
  TlsConnection connection(port(), tls12);
  ASSERT_TRUE(connection.connected()) << connection.error();
  EXPECT_EQ(connection.cipher(), "ECDHE-RSA-AES128-GCM-SHA256");
  EXPECT_EQ(connection.peer_serial(), SerialHex(40));
}

TEST_F(TlsServerTest, WssStreamsAndTheStopClosesItGoingAway) {
  StreamHub hub;
  hub.SetWelcome([] {
    return std::vector<std::string>{api::ToJson(api::CameraMessage{1, 1, "a", "streaming", ""})};
  });
  HttpServerOptions options;
  options.stream_hub = &hub;
  Start(options);
  WssClient client(port(), "/api/v1/stream", Trusting());
  ASSERT_TRUE(client.connected()) << client.error();
  EXPECT_EQ(client.status(), 101);
  EXPECT_EQ(client.hsts(), "max-age=31536000");
  std::optional<std::string> welcome = client.Read(std::chrono::seconds(30));
  ASSERT_TRUE(welcome);
  EXPECT_EQ(nlohmann::json::parse(*welcome)["type"], "camera");
  ASSERT_TRUE(WaitFor([&] { return hub.Stats().clients == 1; }));
  api::PositionsMessage positions;
  positions.time_ms = 7;
  hub.PublishPositions(positions);
  std::optional<std::string> message = client.Read(std::chrono::seconds(30));
  ASSERT_TRUE(message);
  EXPECT_EQ(nlohmann::json::parse(*message)["type"], "positions");
  // The client answers the close frame while the server stops.
  std::future<bool> stopped = std::async(std::launch::async, [this] { return server_.Stop(); });
  EXPECT_TRUE(client.WaitClosed(std::chrono::seconds(30)));
  EXPECT_EQ(client.close_code(), 1001);
  EXPECT_TRUE(stopped.get());
  EXPECT_THAT(Log(), Not(HasSubstr("http_stop_forced")));
  EXPECT_EQ(hub.Stats().clients, 0u);
}

TEST_F(TlsServerTest, TheStopClosesAnIdleConnectionWithCloseNotify) {
  Start();
  TlsConnection idle(port(), Trusting());
  ASSERT_TRUE(idle.connected()) << idle.error();
  ASSERT_TRUE(idle.Request("GET", "/hello").has_value());
  EXPECT_TRUE(server_.Stop());
  EXPECT_TRUE(idle.WaitClosed());
  EXPECT_TRUE(idle.close_notify());
  EXPECT_THAT(Log(), Not(HasSubstr("http_stop_forced")));
}

TEST_F(TlsServerTest, TheStopEndsAStreamedResponse) {
  Start();
  TlsConnection viewer(port(), Trusting());
  ASSERT_TRUE(viewer.connected()) << viewer.error();
  ASSERT_TRUE(viewer.SendRaw("GET /parts HTTP/1.1\r\nHost: localhost\r\n\r\n"));
  ASSERT_TRUE(WaitFor([&] { return server_->Stats().mjpeg_parts_sent >= 2; }));
  EXPECT_TRUE(server_.Stop());
  std::optional<HttpReply> reply = viewer.ReadReply();  // to the end of the connection
  ASSERT_TRUE(reply);
  EXPECT_EQ(reply->status, 200);
  EXPECT_EQ(reply->Header("strict-transport-security"), "max-age=31536000");
  EXPECT_THAT(reply->body, HasSubstr("--tick\r\nContent-Type: text/plain\r\n\r\ntick\r\n"));
  EXPECT_THAT(Log(), HasSubstr("\"reason\":\"server stopping\""));
  EXPECT_THAT(Log(), Not(HasSubstr("http_stop_forced")));
}

TEST_F(TlsServerTest, AnEarlyAnswerReachesAClientStillSending) {
  HttpServerOptions options;
  options.max_body_bytes = 1024;
  Start(options);
  TlsConnection upload(port(), Trusting());
  ASSERT_TRUE(upload.connected()) << upload.error();
  ASSERT_TRUE(
      upload.SendRaw("POST /hello HTTP/1.1\r\nHost: localhost\r\nContent-Length: 1000000"
                     "\r\nContent-Type: application/json\r\n\r\n" +
                     std::string(64 << 10, 'x')));
  std::optional<HttpReply> reply = upload.ReadReply();
  ASSERT_TRUE(reply);
  EXPECT_EQ(reply->status, 413);
  EXPECT_TRUE(upload.WaitClosed());
}

TEST_F(TlsServerTest, AConnectionBeyondTheLimitIsClosedUnanswered) {
  HttpServerOptions options;
  options.max_connections = 1;
  Start(options);
  TlsConnection first(port(), Trusting());
  ASSERT_TRUE(first.connected()) << first.error();
  TlsConnection second(port(), Trusting());
  EXPECT_FALSE(second.connected());
  EXPECT_TRUE(first.Request("GET", "/hello").has_value());
}

TEST_F(TlsServerTest, PlainServerHasTheTransportHeadersButNoHsts) {
  Start({}, /*tls=*/false);
  HttpReply reply = testing::Http(port(), "GET", "/hello");
  EXPECT_EQ(reply.status, 200);
  EXPECT_EQ(reply.Header("x-content-type-options"), "nosniff");
  EXPECT_EQ(reply.Header("referrer-policy"), "no-referrer");
  EXPECT_EQ(reply.Header("strict-transport-security"), "");
  HttpReply missing = testing::Http(port(), "GET", "/nothing");
  EXPECT_EQ(missing.status, 404);
  EXPECT_EQ(missing.Header("referrer-policy"), "no-referrer");
}

TEST_F(TlsServerTest, CorsIsOffByDefault) {
  Start({}, /*tls=*/false);
  HttpReply get = testing::Http(port(), "GET", "/hello", "", {{"Origin", "https://a.example"}});
  EXPECT_EQ(get.status, 200);
  EXPECT_EQ(get.Header("access-control-allow-origin"), "");
  EXPECT_EQ(get.Header("vary"), "");
  // A preflight is a request like any other: the handler answers it.
  HttpReply preflight =
      testing::Http(port(), "OPTIONS", "/hello", "",
                    {{"Origin", "https://a.example"}, {"Access-Control-Request-Method", "POST"}});
  EXPECT_EQ(preflight.status, 405);
  EXPECT_EQ(preflight.Header("access-control-allow-methods"), "");
  EXPECT_EQ(handled_.load(), 2);
}

TEST_F(TlsServerTest, CorsAllowsListedOriginsOnly) {
  HttpServerOptions options;
  options.cors_origins = {"https://a.example"};
  Start(options);
  HttpReply get =
      testing::Https(port(), "GET", "/hello", Trusting(), "", {{"Origin", "https://a.example"}});
  EXPECT_EQ(get.status, 200);
  EXPECT_EQ(get.Header("access-control-allow-origin"), "https://a.example");
  EXPECT_EQ(get.Header("vary"), "Origin");
  EXPECT_EQ(get.Header("access-control-allow-credentials"), "");

  const int before = handled_.load();
  HttpReply preflight = testing::Https(
      port(), "OPTIONS", "/hello", Trusting(), "",
      {{"Origin", "https://a.example"}, {"Access-Control-Request-Method", "DELETE"}});
  EXPECT_EQ(preflight.status, 204);
  EXPECT_EQ(preflight.Header("access-control-allow-origin"), "https://a.example");
  EXPECT_EQ(preflight.Header("access-control-allow-methods"),
            "GET, HEAD, POST, PUT, PATCH, DELETE");
  EXPECT_EQ(preflight.Header("access-control-allow-headers"), "Authorization, Content-Type");
  EXPECT_EQ(preflight.Header("strict-transport-security"), "max-age=31536000");
  EXPECT_EQ(handled_.load(), before);  // answered by the transport

  HttpReply other =
      testing::Https(port(), "GET", "/hello", Trusting(), "", {{"Origin", "https://b.example"}});
  EXPECT_EQ(other.status, 200);
  EXPECT_EQ(other.Header("access-control-allow-origin"), "");
  EXPECT_EQ(other.Header("vary"), "Origin");
  HttpReply other_preflight = testing::Https(
      port(), "OPTIONS", "/hello", Trusting(), "",
      {{"Origin", "https://b.example"}, {"Access-Control-Request-Method", "DELETE"}});
  EXPECT_EQ(other_preflight.status, 405);
  EXPECT_EQ(other_preflight.Header("access-control-allow-origin"), "");
  EXPECT_EQ(other_preflight.Header("access-control-allow-methods"), "");
}

}  // namespace
}  // namespace tls_server_test
}  // namespace campos::server
