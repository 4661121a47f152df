// The live service end to end, with real parts: the real `campos serve` binary on a real SQLite
// file, simulated and RTSP cameras (a real gst-rtsp-server on 127.0.0.1), real WebSocket
// clients. Positions stream, filters filter, a slow client slows nobody, a calibration put over
// REST moves the positions and a bad one changes nothing, SIGTERM flushes every point sent,
// kill -9 leaves an intact database, a full disk is reported while positions still stream, a
// missing V4L2 device fails alone, and an RTSP camera whose server dies reconnects when it comes
// back.
#include <chrono>

#include <fcntl.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sqlite3.h>
#include <sys/mount.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <regex>
#include <set>
#include <thread>

#include "tests/support/campos_process.hpp"
#include "tests/support/http_client.hpp"
#include "tests/support/rtsp_fixture.hpp"
#include "tests/support/sqlite_query.hpp"
#include "tests/support/temp_dir.hpp"
#include "tests/support/wait_for.hpp"
#include "tests/support/ws_client.hpp"

namespace campos::testing {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;
using Clock = std::chrono::steady_clock;
using nlohmann::json;

// Generous: the sanitizer builds run the detector many times slower, two servers at once.
constexpr auto kLong = std::chrono::seconds(180);

// The next message of `type` on `ws` that satisfies `pred`; nothing after `limit`.
std::optional<json> NextMessage(WsClient* ws, const std::string& type,
                                const std::function<bool(const json&)>& pred,
                                std::chrono::seconds limit = kLong) {
  const auto deadline = Clock::now() + limit;
  while (Clock::now() < deadline && !ws->closed()) {
    auto text = ws->Read(std::chrono::milliseconds(500));
    if (!text) continue;
    json m = json::parse(*text);
    if (m.value("type", "") == type && pred(m)) return m;
  }
  return std::nullopt;
}

bool HasTargets(const json& m) { return !m["targets"].empty(); }

// Polls `fn` every 200 ms (each poll may be a request to the service) until it is true; false
// after `limit`.
bool WaitForService(const std::function<bool()>& fn, std::chrono::seconds limit = kLong) {
  return WaitFor(fn, limit, std::chrono::milliseconds(200));
}

class LiveTest : public ::testing::Test {
 protected:
  // The demo's simulated cameras only (no PETS video), two workers.
  void StartDemo(const std::vector<std::string>& extra = {}) {
    std::vector<std::string> args = {"--demo", "--demo-video", dir_.File("none.avi"), "--workers",
                                     "2"};
    args.insert(args.end(), extra.begin(), extra.end());
    std::string failure;
    server_ = CamposServer::Start(db_, args, {}, &failure);
    ASSERT_NE(server_, nullptr) << failure;
  }
  void StartEmpty() {
    std::string failure;
    server_ = CamposServer::Start(db_, {"--workers", "2"}, {}, &failure);
    ASSERT_NE(server_, nullptr) << failure;
  }
  int port() const { return server_->port(); }

  json Status(std::int64_t id) {
    HttpReply r = Http(port(), "GET", "/api/v1/cameras/" + std::to_string(id) + "/status");
    if (r.status != 200) return json{{"state", "?"}, {"http", r.status}, {"body", r.body}};
    return r.Json();
  }

  std::int64_t CreateCamera(const std::string& name, const std::string& url) {
    HttpReply r =
        Http(port(), "POST", "/api/v1/cameras", json{{"name", name}, {"url", url}}.dump());
    EXPECT_EQ(r.status, 201) << r.body;
    return r.status == 201 ? r.Json()["id"].get<std::int64_t>() : 0;
  }

