// A camera's password, looked for as an attacker with the API token would: the real `campos serve`
// (the demo's simulated cameras, so that tracks exist, and --api-token) with a camera
// rtsp://admin:<secret>@127.0.0.1:<unused port>/x, unreachable, so that FFmpeg and OpenCV produce
// its error. Then every GET of the OpenAPI document, the WebSocket stream, every track export,
// /metrics, the server's own log and `campos backup`'s output are searched for the password, as
// written (percent-encoded), decoded and encoded again: it must be in none. It is in the SQLite
// file (and so in a backup's copy): the RTSP camera needs it in clear (docs/security.md), and the
// file is the owner's only (0600).
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <filesystem>
#include <fstream>
#include <random>
#include <set>

#include "tests/support/campos_process.hpp"
#include "tests/support/http_client.hpp"
#include "tests/support/loopback.hpp"
#include "tests/support/sqlite_query.hpp"
#include "tests/support/temp_dir.hpp"
#include "tests/support/wait_for.hpp"
#include "tests/support/ws_client.hpp"

namespace campos::testing {
namespace {

using nlohmann::json;
using ::testing::HasSubstr;
using ::testing::Not;

constexpr auto kSecretsWait = std::chrono::seconds(180);  // generous: a loaded machine
constexpr char kToken[] = "secrets-test-token";

// A password nobody else would write: letters and digits (a "core" every form of it contains),
// then a percent-encoded '@' and more, so that its written, decoded and encoded forms differ.
struct Secret {
  std::string core;     // "pw" and 16 hex digits
  std::string written;  // as in the URL: core%40Xy
  std::string decoded;  // core@Xy

  static Secret Make() {
    std::random_device rd;
    std::mt19937_64 rng((static_cast<std::uint64_t>(rd()) << 32) ^ rd());
    char hex[17];
    std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(rng()));
    Secret s;
    s.core = std::string("pw") + hex;
    s.written = s.core + "%40Xy";
    s.decoded = s.core + "@Xy";
    return s;
  }
};

// What of `secret` `text` holds; empty when nothing.
std::string Leak(const std::string& text, const Secret& secret) {
  for (const std::string* form : {&secret.core, &secret.written, &secret.decoded}) {
    if (text.find(*form) != std::string::npos) return *form;
  }
  return "";
}

class SecretsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string failure;
    server_ = CamposServer::Start(db_,
                                  {"--demo", "--demo-video", dir_.File("none.avi"), "--workers",
                                   "2", "--api-token", kToken, "--log-level", "debug"},
                                  {}, &failure);
    ASSERT_NE(server_, nullptr) << failure;
    url_ = "rtsp://admin:" + secret_.written + "@127.0.0.1:" + std::to_string(UnusedPort()) + "/x";
    HttpReply created =
        Get("POST", "/api/v1/cameras", json{{"name", "gate"}, {"url", url_}}.dump());
    ASSERT_EQ(created.status, 201) << created.body;
    id_ = created.Json()["id"].get<std::int64_t>();
    // Until its state carries the error FFmpeg and OpenCV made of the refused connection.
    ASSERT_TRUE(WaitFor(
        [&] {
          HttpReply status = Get("GET", Item() + "/status");
          return status.status == 200 && !status.Json().value("last_error", "").empty();
        },
        kSecretsWait, std::chrono::milliseconds(200)))
        << Get("GET", Item() + "/status").body;
  }

  // One request with the token; a stream (the live MJPEG) is read for the connection's 3 s.
  HttpReply Get(const std::string& method, const std::string& target,
                const std::string& body = "") {
    HttpConnection connection(server_->port(), std::chrono::seconds(3));
    auto reply = connection.Request(method, target, body,
                                    {{"Authorization", std::string("Bearer ") + kToken}});
    return reply.value_or(HttpReply{});
  }

  std::string Item() const { return "/api/v1/cameras/" + std::to_string(id_); }

  // Asserts that neither the body nor any header of `r` holds the secret.
  void ExpectClean(const HttpReply& r, const std::string& what) {
    EXPECT_EQ(Leak(r.body, secret_), "") << what << " (" << r.status << "): " << r.body;
    for (const auto& [name, value] : r.headers) {
      EXPECT_EQ(Leak(value, secret_), "") << what << ": header " << name << ": " << value;
    }
  }

  // A stored track's id (the demo's cameras make them), waiting for one.
  std::int64_t SomeTrackId() {
    std::int64_t track = 0;
    WaitFor(
        [&] {
          HttpReply tracks = Get("GET", "/api/v1/tracks?limit=1");
          if (tracks.status != 200 || tracks.Json()["tracks"].empty()) return false;
          track = tracks.Json()["tracks"][0]["id"].get<std::int64_t>();
          return true;
        },
        kSecretsWait, std::chrono::milliseconds(500));
    return track;
  }

  TempDir dir_;
  std::string db_ = dir_.File("campos.db");
  std::unique_ptr<CamposServer> server_;
  Secret secret_ = Secret::Make();
  std::string url_;
  std::int64_t id_ = 0;
};

