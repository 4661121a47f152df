// `campos serve --tls-cert --tls-key` as a site runs it: the real binary with a certificate from a
// CA the test makes (for localhost and 127.0.0.1), and real clients: the REST API over HTTPS
// (OpenSSL and curl), the stream over WSS, plain HTTP on the TLS port redirected or refused,
// downgrades refused (openssl s_client), the certificate reloaded on SIGHUP (and kept when the
// new files are broken), the start-up refusals, the no-TLS warning, CORS, and requests for files
// outside the dashboard, sent as raw bytes so that nothing normalises their paths.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <signal.h>

#include <cctype>
#include <fstream>
#include <functional>
#include <future>

#include "tests/support/campos_process.hpp"
#include "tests/support/http_client.hpp"
#include "tests/support/run_program.hpp"
#include "tests/support/temp_dir.hpp"
#include "tests/support/test_ca.hpp"
#include "tests/support/tls_client.hpp"
#include "tests/support/wait_for.hpp"

namespace campos::testing {
namespace tls_test {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

IssueOptions Numbered(long serial, KeyKind key = KeyKind::kEcdsa) {
  IssueOptions options;
  options.serial = serial;
  options.key = key;
  return options;
}

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

class TlsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(ca_.ok()) << ca_.error();
    ASSERT_TRUE(ca_.Issue(cert_, key_, Numbered(100))) << ca_.error();
  }

  // campos serve with the test's certificate (and `extra` flags).
  void StartServer(std::vector<std::string> extra = {}) {
    std::vector<std::string> args = {"--tls-cert", cert_, "--tls-key", key_};
    args.insert(args.end(), extra.begin(), extra.end());
    std::string failure;
    server_ = CamposServer::Start(db_, args, {}, &failure);
    ASSERT_NE(server_, nullptr) << failure;
  }
  int port() const { return server_->port(); }

  TlsClientOptions Trusting(const std::string& name = "localhost") const {
    TlsClientOptions options;
    options.ca_file = ca_.cert_file();
    options.server_name = name;
    return options;
  }

  // `openssl s_client` against the server, with `flags`; its output and exit code.
  RunResult Handshake(const std::vector<std::string>& flags) const {
    std::vector<std::string> argv = {"openssl",  "s_client",
                                     "-connect", "127.0.0.1:" + std::to_string(port()),
                                     "-CAfile",  ca_.cert_file()};
    argv.insert(argv.end(), flags.begin(), flags.end());
    return RunProgram(argv);
  }

  // The serial of the certificate a new connection sees.
  std::string ServedSerial() const {
    TlsConnection connection(port(), Trusting());
    EXPECT_TRUE(connection.connected()) << connection.error();
    return connection.peer_serial();
  }

  TempDir dir_;
  TestCa ca_{dir_.path().string()};
  std::string cert_ = dir_.File("fullchain.pem");
  std::string key_ = dir_.File("privkey.pem");
  std::string db_ = dir_.File("campos.db");
  std::unique_ptr<CamposServer> server_;
};