  TempDir dir_;
  std::string db_ = dir_.File("campos.db");
  std::unique_ptr<CamposServer> server_;
};

TEST_F(LiveTest, DemoStreamsWorldPositionsStatusSnapshotAndMetrics) {
  StartDemo();
  WsClient ws(port(), "/api/v1/stream");
  ASSERT_TRUE(ws.connected()) << ws.error();
  // Every camera's state first, then positions of targets seen by the simulated cameras.
  std::set<std::int64_t> streaming;
  auto cam = NextMessage(&ws, "camera", [&](const json& m) {
    if (m["state"] == "streaming") streaming.insert(m["camera"].get<std::int64_t>());
    return streaming.size() == 4;
  });
  ASSERT_TRUE(cam) << "the four demo cameras did not all report streaming";
  auto positions = NextMessage(&ws, "positions", HasTargets);
  ASSERT_TRUE(positions) << server_->Log();
  // The simulated site is 20 m x 15 m, and its people walk up to 1.2 m beyond it to enter and
  // leave: fused positions lie there, give or take half a metre. Not every one: the detector
  // makes an occasional false target (a shadow, the tree) that is positioned off the site, so
  // over ten messages at least 80% of the positions must lie there.
  int on_site = 0, all = 0;
  std::string off_site;
  for (int k = 0; k < 10; ++k) {
    auto m = k == 0 ? positions : NextMessage(&ws, "positions", HasTargets);
    ASSERT_TRUE(m) << server_->Log();
    for (const json& t : (*m)["targets"]) {
      EXPECT_GT(t["id"].get<long>(), 0);
      const double x = t["x"].get<double>(), y = t["y"].get<double>();
      ++all;
      if (x > -1.7 && x < 21.7 && y > -1.7 && y < 16.7) {
        ++on_site;
      } else {
        off_site += " (" + std::to_string(x) + ", " + std::to_string(y) + ")";
      }
      ASSERT_EQ(t["cov"].size(), 3u);
      EXPECT_GT(t["cov"][0].get<double>(), 0);
      EXPECT_FALSE(t["cameras"].empty());
      EXPECT_TRUE(t.contains("vx") && t.contains("vy") && t.contains("height"));
    }
  }
  EXPECT_GE(on_site, 0.8 * all) << "off the site:" << off_site;
  EXPECT_GT((*positions)["time"].get<std::int64_t>(), 1700000000000);
  EXPECT_GT((*positions)["latest_capture"].get<std::int64_t>(), 1700000000000);

  json st = Status(1);
  EXPECT_EQ(st["state"], "streaming") << st.dump();
  EXPECT_TRUE(st["positioning"].get<bool>()) << st.dump();
  EXPECT_EQ(st["frame_size"]["width"], 768);
  EXPECT_GT(st["frames_processed"].get<long>(), 0);

  HttpReply jpeg = Http(port(), "GET", "/api/v1/cameras/1/snapshot.jpg?overlay=true");
  EXPECT_EQ(jpeg.status, 200);
  EXPECT_EQ(jpeg.Header("content-type"), "image/jpeg");
  ASSERT_GT(jpeg.body.size(), 1000u);
  EXPECT_EQ(static_cast<unsigned char>(jpeg.body[0]), 0xFF);
  EXPECT_EQ(static_cast<unsigned char>(jpeg.body[1]), 0xD8);
  EXPECT_EQ(Http(port(), "GET", "/api/v1/cameras/99/snapshot.jpg").status, 404);

  HttpReply metrics = Http(port(), "GET", "/metrics");
  EXPECT_EQ(metrics.status, 200);
  EXPECT_THAT(metrics.body, HasSubstr("campos_camera_frames_processed_total{camera=\"1\""));
  EXPECT_THAT(metrics.body, HasSubstr("campos_ws_clients 1"));
  EXPECT_THAT(metrics.body, HasSubstr("campos_db_points_written_total"));

  // The dashboard: the page, never cached, and its script, named by its hash and cached.
  HttpReply page = Http(port(), "GET", "/");
  EXPECT_EQ(page.status, 200);
  EXPECT_THAT(page.Header("content-type"), HasSubstr("text/html"));
  EXPECT_EQ(page.Header("cache-control"), "no-cache");
  std::smatch script;
  if (std::regex_search(page.body, script, std::regex(R"re(src="(/assets/[^"]+\.js)")re"))) {
    HttpReply code = Http(port(), "GET", script[1].str());
    EXPECT_EQ(code.status, 200);
    EXPECT_THAT(code.Header("content-type"), HasSubstr("javascript"));
    EXPECT_THAT(code.Header("cache-control"), HasSubstr("immutable"));
    EXPECT_THAT(code.body, HasSubstr("/api/v1/stream"));
  } else {
    EXPECT_THAT(page.body, HasSubstr("CAMPOS_BUILD_WEB=OFF"));  // built without the dashboard
  }
  EXPECT_EQ(Http(port(), "GET", "/assets/none.js").status, 404);
}

// A demo camera switched to the hybrid detector runs it with the installed model (its status
// says so, with no note), and the people the CNN finds reach the stream as persons. A server whose
// model file is missing runs its cameras on the motion model, and each camera's status says why;
// nothing else fails.
TEST_F(LiveTest, CamerasRunTheHybridDetectorAndFallBackToMotionWithTheReason) {
  StartDemo();
  // The demo's simulated cameras run the motion model; one of them is switched to the hybrid.
  ASSERT_TRUE(WaitForService([&] { return Status(1).value("frames_processed", 0) > 0; }))
      << server_->Log();
  EXPECT_EQ(Status(1)["detector"], "motion");
  // The other three stop, so that the hybrid camera has the workers to itself: under the thread
  // sanitizer four cameras leave it about one frame a second, too few for its tracks to confirm.
  for (int id = 2; id <= 4; ++id) {
    HttpReply off = Http(port(), "PATCH", "/api/v1/cameras/" + std::to_string(id),
                         json{{"enabled", false}}.dump());
    ASSERT_EQ(off.status, 200) << off.body;
  }
  HttpReply patched = Http(port(), "PATCH", "/api/v1/cameras/1",
                           json{{"options", {{"detector", "hybrid"}}}}.dump());
  ASSERT_EQ(patched.status, 200) << patched.body;
  ASSERT_TRUE(WaitForService([&] {
    json st = Status(1);
    return st.value("detector", "") == "hybrid" && st.value("frames_processed", 0) > 0;
  })) << server_->Log();
  json status = Status(1);
  EXPECT_EQ(status["detector"], "hybrid") << status.dump();
  EXPECT_EQ(status["detector_note"], "") << status.dump();
  EXPECT_THAT(server_->Log(), HasSubstr("\"model_loaded\""));
  WsClient ws(port(), "/api/v1/stream");
  ASSERT_TRUE(ws.connected()) << ws.error();
  auto persons = NextMessage(&ws, "positions", [](const json& m) {
    for (const json& t : m["targets"])
      if (t.value("class", "") == "person") return true;
    return false;
  });
  EXPECT_TRUE(persons) << "no target was classified a person: " << server_->Log();
  server_.reset();

  TempDir other;
  std::string failure;
  server_ = CamposServer::Start(other.File("campos.db"),
                                {"--demo", "--demo-video", other.File("none.avi"), "--workers", "2",
                                 "--model", other.File("missing.onnx")},
                                {}, &failure);
  ASSERT_NE(server_, nullptr) << failure;
  ASSERT_TRUE(WaitForService([&] { return Status(1).value("frames_processed", 0) > 0; }))
      << server_->Log();
  EXPECT_THAT(server_->Log(), HasSubstr("\"model_unavailable\""));
  ASSERT_EQ(
      Http(port(), "PATCH", "/api/v1/cameras/1", json{{"options", {{"detector", "hybrid"}}}}.dump())
          .status,
      200);
  ASSERT_TRUE(WaitForService([&] { return !Status(1).value("detector_note", "").empty(); }))
      << server_->Log();
  status = Status(1);
  EXPECT_EQ(status["detector"], "motion") << status.dump();
  EXPECT_THAT(status["detector_note"].get<std::string>(), HasSubstr("missing.onnx"));
  EXPECT_THAT(status["detector_note"].get<std::string>(), HasSubstr("running motion"));
  // The camera's own option is kept: it is the service that cannot serve it.
  HttpReply camera = Http(port(), "GET", "/api/v1/cameras/1");
  EXPECT_EQ(camera.Json()["options"]["detector"], "hybrid") << camera.body;
  EXPECT_EQ(Http(port(), "GET", "/readyz").status, 200);
}

// A camera told to analyse 5 frames a second of its 10 fps stream, at half its size: it
// processes every frame and analyses every other one, and its people still reach the ground
// (the boxes found at 384x288 come back in the stream's 768x576 pixels, where its calibration
// is: positions off by that factor would fall far outside the site).
TEST_F(LiveTest, DetectFpsAndAnalysisSizeApplyAndPositionsStayOnSite) {
  StartDemo();
  for (int id = 2; id <= 4; ++id) {  // camera 1 alone feeds fusion
    ASSERT_EQ(Http(port(), "PATCH", "/api/v1/cameras/" + std::to_string(id),
                   json{{"enabled", false}}.dump())
                  .status,
              200);
  }
  HttpReply patched = Http(
      port(), "PATCH", "/api/v1/cameras/1",
      json{{"options", {{"detector", "motion"}, {"detect_fps", 5}, {"analysis_long_side", 400}}}}
          .dump());
  ASSERT_EQ(patched.status, 200) << patched.body;
  EXPECT_EQ(patched.Json()["options"]["detect_fps"], 5);
  EXPECT_EQ(patched.Json()["options"]["analysis_long_side"], 400);
  const auto restarted = std::chrono::steady_clock::now();
  ASSERT_TRUE(WaitForService([&] { return Status(1).value("frames_processed", 0) >= 60; }))
      << server_->Log();
  const json st = Status(1);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - restarted).count();
  const double processed = st["frames_processed"].get<double>();
  const double analysed = st["frames_analysed"].get<double>();
  // At most 5 a second, whatever the frames that reach the detector (a sanitizer build may drop
  // some); at the full 10 fps, every other one.
  EXPECT_GT(analysed, 0) << st.dump();
  EXPECT_LE(analysed, 5 * seconds + 2) << st.dump() << " over " << seconds << " s";
  if (st["fps_out"].get<double>() >= 9) {
    EXPECT_GT(analysed, 0.35 * processed) << st.dump();
    EXPECT_LT(analysed, 0.65 * processed) << st.dump();
  }
  WsClient ws(port(), "/api/v1/stream");
  ASSERT_TRUE(ws.connected()) << ws.error();
  int on_site = 0, all = 0;
  for (int i = 0; i < 10; ++i) {
    auto m = NextMessage(&ws, "positions", HasTargets);
    ASSERT_TRUE(m) << server_->Log();
    for (const json& t : (*m)["targets"]) {
      const double x = t["x"].get<double>(), y = t["y"].get<double>();
      on_site += x > -1.7 && x < 21.7 && y > -1.7 && y < 16.7;
      ++all;
    }
  }
  EXPECT_GE(on_site, all * 8 / 10) << on_site << " of " << all;
}

TEST_F(LiveTest, FiltersByCameraAndRegionFromQueryAndSubscribe) {
  StartDemo();
  WsClient by_camera(port(), "/api/v1/stream?camera=2");
  ASSERT_TRUE(by_camera.connected()) << by_camera.error();
  int checked = 0;
  for (int i = 0; i < 5; ++i) {
    auto m = NextMessage(&by_camera, "positions", HasTargets);
    ASSERT_TRUE(m);
    for (const json& t : (*m)["targets"]) {
      auto cams = t["cameras"].get<std::vector<std::int64_t>>();
      EXPECT_NE(std::find(cams.begin(), cams.end(), 2), cams.end()) << t.dump();
      ++checked;
    }
  }
  EXPECT_GT(checked, 0);
  by_camera.Close();
  // Connected only now: a client that does not read for long is closed as too slow, and a
  // sanitizer build may take longer than that over the loop above.
  WsClient by_region(port(), "/api/v1/stream?bbox=0,0,10,15");
  ASSERT_TRUE(by_region.connected()) << by_region.error();
  checked = 0;
  for (int i = 0; i < 5; ++i) {
    auto m = NextMessage(&by_region, "positions", HasTargets);
    ASSERT_TRUE(m);
    for (const json& t : (*m)["targets"]) {
      EXPECT_LE(t["x"].get<double>(), 10) << t.dump();
      ++checked;
    }
  }
  EXPECT_GT(checked, 0);
  // A subscribe message replaces the filter: now the other half of the site.
  ASSERT_TRUE(by_region.Send(R"({"type":"subscribe","cameras":null,"bbox":[10,0,20,15]})"));
  auto first = NextMessage(&by_region, "positions", [](const json& m) {
    for (const json& t : m["targets"]) {
      if (t["x"].get<double>() > 10) return true;
    }
    return false;
  });
  ASSERT_TRUE(first) << "no target east of x = 10 m after the subscribe";
  for (int i = 0; i < 5; ++i) {
    auto m = NextMessage(&by_region, "positions", [](const json&) { return true; });
    ASSERT_TRUE(m);
    for (const json& t : (*m)["targets"]) EXPECT_GE(t["x"].get<double>(), 10) << t.dump();
  }
  // A bad filter is refused before the upgrade, naming the parameter.
  WsClient bad(port(), "/api/v1/stream?bbox=1,2,3");
  EXPECT_FALSE(bad.connected());
  EXPECT_EQ(bad.status(), 400);
  EXPECT_THAT(bad.body(), HasSubstr("bbox"));
}

TEST_F(LiveTest, ASlowClientDoesNotDelayAFastOne) {
  StartDemo();
  WsClientOptions slow_options;
  slow_options.receive_buffer_bytes = 4096;
  std::vector<std::unique_ptr<WsClient>> slow;
  for (int i = 0; i < 5; ++i) {
    slow.push_back(std::make_unique<WsClient>(port(), "/api/v1/stream", slow_options));
    ASSERT_TRUE(slow.back()->connected());
  }
  WsClient fast(port(), "/api/v1/stream");
  ASSERT_TRUE(fast.connected());
  // The slow ones never read. The fast one sees positions go on, each newer than the last.
  std::int64_t last = 0;
  for (int i = 0; i < 50; ++i) {
    auto m = NextMessage(&fast, "positions", [](const json&) { return true; });
    ASSERT_TRUE(m) << "positions stopped after " << i << " messages";
    EXPECT_GT((*m)["time"].get<std::int64_t>(), last);
    last = (*m)["time"].get<std::int64_t>();
  }
  EXPECT_FALSE(fast.closed());
}

TEST_F(LiveTest, CalibrationOverRestMovesPositionsAndABadOneChangesNothing) {
  StartDemo();
  WsClient watcher(port(), "/api/v1/stream");
  ASSERT_TRUE(watcher.connected());
  // One camera left, so that every position is that camera's.
  for (int id = 2; id <= 4; ++id) {
    EXPECT_EQ(Http(port(), "DELETE", "/api/v1/cameras/" + std::to_string(id)).status, 204);
  }
  std::set<std::int64_t> deleted;
  EXPECT_TRUE(NextMessage(&watcher, "camera", [&](const json& m) {
    if (m["state"] == "deleted") deleted.insert(m["camera"].get<std::int64_t>());
    return deleted.size() == 3;
  })) << "the stream did not say that cameras 2-4 were deleted";
  watcher.Close();
  HttpReply active = Http(port(), "GET", "/api/v1/cameras/1/calibration");
  ASSERT_EQ(active.status, 200) << active.body;
  json calibration = active.Json()["calibration"];
  ASSERT_TRUE(calibration.is_object()) << active.body;
  const int version = active.Json()["version"].get<int>();

  WsClient ws(port(), "/api/v1/stream");
  ASSERT_TRUE(ws.connected());
  ASSERT_TRUE(NextMessage(&ws, "positions", [](const json& m) {
    return HasTargets(m) && m["targets"][0]["x"].get<double>() < 25;
  })) << server_->Log();

  // The same camera with its world moved 100 m along X: t' = t - R d, d = (100, 0, 0).
  json moved = calibration;
  json& r = moved["camera_from_world"]["rotation"];
  json& t = moved["camera_from_world"]["translation_m"];
  for (int i = 0; i < 3; ++i) t[i] = t[i].get<double>() - r[i][0].get<double>() * 100;
  moved.erase("camera_centre_m");
  HttpReply put = Http(port(), "PUT", "/api/v1/cameras/1/calibration", moved.dump());
  ASSERT_TRUE(put.status == 200 || put.status == 201) << put.body;
  ASSERT_TRUE(NextMessage(&ws, "positions", [](const json& m) {
    return HasTargets(m) && m["targets"][0]["x"].get<double>() > 90;
  })) << "positions did not move with the new calibration";

  // A rotation that is not one: refused, and nothing changes.
  json bad = moved;
  bad["camera_from_world"]["rotation"][0][0] = 2.0;
  HttpReply refused = Http(port(), "PUT", "/api/v1/cameras/1/calibration", bad.dump());
  EXPECT_EQ(refused.status, 422) << refused.body;
  EXPECT_THAT(refused.body, HasSubstr("rotation"));
  HttpReply after = Http(port(), "GET", "/api/v1/cameras/1/calibration");
  EXPECT_EQ(after.Json()["version"].get<int>(), version + 1);
  for (int i = 0; i < 3; ++i) {
    auto m = NextMessage(&ws, "positions", HasTargets);
    ASSERT_TRUE(m);
    EXPECT_GT((*m)["targets"][0]["x"].get<double>(), 80) << m->dump();
  }
}

TEST_F(LiveTest, SigtermStoresEveryPointItSent) {
  StartDemo();
  WsClient ws(port(), "/api/v1/stream");
  ASSERT_TRUE(ws.connected());
  std::optional<json> last;
  for (int i = 0; i < 5; ++i) {
    auto m = NextMessage(&ws, "positions", HasTargets);
    ASSERT_TRUE(m);
    last = m;
  }
  ASSERT_EQ(server_->Stop(SIGTERM), 0) << server_->Log();
  EXPECT_THAT(server_->Log(), HasSubstr("tracks_flushed"));
  EXPECT_EQ(QueryText(db_, "PRAGMA integrity_check"), "ok");
  // Every target of the last positions message is stored at that time.
  for (const json& t : (*last)["targets"]) {
    EXPECT_EQ(QueryInt(db_, "SELECT count(*) FROM track_points WHERE track_id = " +
                                std::to_string(t["id"].get<long>()) +
                                " AND t_ms = " + std::to_string((*last)["time"].get<long>())),
              1)
        << t.dump();
  }
  EXPECT_GT(QueryInt(db_, "SELECT count(*) FROM tracks"), 0);
}

TEST_F(LiveTest, KillNineLeavesAnIntactDatabaseAndIdsStayUnique) {
  StartDemo();
  ASSERT_TRUE(WaitForService([&] {
    return QueryInt(db_, "SELECT count(*) FROM track_points") > 5;
  })) << server_->Log();
  EXPECT_EQ(server_->Stop(SIGKILL), 128 + SIGKILL);
  EXPECT_EQ(QueryText(db_, "PRAGMA integrity_check"), "ok");
  const std::int64_t points = QueryInt(db_, "SELECT count(*) FROM track_points");
  const std::int64_t max_id = QueryInt(db_, "SELECT max(id) FROM tracks");
  EXPECT_GT(points, 5);
  // It starts again on the same file, and new tracks are numbered after the stored ones.
  StartDemo();
  WsClient ws(port(), "/api/v1/stream");
  ASSERT_TRUE(ws.connected());
  auto m = NextMessage(&ws, "positions", HasTargets);
  ASSERT_TRUE(m);
  for (const json& t : (*m)["targets"]) EXPECT_GT(t["id"].get<std::int64_t>(), max_id);
  HttpReply tracks = Http(port(), "GET", "/api/v1/tracks?limit=5");
  EXPECT_EQ(tracks.status, 200) << tracks.body;
}

// A size-limited file system of its own (tmpfs), mounted for the test and always unmounted.
class SmallFileSystem {
 public:
  SmallFileSystem(const std::string& path, const std::string& size) : path_(path) {
    std::filesystem::create_directories(path);
    if (::mount("tmpfs", path.c_str(), "tmpfs", 0, ("size=" + size).c_str()) == 0) {
      mounted_ = true;
    } else {
      error_ = std::strerror(errno);
    }
  }
  ~SmallFileSystem() {
    if (mounted_) ::umount2(path_.c_str(), MNT_DETACH);
  }
  bool mounted() const { return mounted_; }
  const std::string& error() const { return error_; }

  // Writes a file until the file system is full; the bytes written.
  long Fill(const std::string& name) {
    int fd = ::open((path_ + "/" + name).c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
    if (fd < 0) return -1;
    std::vector<char> block(64 << 10, 'x');
    long total = 0;
    while (true) {
      ssize_t n = ::write(fd, block.data(), block.size());
      if (n <= 0) break;
      total += n;
    }
    ::close(fd);
    return total;
  }

 private:
  std::string path_;
  bool mounted_ = false;
  std::string error_;
};

void ExpectProblem503(const HttpReply& r, const std::string& detail) {
  EXPECT_EQ(r.status, 503) << r.body;
  EXPECT_EQ(r.Header("content-type"), "application/problem+json");
  EXPECT_THAT(r.body, HasSubstr(detail));
}

double Metric(const std::string& text, const std::string& name) {
  std::smatch m;
  if (std::regex_search(text, m, std::regex("\n" + name + " ([0-9.eE+-]+)"))) {
    return std::stod(m[1]);
  }
  return -1;
}

TEST_F(LiveTest, AFullDiskIsReportedPositionsStillStreamAndWritesResumeWithSpace) {
  if (::geteuid() != 0) GTEST_SKIP() << "mounting a small tmpfs needs root (CI runs as root)";
  SmallFileSystem fs(dir_.File("small"), "24m");
  if (!fs.mounted()) GTEST_SKIP() << "cannot mount a tmpfs here: " << fs.error();
  db_ = dir_.File("small") + "/campos.db";
  StartDemo();
  ASSERT_TRUE(WaitForService([&] {
    return QueryInt(db_, "SELECT count(*) FROM track_points") > 5;
  })) << server_->Log();
  ASSERT_EQ(Http(port(), "GET", "/readyz").status, 200);

  ASSERT_GT(fs.Fill("filler"), 0);
  // Writes fail (once the WAL needs to grow): /readyz says why, /metrics counts it.
  HttpReply ready;
  ASSERT_TRUE(WaitForService([&] {
    ready = Http(port(), "GET", "/readyz");
    return ready.status == 503;
  })) << server_->Log();
  EXPECT_EQ(ready.Header("content-type"), "application/problem+json");
  EXPECT_THAT(ready.body, HasSubstr("track points cannot be stored"));
  EXPECT_THAT(ready.body, HasSubstr("live positions still stream"));
  std::string metrics = Http(port(), "GET", "/metrics").body;
  EXPECT_EQ(Metric(metrics, "campos_db_write_failing"), 1) << metrics;
  EXPECT_GT(Metric(metrics, "campos_db_write_errors_total"), 0) << metrics;
  EXPECT_THAT(server_->Log(), HasSubstr("full"));
  // Live positions go on.
  WsClient ws(port(), "/api/v1/stream");
  ASSERT_TRUE(ws.connected());
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(NextMessage(&ws, "positions", HasTargets)) << i;
  // A change that needs the disk fails clearly and changes nothing.
  const std::size_t cameras = Http(port(), "GET", "/api/v1/cameras").Json()["cameras"].size();
  HttpReply create = Http(port(), "POST", "/api/v1/cameras",
                          R"({"name":"while full","url":"sim://demo?camera=cam1"})");
  ExpectProblem503(create, "disk is full");
  // The server's file paths stay on the server.
  EXPECT_THAT(create.body, Not(HasSubstr(dir_.File("small"))));
  EXPECT_THAT(ready.body, Not(HasSubstr(dir_.File("small"))));
  EXPECT_EQ(Http(port(), "GET", "/api/v1/cameras").Json()["cameras"].size(), cameras);
  const std::int64_t stored_while_full = QueryInt(db_, "SELECT count(*) FROM track_points");

  // Space returns: the queued points are written and the service is ready again.
  std::filesystem::remove(dir_.File("small") + "/filler");
  ASSERT_TRUE(WaitForService([&] { return Http(port(), "GET", "/readyz").status == 200; }))
      << server_->Log();
  ASSERT_TRUE(WaitForService(
      [&] { return QueryInt(db_, "SELECT count(*) FROM track_points") > stored_while_full; }));
  metrics = Http(port(), "GET", "/metrics").body;
  EXPECT_EQ(Metric(metrics, "campos_db_write_failing"), 0) << metrics;
  ASSERT_EQ(server_->Stop(SIGTERM), 0) << server_->Log();
  EXPECT_EQ(QueryText(db_, "PRAGMA integrity_check"), "ok");
}

TEST_F(LiveTest, AMissingV4l2DeviceFailsAloneWithAClearError) {
  StartDemo();
  const std::int64_t id = CreateCamera("usb", "/dev/video9");
  ASSERT_GT(id, 0);
  json st;
  ASSERT_TRUE(WaitForService([&] {
    st = Status(id);
    return st["state"] == "failed" || st["state"] == "reconnecting";
  })) << st.dump();
  EXPECT_THAT(st["last_error"].get<std::string>(), HasSubstr("/dev/video9"));
  // The other cameras go on.
  const long before = Status(1)["frames_processed"].get<long>();
  EXPECT_TRUE(
      WaitForService([&] { return Status(1)["frames_processed"].get<long>() > before + 20; }));
  EXPECT_EQ(Status(1)["state"], "streaming");
}

TEST_F(LiveTest, RtspCameraReconnectsAfterItsServerDiesAndPositionsResume) {
  // A simulated camera's video, served over RTSP by a real server on 127.0.0.1.
  const std::string sim = dir_.File("sim");
  RunResult made =
      RunCampos({"simulate", "--out", sim, "--cameras", "1", "--targets", "4", "--seconds", "40",
                 "--fps", "10", "--size", "640x480", "--seed", "5"});
  ASSERT_EQ(made.exit_code, 0) << made.output;
  json site = json::parse(std::ifstream(sim + "/site.json"));
  const std::string video = sim + "/" + site["cameras"][0]["video"].get<std::string>();
  std::string failure;
  auto rtsp = RtspServer::Start("cam", video, &failure);
  ASSERT_NE(rtsp, nullptr) << failure;

  StartEmpty();
  const std::int64_t id = CreateCamera("rtsp-cam", rtsp->url());
  ASSERT_GT(id, 0);
  HttpReply put = Http(port(), "PUT", "/api/v1/cameras/" + std::to_string(id) + "/calibration",
                       site["cameras"][0]["calibration"].dump());
  ASSERT_TRUE(put.status == 200 || put.status == 201) << put.body;

  WsClient ws(port(), "/api/v1/stream");
  ASSERT_TRUE(ws.connected());
  auto from_rtsp = [id](const json& m) {
    for (const json& t : m["targets"]) {
      for (const json& c : t["cameras"]) {
        if (c.get<std::int64_t>() == id) return true;
      }
    }
    return false;
  };
  ASSERT_TRUE(NextMessage(&ws, "positions", from_rtsp)) << server_->Log();

  rtsp->Kill();
  auto down = NextMessage(&ws, "camera", [](const json& m) {
    return m["state"] == "reconnecting" || m["state"] == "stalled";
  });
  ASSERT_TRUE(down) << server_->Log();
  EXPECT_FALSE((*down)["error"].get<std::string>().empty());

  ASSERT_TRUE(rtsp->Restart(&failure)) << failure;
  ASSERT_TRUE(NextMessage(&ws, "camera", [](const json& m) { return m["state"] == "streaming"; }))
      << server_->Log();
  EXPECT_TRUE(NextMessage(&ws, "positions", from_rtsp)) << "positions did not resume";
  EXPECT_GE(Status(id)["reconnects"].get<long>(), 1);
}

}  // namespace
}  // namespace campos::testing
