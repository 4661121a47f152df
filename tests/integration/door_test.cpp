// Problems refused at the door, and explained (issue 19 item 7), with the real `campos serve`
// binary on a real SQLite file: a camera whose file or simulator camera is not there is 400 at
// POST and PATCH and nothing is stored; RTSP cameras that fail (nothing listening, a path the
// project's RTSP server does not serve, its credentials missing, a server that accepts and says
// nothing) show the class in their status and in /metrics; FFmpeg's lines reach the log as JSON
// naming the camera, and no line of the server's output is anything but JSON.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <fstream>
#include <random>
#include <regex>
#include <sstream>

#include "tests/support/campos_process.hpp"
#include "tests/support/http_client.hpp"
#include "tests/support/loopback.hpp"
#include "tests/support/rtsp_fixture.hpp"
#include "tests/support/temp_dir.hpp"
#include "tests/support/wait_for.hpp"

namespace campos::testing {
namespace {

using nlohmann::json;
using ::testing::HasSubstr;

constexpr auto kDoorWait = std::chrono::seconds(120);
// Each poll is a request: slow enough to stay well within the server's rate limit.
constexpr auto kPoll = std::chrono::milliseconds(250);

class DoorTest : public ::testing::Test {
 protected:
  void StartServer() {
    std::string failure;
    server_ = CamposServer::Start(db_, {"--workers", "1"}, {}, &failure);
    ASSERT_NE(server_, nullptr) << failure;
  }
  int port() const { return server_->port(); }
  HttpReply Post(const std::string& name, const std::string& url) {
    return Http(port(), "POST", "/api/v1/cameras", json{{"name", name}, {"url", url}}.dump());
  }
  std::int64_t Create(const std::string& name, const std::string& url) {
    HttpReply r = Post(name, url);
    EXPECT_EQ(r.status, 201) << r.body;
    return r.status == 201 ? r.Json()["id"].get<std::int64_t>() : 0;
  }
  json Cameras() { return Http(port(), "GET", "/api/v1/cameras").Json()["cameras"]; }
  json Status(std::int64_t id) {
    HttpReply r = Http(port(), "GET", "/api/v1/cameras/" + std::to_string(id) + "/status");
    return r.status == 200 ? r.Json() : json{{"http", r.status}};
  }
  static void ExpectUrlRefused(const HttpReply& r, const std::string& detail) {
    EXPECT_EQ(r.status, 400) << r.body;
    EXPECT_EQ(r.Header("content-type"), "application/problem+json");
    json j = r.Json();
    EXPECT_EQ(j["field"], "/url") << r.body;
    EXPECT_EQ(j["errors"][0]["field"], "/url");
    EXPECT_EQ(j["errors"][0]["detail"], detail);
  }