TEST_F(TlsTest, TheRestApiOverHttps) {
  StartServer();
  EXPECT_THAT(server_->Log(), HasSubstr("\"event\":\"tls_ready\""));
  TlsConnection connection(port(), Trusting());
  ASSERT_TRUE(connection.connected()) << connection.error();
  std::optional<HttpReply> created = connection.Request(
      "POST", "/api/v1/cameras", R"({"name":"gate","url":"sim://demo?camera=cam1"})");
  ASSERT_TRUE(created);
  EXPECT_EQ(created->status, 201) << created->body;
  EXPECT_EQ(created->Header("strict-transport-security"), "max-age=31536000");
  std::optional<HttpReply> list = connection.Request("GET", "/api/v1/cameras");
  ASSERT_TRUE(list);
  ASSERT_EQ(list->status, 200);
  EXPECT_EQ(list->Json()["cameras"][0]["name"], "gate");
  // The dashboard too, with the transport's headers.
  std::optional<HttpReply> page = connection.Request("GET", "/");
  ASSERT_TRUE(page);
  EXPECT_EQ(page->status, 200);
  EXPECT_EQ(page->Header("x-content-type-options"), "nosniff");
  EXPECT_EQ(page->Header("referrer-policy"), "no-referrer");
  EXPECT_EQ(page->Header("strict-transport-security"), "max-age=31536000");

  // curl, checking the certificate against the test CA, by name and by address.
  for (const char* host : {"localhost", "127.0.0.1"}) {
    RunResult curl =
        RunProgram({"curl", "-sS", "--cacert", ca_.cert_file(),
                    std::string("https://") + host + ":" + std::to_string(port()) + "/readyz"});
    EXPECT_EQ(curl.exit_code, 0) << curl.output;
    EXPECT_THAT(curl.output, HasSubstr("\"status\":\"ready\""));
  }
  // ... and refusing it without the CA.
  RunResult untrusted =
      RunProgram({"curl", "-sS", "https://localhost:" + std::to_string(port()) + "/readyz"});
  EXPECT_NE(untrusted.exit_code, 0);
  EXPECT_THAT(untrusted.output, HasSubstr("certificate"));
}

// The image's HEALTHCHECK (`campos health`, no flags) finds the server's TLS in its environment,
// as the container gives it, and asks over HTTPS.
TEST_F(TlsTest, TheHealthCheckAsksOverHttps) {
  StartServer();
  const std::map<std::string, std::string> env = {
      {"CAMPOS_LISTEN", "127.0.0.1:" + std::to_string(port())},
      {"CAMPOS_TLS_CERT", cert_},
      {"CAMPOS_TLS_KEY", key_}};
  RunResult health = RunCampos({"health"}, env);
  EXPECT_EQ(health.exit_code, 0) << health.output;
  EXPECT_THAT(health.output, HasSubstr("https://127.0.0.1:"));
  EXPECT_THAT(health.output, HasSubstr("ready"));
  // Asked over plain HTTP, the TLS port redirects: not ready, and it says what it got.
  RunResult plain = RunCampos({"health", "--url", "http://127.0.0.1:" + std::to_string(port())});
  EXPECT_EQ(plain.exit_code, 1);
  EXPECT_THAT(plain.output, HasSubstr("308"));
}

TEST_F(TlsTest, TheStreamOverWss) {
  StartServer();
  HttpReply created = Https(port(), "POST", "/api/v1/cameras", Trusting(),
                            R"({"name":"gate","url":"sim://demo?camera=cam1"})");
  ASSERT_EQ(created.status, 201) << created.body;
  WssClient client(port(), "/api/v1/stream", Trusting());
  ASSERT_TRUE(client.connected()) << client.error();
  EXPECT_EQ(client.status(), 101);
  // The welcome: the camera's state, then its changes.
  std::optional<std::string> message = client.Read(std::chrono::seconds(60));
  ASSERT_TRUE(message) << client.error();
  nlohmann::json first = nlohmann::json::parse(*message);
  EXPECT_EQ(first["type"], "camera");
  EXPECT_EQ(first["name"], "gate");
  // SIGTERM: the WebSocket closes going away, and campos exits 0.
  std::future<int> stopped = std::async(std::launch::async, [this] { return server_->Stop(); });
  EXPECT_TRUE(client.WaitClosed(std::chrono::seconds(60)));
  EXPECT_EQ(client.close_code(), 1001);
  EXPECT_EQ(stopped.get(), 0);
  EXPECT_THAT(server_->Log(), Not(HasSubstr("http_stop_forced")));
}

TEST_F(TlsTest, PlainHttpIsRedirectedByDefault) {
  StartServer();
  HttpConnection plain(port());
  const std::string host = "localhost:" + std::to_string(port());
  ASSERT_TRUE(plain.SendRaw("GET /api/v1/cameras?limit=1 HTTP/1.1\r\nHost: " + host + "\r\n\r\n"));
  std::optional<HttpReply> reply = plain.ReadReply();
  ASSERT_TRUE(reply);
  EXPECT_EQ(reply->status, 308);
  EXPECT_EQ(reply->Header("location"), "https://" + host + "/api/v1/cameras?limit=1");
  EXPECT_TRUE(plain.WaitClosed());
  // Where it points, the API answers.
  EXPECT_EQ(Https(port(), "GET", "/api/v1/cameras?limit=1", Trusting()).status, 200);
}

TEST_F(TlsTest, PlainHttpIsRefusedWhenSoConfigured) {
  StartServer({"--tls-plain-http", "refuse"});
  HttpConnection plain(port());
  ASSERT_TRUE(plain.SendRaw("GET /healthz HTTP/1.1\r\nHost: localhost\r\n\r\n"));
  EXPECT_FALSE(plain.ReadReply().has_value());  // the connection closes with no HTTP answer
  EXPECT_TRUE(plain.WaitClosed());
  EXPECT_EQ(Https(port(), "GET", "/healthz", Trusting()).status, 200);
}

TEST_F(TlsTest, DowngradesAreRefusedByTheServer) {
  // RSA: with this certificate OpenSSL could agree to the old RSA key exchange suites, so their
  // refusal is the server's policy, not a want of a matching key.
  ASSERT_TRUE(ca_.Issue(cert_, key_, Numbered(101, KeyKind::kRsa))) << ca_.error();
  StartServer();
  // SECLEVEL=0 lets the client offer what OpenSSL 3 itself would not: the alert comes from the
  // server (a client-side refusal says "no protocols available" and sends nothing).
  for (const char* version : {"-tls1", "-tls1_1"}) {
    RunResult old = Handshake({version, "-cipher", "DEFAULT:@SECLEVEL=0"});
    EXPECT_NE(old.exit_code, 0) << version << old.output;
    EXPECT_THAT(old.output, HasSubstr("alert protocol version")) << version;
    EXPECT_THAT(old.output, Not(HasSubstr("no protocols available"))) << version;
  }
  // TLS 1.2 suites without ECDHE or without AEAD.
  for (const char* suite :
       {"AES128-SHA", "AES128-GCM-SHA256", "ECDHE-RSA-AES128-SHA", "ECDHE-RSA-AES256-SHA384"}) {
    RunResult weak = Handshake({"-tls1_2", "-cipher", std::string(suite) + ":@SECLEVEL=0"});
    EXPECT_NE(weak.exit_code, 0) << suite << weak.output;
    EXPECT_THAT(weak.output, HasSubstr("alert handshake failure")) << suite;
  }
  // What is allowed: TLS 1.2 with ECDHE and AES-GCM, without compression; TLS 1.3.
  RunResult tls12 = Handshake({"-tls1_2"});
  EXPECT_EQ(tls12.exit_code, 0) << tls12.output;
  EXPECT_THAT(tls12.output, HasSubstr("Cipher is ECDHE-RSA-AES128-GCM-SHA256"));
  EXPECT_THAT(tls12.output, HasSubstr("Compression: NONE"));
  EXPECT_THAT(tls12.output, HasSubstr("Verify return code: 0 (ok)"));
  RunResult tls13 = Handshake({"-tls1_3"});
  EXPECT_EQ(tls13.exit_code, 0) << tls13.output;
  EXPECT_THAT(tls13.output, HasSubstr("New, TLSv1.3"));
}

TEST_F(TlsTest, SighupReloadsTheCertificate) {
  StartServer();
  EXPECT_THAT(server_->Log(), HasSubstr("\"serial\":\"" + SerialHex(100) + "\""));
  // Renewed: a new certificate and key at the same paths. The signal comes as soon as campos
  // says it listens, maybe before it serves: it is handled from then on all the same.
  ASSERT_TRUE(ca_.Issue(cert_, key_, Numbered(101))) << ca_.error();
  ASSERT_EQ(kill(server_->pid(), SIGHUP), 0);
  ASSERT_TRUE(server_->WaitForLog("\"serial\":\"" + SerialHex(101) + "\"")) << server_->Log();
  EXPECT_THAT(server_->Log(), HasSubstr("\"event\":\"tls_reloaded\""));
  EXPECT_EQ(ServedSerial(), SerialHex(101));

  // A broken file: the error is logged, and the certificate in use stays.
  std::ofstream(cert_, std::ios::trunc) << "not a certificate\n";
  ASSERT_EQ(kill(server_->pid(), SIGHUP), 0);
  ASSERT_TRUE(server_->WaitForLog("\"event\":\"tls_reload_failed\"")) << server_->Log();
  EXPECT_THAT(server_->Log(), HasSubstr("cannot load the TLS certificate '" + cert_ + "'"));
  EXPECT_EQ(ServedSerial(), SerialHex(101));
  EXPECT_EQ(Https(port(), "GET", "/healthz", Trusting()).status, 200);
  EXPECT_EQ(server_->Stop(), 0);
}

TEST_F(TlsTest, StartUpRefusesUnusableFiles) {
  auto serve = [this](std::vector<std::string> flags) {
    std::vector<std::string> args = {"serve", "--listen", "127.0.0.1:0", "--db", db_};
    args.insert(args.end(), flags.begin(), flags.end());
    return RunCampos(args);
  };
  const std::string missing = dir_.File("missing.pem");
  RunResult unreadable = serve({"--tls-cert", missing, "--tls-key", key_});
  EXPECT_EQ(unreadable.exit_code, 1) << unreadable.output;
  EXPECT_THAT(unreadable.output, HasSubstr("campos serve: cannot read the TLS certificate '" +
                                           missing + "': No such file or directory"));
  ASSERT_TRUE(ca_.Issue(dir_.File("other.pem"), dir_.File("other.key"), Numbered(7)));
  RunResult mismatched = serve({"--tls-cert", cert_, "--tls-key", dir_.File("other.key")});
  EXPECT_EQ(mismatched.exit_code, 1) << mismatched.output;
  EXPECT_THAT(mismatched.output, HasSubstr("the TLS key '" + dir_.File("other.key") +
                                           "' does not match the certificate '" + cert_ + "'"));
  RunResult alone = serve({"--tls-cert", cert_});
  EXPECT_EQ(alone.exit_code, 2) << alone.output;
  EXPECT_THAT(alone.output, HasSubstr("is set but not --tls-key"));
  RunResult from_env =
      RunCampos({"serve", "--listen", "127.0.0.1:0", "--db", db_}, {{"CAMPOS_TLS_KEY", key_}});
  EXPECT_EQ(from_env.exit_code, 2) << from_env.output;
  RunResult policy = serve({"--tls-cert", cert_, "--tls-key", key_, "--tls-plain-http", "maybe"});
  EXPECT_EQ(policy.exit_code, 2) << policy.output;
  EXPECT_THAT(policy.output, HasSubstr("tls-plain-http must be redirect or refuse"));
  RunResult origin = serve({"--cors-origin", "https://ops.example/"});
  EXPECT_EQ(origin.exit_code, 2) << origin.output;
  EXPECT_THAT(origin.output, HasSubstr("'https://ops.example/' is not an origin"));
}

TEST_F(TlsTest, WarnsWithoutTlsBeyondLoopback) {
  std::string failure;
  auto open = CamposServer::Start(dir_.File("a.db"), {"--listen", "0.0.0.0:0"}, {}, &failure);
  ASSERT_NE(open, nullptr) << failure;
  EXPECT_TRUE(open->WaitForLog("\"event\":\"no_tls\""));
  auto loopback = CamposServer::Start(dir_.File("b.db"), {}, {}, &failure);
  ASSERT_NE(loopback, nullptr) << failure;
  auto secured = CamposServer::Start(
      dir_.File("c.db"), {"--listen", "0.0.0.0:0", "--tls-cert", cert_, "--tls-key", key_}, {},
      &failure);
  ASSERT_NE(secured, nullptr) << failure;
  // Both have logged all they log at start-up once they answer.
  EXPECT_EQ(Http(loopback->port(), "GET", "/healthz").status, 200);
  EXPECT_EQ(Https(secured->port(), "GET", "/healthz", Trusting()).status, 200);
  EXPECT_THAT(loopback->Log(), Not(HasSubstr("no_tls")));
  EXPECT_THAT(secured->Log(), Not(HasSubstr("no_tls")));
}

TEST_F(TlsTest, CorsAnswersListedOriginsOnly) {
  std::string failure;
  auto plain = CamposServer::Start(dir_.File("plain.db"), {}, {}, &failure);
  ASSERT_NE(plain, nullptr) << failure;
  auto cors = CamposServer::Start(dir_.File("cors.db"),
                                  {"--cors-origin", "https://ops.example,http://localhost:5173"},
                                  {}, &failure);
  ASSERT_NE(cors, nullptr) << failure;
  const std::vector<std::pair<std::string, std::string>> preflight_headers = {
      {"Origin", "https://ops.example"},
      {"Access-Control-Request-Method", "POST"},
      {"Access-Control-Request-Headers", "authorization, content-type"}};

  // By default: no Access-Control-* header anywhere, and the preflight is answered as any
  // OPTIONS is.
  HttpReply get =
      Http(plain->port(), "GET", "/api/v1/cameras", "", {{"Origin", "https://ops.example"}});
  EXPECT_EQ(get.status, 200);
  HttpReply preflight = Http(plain->port(), "OPTIONS", "/api/v1/cameras", "", preflight_headers);
  HttpReply bare_options = Http(plain->port(), "OPTIONS", "/api/v1/cameras");
  EXPECT_TRUE(preflight.status == 404 || preflight.status == 405) << preflight.status;
  EXPECT_EQ(preflight.status, bare_options.status);
  for (const HttpReply* r : {&get, &preflight}) {
    for (const auto& [name, value] : r->headers) {
      EXPECT_EQ(name.rfind("access-control-", 0), std::string::npos) << name << ": " << value;
    }
  }

  // A listed origin.
  HttpReply listed =
      Http(cors->port(), "GET", "/api/v1/cameras", "", {{"Origin", "https://ops.example"}});
  EXPECT_EQ(listed.status, 200);
  EXPECT_EQ(listed.Header("access-control-allow-origin"), "https://ops.example");
  EXPECT_EQ(listed.Header("vary"), "Origin");
  EXPECT_EQ(listed.Header("access-control-allow-credentials"), "");
  HttpReply answered = Http(cors->port(), "OPTIONS", "/api/v1/cameras", "", preflight_headers);
  EXPECT_EQ(answered.status, 204);
  EXPECT_EQ(answered.Header("access-control-allow-origin"), "https://ops.example");
  EXPECT_THAT(answered.Header("access-control-allow-methods"), HasSubstr("POST"));
  EXPECT_EQ(answered.Header("access-control-allow-headers"), "Authorization, Content-Type");
  HttpReply dev = Http(cors->port(), "GET", "/healthz", "", {{"Origin", "http://localhost:5173"}});
  EXPECT_EQ(dev.Header("access-control-allow-origin"), "http://localhost:5173");

  // Another origin: nothing allowed, and its preflight is answered as by default.
  HttpReply other =
      Http(cors->port(), "GET", "/api/v1/cameras", "", {{"Origin", "https://evil.example"}});
  EXPECT_EQ(other.status, 200);
  EXPECT_EQ(other.Header("access-control-allow-origin"), "");
  auto evil_headers = preflight_headers;
  evil_headers[0].second = "https://evil.example";
  HttpReply refused = Http(cors->port(), "OPTIONS", "/api/v1/cameras", "", evil_headers);
  EXPECT_EQ(refused.status, bare_options.status);
  EXPECT_EQ(refused.Header("access-control-allow-origin"), "");
  EXPECT_EQ(refused.Header("access-control-allow-methods"), "");
}

// Each target over a raw connection: a 404, and never /etc/passwd nor the dashboard's page.
void ExpectNoFileOutside(const std::function<std::optional<HttpReply>(const std::string&)>& get) {
  for (const char* target :
       {"/../../etc/passwd", "/%2e%2e/%2e%2e/etc/passwd", "/assets/..%2f..%2fetc/passwd",
        "//etc/passwd", "/assets/%5c..%5c", "/assets/%5c..%5c..%5cetc%5cpasswd", "/index.html%00",
        "/assets/../index.html", "/%2e%2e%2f%2e%2e%2fetc%2fpasswd", "/..%00/etc/passwd"}) {
    std::optional<HttpReply> reply = get(target);
    ASSERT_TRUE(reply) << target;
    EXPECT_EQ(reply->status, 404) << target << "\n" << reply->body;
    EXPECT_THAT(reply->body, Not(HasSubstr("root:"))) << target;
    EXPECT_THAT(Lower(reply->body), Not(HasSubstr("<!doctype html"))) << target;
  }
}

TEST_F(TlsTest, NoFileOutsideTheDashboardIsServed) {
  std::string failure;
  auto plain = CamposServer::Start(dir_.File("plain.db"), {}, {}, &failure);
  ASSERT_NE(plain, nullptr) << failure;
  // The page itself is served, so the 404s below are the paths' own.
  EXPECT_THAT(Lower(Http(plain->port(), "GET", "/").body), HasSubstr("<!doctype html"));
  ExpectNoFileOutside([&](const std::string& target) {
    HttpConnection raw(plain->port());
    raw.SendRaw("GET " + target + " HTTP/1.1\r\nHost: localhost\r\nConnection: close\r\n\r\n");
    return raw.ReadReply();
  });
  StartServer();
  ExpectNoFileOutside([&](const std::string& target) {
    TlsConnection raw(port(), Trusting());
    raw.SendRaw("GET " + target + " HTTP/1.1\r\nHost: localhost\r\nConnection: close\r\n\r\n");
    return raw.ReadReply();
  });
}

}  // namespace
}  // namespace tls_test
}  // namespace campos::testing