TEST_F(SecretsTest, TheCameraErrorEchoesTheUrlMaskedNotThePassword) {
  HttpReply status = Get("GET", Item() + "/status");
  ASSERT_EQ(status.status, 200);
  // The error names the URL, as FFmpeg's failures do: masked.
  EXPECT_THAT(status.Json()["last_error"].get<std::string>(),
              HasSubstr("rtsp://admin:***@127.0.0.1"));
  ExpectClean(status, "status");
  HttpReply camera = Get("GET", Item());
  EXPECT_EQ(camera.Json()["url"], "rtsp://admin:***@" + url_.substr(url_.find("@127.0.0.1") + 1));
}

TEST_F(SecretsTest, NoGetOperationOfTheOpenApiDocumentShowsThePassword) {
  const std::int64_t track = SomeTrackId();
  ASSERT_NE(track, 0) << "the demo stored no track";
  HttpReply doc = Get("GET", "/api/v1/openapi.json");
  ASSERT_EQ(doc.status, 200);
  const json paths = doc.Json()["paths"];
  int asked = 0;
  for (const auto& [path, item] : paths.items()) {
    if (!item.contains("get")) continue;
    std::string concrete = path;
    const std::string id =
        path.rfind("/api/v1/tracks/", 0) == 0 ? std::to_string(track) : std::to_string(id_);
    for (const std::string name : {"{id}", "{version}"}) {
      if (auto p = concrete.find(name); p != std::string::npos) {
        concrete.replace(p, name.size(), name == "{id}" ? id : "1");
      }
    }
    EXPECT_EQ(concrete.find('{'), std::string::npos) << path << ": a path parameter left";
    // A required window (tracks/points) is given; the rest with no query.
    if (path == "/api/v1/tracks/points") concrete += "?from=0&to=99999999999999";
    HttpReply r = Get("GET", concrete);
    EXPECT_NE(r.status, 0) << concrete << ": no answer";
    EXPECT_NE(r.status, 401) << concrete << ": the token was refused";
    ExpectClean(r, "GET " + concrete);
    ++asked;
  }
  EXPECT_GE(asked, 15) << "the document lists fewer GET operations than expected";
}

TEST_F(SecretsTest, TheWebSocketStreamNeverCarriesThePassword) {
  WsClient ws(server_->port(), std::string("/api/v1/stream?token=") + kToken);
  ASSERT_TRUE(ws.connected()) << ws.status() << " " << ws.body();
  // Restarted (its description changed, its url sent back masked, as the edit form does), the
  // camera reports its states anew, errors included.
  HttpReply patched =
      Get("PATCH", Item(),
          json{{"url", "rtsp://admin:***@" + url_.substr(url_.find("@127.0.0.1") + 1)},
               {"description", "restarted"}}
              .dump());
  ASSERT_EQ(patched.status, 200) << patched.body;
  int messages = 0;
  bool camera_error = false;
  const auto deadline = std::chrono::steady_clock::now() + kSecretsWait;
  const auto enough = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  while (std::chrono::steady_clock::now() < deadline &&
         (!camera_error || std::chrono::steady_clock::now() < enough) && !ws.closed()) {
    auto text = ws.Read(std::chrono::milliseconds(500));
    if (!text) continue;
    ++messages;
    EXPECT_EQ(Leak(*text, secret_), "") << *text;
    json m = json::parse(*text);
    if (m.value("type", "") == "camera" && m.value("camera", 0) == id_ &&
        !m.value("error", "").empty()) {
      camera_error = true;
      EXPECT_THAT(m["error"].get<std::string>(), HasSubstr("rtsp://admin:***@"));
    }
  }
  EXPECT_TRUE(camera_error) << "no camera message with the camera's error in " << messages;
  // The patch kept the password: the stored url is still the one given.
  EXPECT_EQ(QueryText(db_, "SELECT url FROM cameras WHERE id = " + std::to_string(id_)), url_);
}