  TempDir dir_;
  std::string db_ = dir_.File("campos.db");
  std::unique_ptr<CamposServer> server_;
};

TEST_F(DoorTest, SourcesThatAreNotThereAreRefusedAtPostAndPatch) {
  StartServer();
  ExpectUrlRefused(Post("gone", "file:///nonexistent.mp4"),
                   "url file '/nonexistent.mp4' does not exist");
  ExpectUrlRefused(Post("dir", "file://" + dir_.File("")),
                   "url file '" + dir_.File("") + "' is a directory, not a video");
  ExpectUrlRefused(Post("nine", "sim://demo?camera=cam9"),
                   "url no camera 'cam9' in the scene 'demo' (cameras: cam1, cam2, cam3, cam4)");
  ExpectUrlRefused(
      Post("scene", "sim://" + dir_.File("none.json")),
      "url scene '" + dir_.File("none.json") + "': cannot read '" + dir_.File("none.json") + "'");
  // Options the source could never open with are refused by the form check, before any probe.
  ExpectUrlRefused(Post("bogus", "file:clip.mp4?pace=bogus"),
                   "url option pace must be realtime or fast, not 'bogus'");
  EXPECT_TRUE(Cameras().empty());

  std::int64_t id = Create("gate", "sim://demo?camera=cam1");
  std::string item = "/api/v1/cameras/" + std::to_string(id);
  json before = Http(port(), "GET", item).Json();
  ExpectUrlRefused(Http(port(), "PATCH", item, R"({"url":"sim://demo?camera=cam9"})"),
                   "url no camera 'cam9' in the scene 'demo' (cameras: cam1, cam2, cam3, cam4)");
  ExpectUrlRefused(Http(port(), "PATCH", item, R"({"url":"file:///nonexistent.mp4"})"),
                   "url file '/nonexistent.mp4' does not exist");
  EXPECT_EQ(Http(port(), "GET", item).Json(), before);
  ASSERT_EQ(Cameras().size(), 1u);

  // RTSP is not probed at the door: nothing listens there, and it is stored (and fails later).
  EXPECT_EQ(Post("later", "rtsp://127.0.0.1:" + std::to_string(UnusedPort()) + "/x").status, 201);
}

// A file that exists but is no video passes the door, then fails with the codec class.
TEST_F(DoorTest, AFileThatIsNoVideoFailsWithTheCodecClass) {
  std::string path = dir_.File("noise.mp4");
  {
    std::ofstream out(path, std::ios::binary);
    std::mt19937 random(3);
    for (int i = 0; i < 100000; ++i) out.put(static_cast<char>(random() & 0xff));
  }
  StartServer();
  std::int64_t id = Create("noise", "file://" + path);
  ASSERT_TRUE(
      WaitFor([&] { return Status(id).value("failure", json()) == "codec"; }, kDoorWait, kPoll))
      << Status(id).dump();
  EXPECT_THAT(Status(id)["last_error"].get<std::string>(), HasSubstr("moov atom not found"));
}

TEST_F(DoorTest, RtspFailuresAreClassifiedAndFfmpegsLinesAreJsonNamingTheCamera) {
  std::string failure;
  auto open = RtspServer::Start("test", "", &failure);
  ASSERT_NE(open, nullptr) << failure;
  auto guarded = RtspServer::Start("test", "", &failure, "admin:secret");
  ASSERT_NE(guarded, nullptr) << failure;
  SilentServer silent;
  StartServer();
  struct Case {
    std::string name;
    std::string url;
    std::string failure;
    std::int64_t id = 0;
  };
  std::vector<Case> cases = {
      {"nobody home", "rtsp://127.0.0.1:" + std::to_string(UnusedPort()) + "/cam", "refused"},
      {"wrong path", "rtsp://127.0.0.1:" + std::to_string(open->port()) + "/nope", "not_found"},
      {"no password", guarded->url(), "unauthorized"},
      {"bad password", "rtsp://admin:wrong@127.0.0.1:" + std::to_string(guarded->port()) + "/test",
       "unauthorized"},
      {"silent", "rtsp://127.0.0.1:" + std::to_string(silent.port()) + "/cam", "timeout"},
  };
  for (Case& c : cases) c.id = Create(c.name, c.url);
  std::int64_t good =
      Create("good", "rtsp://admin:secret@127.0.0.1:" + std::to_string(guarded->port()) + "/test");

  for (const Case& c : cases) {
    ASSERT_TRUE(WaitFor(
        [&] {
          json s = Status(c.id);
          return s.value("failure", json()) == c.failure && s["failures"].value(c.failure, 0) >= 2;
        },
        kDoorWait, kPoll))
        << c.name << ": " << Status(c.id).dump();
    json s = Status(c.id);
    EXPECT_EQ(s["state"], "reconnecting") << c.name;
    EXPECT_EQ(s["failures"].size(), 8u);
  }
  ASSERT_TRUE(
      WaitFor([&] { return Status(good).value("state", "") == "streaming"; }, kDoorWait, kPoll))
      << Status(good).dump();
  EXPECT_TRUE(Status(good)["failure"].is_null());
  EXPECT_EQ(Status(good)["failures"].value("unauthorized", -1), 0);

  std::string metrics = Http(port(), "GET", "/metrics").body;
  for (const Case& c : cases) {
    std::regex series("campos_camera_stream_failures_total\\{camera=\"" + std::to_string(c.id) +
                      "\",name=\"[^\"]*\",reason=\"" + c.failure + "\"\\} ([0-9]+)");
    std::smatch m;
    ASSERT_TRUE(std::regex_search(metrics, m, series)) << c.name << "\n" << metrics;
    EXPECT_GE(std::stol(m[1]), 2) << c.name;
  }
  EXPECT_THAT(metrics, HasSubstr("# TYPE campos_camera_stream_failures_total counter"));

  ASSERT_EQ(server_->Stop(), 0);
  // Every line the server wrote, on stdout and stderr, is one JSON object.
  std::istringstream log(server_->Log());
  std::string line;
  std::map<std::int64_t, std::vector<std::string>> ffmpeg;  // camera -> its FFmpeg messages
  int lines = 0;
  while (std::getline(log, line)) {
    ++lines;
    json j = json::parse(line, nullptr, false);
    ASSERT_FALSE(j.is_discarded() || !j.is_object()) << "not a JSON object: " << line;
    if (j["event"] == "ffmpeg") {
      ASSERT_TRUE(j.contains("camera")) << line;
      ffmpeg[j["camera"].get<std::int64_t>()].push_back(j["message"]);
      for (const Case& c : cases) {
        if (c.id == j["camera"]) {
          EXPECT_EQ(j["name"], c.name) << line;
        }
      }
      EXPECT_THAT(line, ::testing::Not(HasSubstr("wrong@")));
    }
  }
  EXPECT_GT(lines, 10);
  EXPECT_THAT(ffmpeg[cases[0].id], ::testing::Contains(HasSubstr("Connection refused")));
  EXPECT_THAT(ffmpeg[cases[1].id], ::testing::Contains(HasSubstr("404 Not Found")));
  EXPECT_THAT(ffmpeg[cases[2].id], ::testing::Contains(HasSubstr("401 Unauthorized")));
}

}  // namespace
}  // namespace campos::testing