TEST_F(SecretsTest, NoTrackExportShowsThePassword) {
  const std::int64_t track = SomeTrackId();
  ASSERT_NE(track, 0) << "the demo stored no track";
  const std::string window = "from=0&to=99999999999999";
  const std::string by_camera = "camera=" + std::to_string(id_);
  std::vector<std::string> targets;
  for (const char* format : {"json", "geojson", "csv", "mot"}) {
    targets.push_back("/api/v1/tracks?format=" + std::string(format) + "&" + window);
    targets.push_back("/api/v1/tracks?format=" + std::string(format) + "&" + window + "&" +
                      by_camera);
    targets.push_back("/api/v1/tracks/" + std::to_string(track) + "?format=" + format + "&" +
                      window);
  }
  for (const char* format : {"json", "ndjson", "csv", "mot"}) {
    targets.push_back("/api/v1/tracks/points?format=" + std::string(format) + "&" + window);
  }
  for (const std::string& target : targets) {
    HttpReply r = Get("GET", target);
    EXPECT_EQ(r.status, 200) << target << ": " << r.body;
    ExpectClean(r, target);
  }
}

TEST_F(SecretsTest, MetricsDoNotShowThePassword) {
  HttpReply metrics = Get("GET", "/metrics");
  ASSERT_EQ(metrics.status, 200);
  // The camera is there, by its id and name.
  EXPECT_THAT(metrics.body, HasSubstr("camera=\"" + std::to_string(id_) + "\",name=\"gate\""));
  ExpectClean(metrics, "/metrics");
}

TEST_F(SecretsTest, ProblemDetailsDoNotRepeatThePassword) {
  for (const std::string& url : {"ftp://admin:" + secret_.written + "@127.0.0.1/x",
                                 "rtsp:/admin:" + secret_.written + "@h/x",
                                 "rtsp://admin:" + secret_.core + "/y@127.0.0.1/x",
                                 "rtsp://admin:" + secret_.written + "@127.0.0.1:70000/x"}) {
    HttpReply r = Get("POST", "/api/v1/cameras", json{{"name", "bad"}, {"url", url}}.dump());
    EXPECT_EQ(r.status, 400) << url;
    ExpectClean(r, "POST " + url);
    HttpReply p = Get("PATCH", Item(), json{{"url", url}}.dump());
    EXPECT_EQ(p.status, 400) << url;
    ExpectClean(p, "PATCH " + url);
  }
  HttpReply stars =
      Get("POST", "/api/v1/cameras", json{{"name", "new"}, {"url", "rtsp://admin:***@h/x"}}.dump());
  EXPECT_EQ(stars.status, 400);
  EXPECT_THAT(stars.body, HasSubstr("send the password itself"));
}

TEST_F(SecretsTest, TheServersLogDoesNotShowThePassword) {
  // Some requests and a restart of the camera, so that the log has more than its start.
  Get("GET", "/api/v1/cameras");
  Get("PATCH", Item(), json{{"enabled", false}}.dump());
  Get("PATCH", Item(), json{{"enabled", true}}.dump());
  ASSERT_TRUE(WaitFor(
      [&] {
        HttpReply status = Get("GET", Item() + "/status");
        return status.status == 200 && status.Json().value("reconnects", 0) > 0;
      },
      kSecretsWait, std::chrono::milliseconds(200)));
  ASSERT_EQ(server_->Stop(SIGTERM), 0);
  const std::string log = server_->Log();
  EXPECT_THAT(log, HasSubstr("camera_reconnecting"));  // the capture's failures are logged
  EXPECT_THAT(log, HasSubstr("rtsp://admin:***@127.0.0.1"));
  EXPECT_EQ(Leak(log, secret_), "") << log;
}

TEST_F(SecretsTest, TheDatabaseAndABackupHoldThePasswordAndABackupSaysNothingOfIt) {
  // In clear in the database, where the RTSP camera needs it; the file is the owner's only.
  EXPECT_EQ(QueryText(db_, "SELECT url FROM cameras WHERE id = " + std::to_string(id_)), url_);
  struct stat st {};
  ASSERT_EQ(stat(db_.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u) << std::oct << (st.st_mode & 0777);

  TempDir out_dir;
  const std::string copy = out_dir.File("campos-backup.db");
  RunResult backup = RunCampos({"backup", copy, "--db", db_});
  ASSERT_EQ(backup.exit_code, 0) << backup.output;
  EXPECT_EQ(Leak(backup.output, secret_), "") << backup.output;
  // What campos backup made besides the copy (a manifest, if it ever makes one) says nothing.
  for (const auto& entry : std::filesystem::directory_iterator(out_dir.path())) {
    if (entry.path() == copy) continue;
    std::ifstream in(entry.path(), std::ios::binary);
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    EXPECT_EQ(Leak(text, secret_), "") << entry.path();
  }
  // The copy is the whole database, the password included: a secret, and made so.
  EXPECT_EQ(QueryText(copy, "SELECT url FROM cameras WHERE id = " + std::to_string(id_)), url_);
  ASSERT_EQ(stat(copy.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u) << std::oct << (st.st_mode & 0777);
}

}  // namespace
}  // namespace campos::testing
