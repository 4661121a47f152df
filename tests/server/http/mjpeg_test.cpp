// The live MJPEG (GET /api/v1/cameras/{id}/live.mjpeg) through the real transport: the real Api
// and HttpServer on a loopback port, read by a plain socket client that parses the multipart
// body itself. With a fake live view: the framing, JPEG parts that OpenCV decodes, the fps
// bounds, the token (header and ?token=), the byte rate per client, the client limit, a client
// that leaves, a deleted camera and the server's stop. With the real LiveService and a simulated
// camera: changing pictures, and one encoding shared by the clients that ask at the same tick.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <arpa/inet.h>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "api/api.hpp"
#include "api/live_view.hpp"
#include "server/http/http_server.hpp"
#include "server/live/live_service.hpp"
#include "server/log.hpp"
#include "tests/server/http/loopback_server.hpp"
#include "tests/support/fake_live_view.hpp"
#include "tests/support/http_client.hpp"
#include "tests/support/memory_camera_repository.hpp"
#include "tests/support/wait_for.hpp"

namespace campos::server {
namespace {

using ::campos::testing::WaitFor;
using ::testing::HasSubstr;
using Clock = std::chrono::steady_clock;

constexpr std::chrono::milliseconds kMjpegDeadline{30000};  // generous: the machine is shared

// A JPEG of `width` x `height`: noise (so that it does not compress away) and a grey level.
std::string TestJpeg(int width, int height, int seed) {
  cv::Mat image(height, width, CV_8UC3);
  cv::RNG rng(static_cast<std::uint64_t>(seed));
  rng.fill(image, cv::RNG::UNIFORM, 0, 255);
  std::vector<unsigned char> jpeg;
  cv::imencode(".jpg", image, jpeg, {cv::IMWRITE_JPEG_QUALITY, 90});
  return std::string(jpeg.begin(), jpeg.end());
}

// One MJPEG response read off a socket: the header, then its parts one by one.
class MjpegClient {
 public:
  struct Part {
    std::map<std::string, std::string> headers;  // names in lower case
    std::string body;
  };

  MjpegClient(int port, const std::string& target,
              const std::vector<std::pair<std::string, std::string>>& request_headers = {}) {
    fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_port = htons(static_cast<std::uint16_t>(port));
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (::connect(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
      ::close(fd_);
      fd_ = -1;
      return;
    }
    std::string request = "GET " + target + " HTTP/1.1\r\nHost: 127.0.0.1\r\n";
    for (const auto& [name, value] : request_headers) request += name + ": " + value + "\r\n";
    request += "\r\n";
    ::send(fd_, request.data(), request.size(), MSG_NOSIGNAL);
  }
  ~MjpegClient() { Close(); }

  void Close() {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }

  // The status line and headers. False when the connection ends first.
  bool ReadHeader() {
    std::size_t end = 0;
    while ((end = buffer_.find("\r\n\r\n")) == std::string::npos) {
      if (!Fill()) return false;
    }
    testing::HttpReply reply;
    bool parsed = testing::ParseResponseHead(buffer_.substr(0, end), &reply);
    buffer_.erase(0, end + 4);
    status = reply.status;
    headers = std::move(reply.headers);
    return parsed;
  }

  // A non-streamed answer's body (Content-Length framed).
  std::string ReadBody() {
    std::size_t length = std::stoul(headers["content-length"]);
    while (buffer_.size() < length && Fill()) {
    }
    return buffer_.substr(0, length);
  }

  // Expects the body's prologue: the first boundary line.
  bool ReadPrologue(const std::string& boundary) { return Expect("--" + boundary + "\r\n"); }

  // One part: its headers, Content-Length bytes, then the next boundary line. Nothing when the
  // connection ends first or the framing is wrong (`error` says how).
  std::optional<Part> ReadPart(const std::string& boundary) {
    Part part;
    std::size_t end = 0;
    while ((end = buffer_.find("\r\n\r\n")) == std::string::npos) {
      if (!Fill()) return std::nullopt;
    }
    std::string head = buffer_.substr(0, end + 2);
    buffer_.erase(0, end + 4);
    for (std::size_t pos = 0; pos < head.size();) {
      std::size_t next = head.find("\r\n", pos);
      std::string line = head.substr(pos, next - pos);
      std::size_t colon = line.find(':');
      if (colon == std::string::npos) {
        error = "a part's header line without a colon: " + line;
        return std::nullopt;
      }
      std::string name = line.substr(0, colon);
      for (char& c : name) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
      part.headers[name] = line.substr(line.find_first_not_of(' ', colon + 1));
      pos = next + 2;
    }
    if (part.headers.count("content-length") == 0) {
      error = "a part without Content-Length";
      return std::nullopt;
    }
    std::size_t length = std::stoul(part.headers["content-length"]);
    while (buffer_.size() < length) {
      if (!Fill()) return std::nullopt;
    }
    part.body = buffer_.substr(0, length);
    buffer_.erase(0, length);
    if (!Expect("\r\n--" + boundary + "\r\n")) return std::nullopt;
    return part;
  }

  // True when the server closes the connection (after whatever it still sends).
  bool WaitClosed() {
    while (Fill()) buffer_.clear();
    return closed_;
  }

  std::size_t bytes_read() const { return bytes_read_; }
  bool connected() const { return fd_ >= 0; }

  int status = 0;
  std::map<std::string, std::string> headers;
  std::string error;

 private:
  bool Expect(const std::string& text) {
    while (buffer_.size() < text.size()) {
      if (!Fill()) return false;
    }
    if (buffer_.compare(0, text.size(), text) != 0) {
      error = "expected '" + text + "', got '" + buffer_.substr(0, text.size()) + "'";
      return false;
    }
    buffer_.erase(0, text.size());
    return true;
  }

  bool Fill() {
    if (fd_ < 0) return false;
    pollfd p{fd_, POLLIN, 0};
    if (::poll(&p, 1, static_cast<int>(kMjpegDeadline.count())) <= 0) {
      error = "timed out";
      return false;
    }
    char chunk[16384];
    ssize_t n = ::recv(fd_, chunk, sizeof chunk, 0);
    if (n <= 0) {
      closed_ = true;
      return false;
    }
    buffer_.append(chunk, static_cast<std::size_t>(n));
    bytes_read_ += static_cast<std::size_t>(n);
    return true;
  }

  int fd_ = -1;
  std::string buffer_;
  std::size_t bytes_read_ = 0;
  bool closed_ = false;
};

const std::string kBoundary(api::kMjpegBoundary);

class MjpegServerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto cam = cameras_.Create({"door", "sim://demo?camera=cam1", true, "", {}});
    ASSERT_TRUE(cam.ok());
    camera_id_ = cam->id;
    api::CameraStatus status;
    status.id = camera_id_;
    status.state = api::CameraState::kStreaming;
    live_.SetStatus(status);
  }

  void Start(std::string token = "", HttpServerOptions options = {}) {
    api::ApiServices services;
    services.cameras = &cameras_;
    services.live = &live_;
    api_ =
        std::make_unique<api::Api>(services, api::ApiOptions::WithTokens({std::move(token), ""}));
    engine::Status started = server_.Start(
        options, [this](const api::Request& request) { return api_->Handle(request); }, &logger_);
    ASSERT_TRUE(started.ok()) << started.message();
  }

  void TearDown() override {
    if (server_.running()) {
      EXPECT_TRUE(server_.Stop());
    }
  }

  std::string Live(const std::string& query = "") const {
    return "/api/v1/cameras/" + std::to_string(camera_id_) + "/live.mjpeg" + query;
  }

  // A client whose 200 header and prologue have been read.
  std::unique_ptr<MjpegClient> Watch(const std::string& query = "?fps=10") {
    auto client = std::make_unique<MjpegClient>(server_->port(), Live(query));
    EXPECT_TRUE(client->ReadHeader()) << client->error;
    EXPECT_EQ(client->status, 200);
    EXPECT_TRUE(client->ReadPrologue(kBoundary)) << client->error;
    return client;
  }

  Logger logger_{LogLevel::kWarn};
  testing::MemoryCameraRepository cameras_;
  testing::FakeLiveView live_;
  std::int64_t camera_id_ = 0;
  std::unique_ptr<api::Api> api_;
  LoopbackServer server_;
};

TEST_F(MjpegServerTest, PartsAreJpegFramesInMultipartFraming) {
  live_.SetSnapshot(camera_id_, TestJpeg(320, 240, 1));
  live_.SetEveryLiveFrameNew(true);
  Start();
  MjpegClient client(server_->port(), Live("?fps=10&overlay=true"));
  ASSERT_TRUE(client.ReadHeader()) << client.error;
  EXPECT_EQ(client.status, 200);
  EXPECT_EQ(client.headers["content-type"], "multipart/x-mixed-replace; boundary=" + kBoundary);
  EXPECT_EQ(client.headers.count("content-length"), 0u);
  EXPECT_EQ(client.headers["cache-control"], "no-store");
  EXPECT_EQ(client.headers["connection"], "close");
  ASSERT_TRUE(client.ReadPrologue(kBoundary)) << client.error;
  for (int i = 0; i < 3; ++i) {
    std::optional<MjpegClient::Part> part = client.ReadPart(kBoundary);
    ASSERT_TRUE(part) << "part " << i << ": " << client.error;
    EXPECT_EQ(part->headers["content-type"], "image/jpeg");
    std::vector<unsigned char> bytes(part->body.begin(), part->body.end());
    cv::Mat image = cv::imdecode(bytes, cv::IMREAD_COLOR);
    ASSERT_FALSE(image.empty()) << "part " << i << " is not a JPEG";
    EXPECT_EQ(image.cols, 320);
    EXPECT_EQ(image.rows, 240);
  }
  EXPECT_EQ(live_.last_overlay(), true);
  // A part is counted when its write completes, which may come after the client has read it.
  EXPECT_TRUE(WaitFor([&] { return server_->Stats().mjpeg_parts_sent >= 3; }))
      << server_->Stats().mjpeg_parts_sent;
}

TEST_F(MjpegServerTest, TheSameFrameIsSentOnce) {
  live_.SetSnapshot(camera_id_, TestJpeg(64, 48, 1));
  Start();
  auto client = Watch("?fps=10");
  ASSERT_TRUE(client->ReadPart(kBoundary)) << client->error;
  // No new frame: the ticks go by and nothing is sent, until the camera has a new one.
  const int calls = live_.live_calls();
  ASSERT_TRUE(WaitFor([&] { return live_.live_calls() >= calls + 5; }));
  EXPECT_EQ(server_->Stats().mjpeg_parts_sent, 1);
  live_.SetSnapshot(camera_id_, TestJpeg(64, 48, 2));
  std::optional<MjpegClient::Part> second = client->ReadPart(kBoundary);
  ASSERT_TRUE(second) << client->error;
  EXPECT_EQ(second->body, TestJpeg(64, 48, 2));
}

TEST_F(MjpegServerTest, FpsOutOfRangeAndUnknownParametersAre400) {
  live_.SetSnapshot(camera_id_, TestJpeg(64, 48, 1));
  Start();
  for (std::string query :
       {"?fps=0", "?fps=10.5", "?fps=11", "?fps=-1", "?fps=abc", "?fps=", "?fps=5x", "?fps=nan"}) {
    testing::HttpReply r = testing::Http(server_->port(), "GET", Live(query));
    EXPECT_EQ(r.status, 400) << query;
    EXPECT_EQ(r.Header("content-type"), "application/problem+json") << query;
    EXPECT_EQ(r.Json()["field"], "fps") << query;
    EXPECT_THAT(r.Json()["detail"].get<std::string>(), HasSubstr("'fps'")) << query;
  }
  testing::HttpReply typo = testing::Http(server_->port(), "GET", Live("?fsp=2"));
  EXPECT_EQ(typo.status, 400);
  EXPECT_THAT(typo.Json()["detail"].get<std::string>(), HasSubstr("'fsp'"));
  testing::HttpReply overlay = testing::Http(server_->port(), "GET", Live("?overlay=maybe"));
  EXPECT_EQ(overlay.status, 400);
  EXPECT_EQ(overlay.Json()["field"], "overlay");
  testing::HttpReply unknown =
      testing::Http(server_->port(), "GET", "/api/v1/cameras/99/live.mjpeg");
  EXPECT_EQ(unknown.status, 404);
  EXPECT_EQ(server_->Stats().mjpeg_clients_total, 0);
  // The bounds themselves are taken.
  for (std::string query : {"?fps=0.1", "?fps=10", "?fps=2.5", ""}) {
    auto client = Watch(query);
    EXPECT_TRUE(client->ReadPart(kBoundary)) << query << ": " << client->error;
  }
}

TEST_F(MjpegServerTest, TheTokenIsNeededInTheHeaderOrTheQuery) {
  live_.SetSnapshot(camera_id_, TestJpeg(64, 48, 1));
  Start("s3cret");
  testing::HttpReply anonymous = testing::Http(server_->port(), "GET", Live());
  EXPECT_EQ(anonymous.status, 401);
  EXPECT_EQ(anonymous.Header("www-authenticate"), "Bearer realm=\"campos\"");
  EXPECT_THAT(anonymous.Json()["detail"].get<std::string>(), HasSubstr("?token="));
  EXPECT_EQ(testing::Http(server_->port(), "GET", Live("?token=nope")).status, 401);
  EXPECT_EQ(testing::Http(server_->port(), "GET", Live("?token=s3cre")).status, 401);
  EXPECT_EQ(
      testing::Http(server_->port(), "GET", Live(), "", {{"Authorization", "Bearer wrong"}}).status,
      401);
  EXPECT_EQ(server_->Stats().mjpeg_clients_total, 0);

  auto by_query = Watch("?token=s3cret&fps=2");
  EXPECT_TRUE(by_query->ReadPart(kBoundary)) << by_query->error;
  MjpegClient by_header(server_->port(), Live(), {{"Authorization", "Bearer s3cret"}});
  ASSERT_TRUE(by_header.ReadHeader());
  EXPECT_EQ(by_header.status, 200);
  // The token opens only this route by query: the snapshot still wants the header.
  EXPECT_EQ(
      testing::Http(server_->port(), "GET",
                    "/api/v1/cameras/" + std::to_string(camera_id_) + "/snapshot.jpg?token=s3cret")
          .status,
      401);
}

// A client wants 10 frames a second of a frame bigger than its byte rate allows: it gets frames
// skipped, and over the time it reads at most the rate's bytes (plus the bucket and one frame).
// Time only loosens the bound (a slow machine reads for longer, and may send more): it cannot
// make the test fail when the cap holds.
TEST_F(MjpegServerTest, TheByteRateCapsWhatAClientGets) {
  const std::string jpeg = TestJpeg(320, 240, 7);
  live_.SetSnapshot(camera_id_, jpeg);
  live_.SetEveryLiveFrameNew(true);
  HttpServerOptions options;
  const double rate = static_cast<double>(jpeg.size());  // one frame a second
  options.mjpeg_bytes_per_second = rate;
  Start("", options);
  const auto started = Clock::now();
  auto client = Watch("?fps=10");
  constexpr int kParts = 4;
  for (int i = 0; i < kParts; ++i) ASSERT_TRUE(client->ReadPart(kBoundary)) << client->error;
  const double seconds = std::chrono::duration<double>(Clock::now() - started).count();
  const double part_bytes = static_cast<double>(jpeg.size()) + 100;  // + the part's headers
  // What the bucket lets through by then: a second's worth to start with, the rate since, and
  // the part that took it into debt; the header and boundary lines on top.
  const double bound = rate * (seconds + 1) + part_bytes + 1024;
  EXPECT_LE(static_cast<double>(client->bytes_read()), bound) << "over " << seconds << " s";
  // At 10 a second it would have had 10 frames a second; it had one a second or so: ticks were
  // skipped, for this client.
  EXPECT_GT(server_->Stats().mjpeg_ticks_skipped, 0);

  // The cap is the client's own: another one, while the first is in debt, has its whole second.
  auto other = Watch("?fps=10");
  for (int i = 0; i < 2; ++i) ASSERT_TRUE(other->ReadPart(kBoundary)) << other->error;
}

TEST_F(MjpegServerTest, ClientsBeyondTheLimitGet503WithRetryAfter) {
  live_.SetSnapshot(camera_id_, TestJpeg(64, 48, 1));
  HttpServerOptions options;
  options.max_mjpeg_clients = 2;
  Start("", options);
  auto a = Watch();
  auto b = Watch();
  MjpegClient third(server_->port(), Live());
  ASSERT_TRUE(third.ReadHeader()) << third.error;
  EXPECT_EQ(third.status, 503);
  EXPECT_EQ(third.headers["retry-after"], "5");
  EXPECT_EQ(third.headers["content-type"], "application/problem+json");
  EXPECT_THAT(third.ReadBody(), HasSubstr("live views"));
  EXPECT_EQ(server_->Stats().mjpeg_refused, 1);
  // The others still stream; one leaves, and its place is free again.
  EXPECT_TRUE(a->ReadPart(kBoundary)) << a->error;
  a->Close();
  ASSERT_TRUE(WaitFor([&] { return server_->Stats().mjpeg_clients == 1; }));
  auto again = Watch();
  EXPECT_TRUE(again->ReadPart(kBoundary)) << again->error;
  EXPECT_TRUE(b->ReadPart(kBoundary)) << b->error;
}

// No frame to send, so no write fails: the pending read sees the client go.
TEST_F(MjpegServerTest, AClientThatLeavesIsNoticedAndFreed) {
  Start();  // the camera runs but has no frame
  auto client = Watch();
  ASSERT_TRUE(WaitFor([&] { return server_->Stats().mjpeg_clients == 1; }));
  const int calls = live_.live_calls();
  ASSERT_TRUE(WaitFor([&] { return live_.live_calls() > calls + 2; }));  // it ticks
  client->Close();
  ASSERT_TRUE(WaitFor([&] { return server_->Stats().mjpeg_clients == 0; }));
  // Freed: nobody asks for its frames any more.
  const int after = live_.live_calls();
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_LE(live_.live_calls(), after + 1);
  EXPECT_EQ(server_->Stats().mjpeg_parts_sent, 0);
}

// A camera restarting after a change is not running for a moment: its stream waits for it.
TEST_F(MjpegServerTest, ARestartingCameraKeepsItsStreamAndADeletedOneEndsIt) {
  live_.SetSnapshot(camera_id_, TestJpeg(64, 48, 1));
  Start();
  auto client = Watch();
  ASSERT_TRUE(client->ReadPart(kBoundary)) << client->error;
  live_.Remove(camera_id_);
  const int calls = live_.live_calls();
  ASSERT_TRUE(WaitFor([&] { return live_.live_calls() > calls + 2; }));
  api::CameraStatus status;
  status.id = camera_id_;
  live_.SetStatus(status);
  live_.SetSnapshot(camera_id_, TestJpeg(64, 48, 3));
  std::optional<MjpegClient::Part> after = client->ReadPart(kBoundary);
  ASSERT_TRUE(after) << client->error;
  EXPECT_EQ(after->body, TestJpeg(64, 48, 3));

  live_.Remove(camera_id_);
  ASSERT_TRUE(cameras_.Delete(camera_id_).ok());
  EXPECT_TRUE(client->WaitClosed());
  ASSERT_TRUE(WaitFor([&] { return server_->Stats().mjpeg_clients == 0; }));
}

// The stop ends open streams itself: with a grace far longer than the test's wait, Run returns
// only because they ended.
TEST_F(MjpegServerTest, StopEndsOpenStreams) {
  live_.SetSnapshot(camera_id_, TestJpeg(64, 48, 1));
  HttpServerOptions options;
  options.shutdown_grace = std::chrono::hours(1);
  Start("", options);
  auto a = Watch();
  auto b = Watch("?fps=0.1");  // between two ticks for ten seconds
  ASSERT_TRUE(a->ReadPart(kBoundary)) << a->error;
  ASSERT_TRUE(server_.Stop());
  EXPECT_TRUE(a->WaitClosed());
  EXPECT_TRUE(b->WaitClosed());
  EXPECT_EQ(server_->Stats().mjpeg_clients, 0);
  server_.Reset();
}

// ---- With the real live service and a simulated camera ----

TEST(MjpegLiveServiceTest, ClientsSeeChangingPicturesEncodedOncePerFrame) {
  Logger logger(LogLevel::kWarn);
  testing::MemoryCameraRepository cameras;
  auto cam = cameras.Create({"door", "sim://demo?camera=cam1", true, "", {}});
  ASSERT_TRUE(cam.ok());
  LiveServiceOptions live_options;
  live_options.workers = 2;
  LiveService live(live_options, &cameras, nullptr, LiveSinks{}, &logger);
  live.Start();
  ASSERT_TRUE(WaitFor([&] { return live.SnapshotJpeg(cam->id, false).ok(); }));

  api::ApiServices services;
  services.cameras = &cameras;
  services.live = &live;
  api::Api api(services, api::ApiOptions{});
  LoopbackServer server;
  engine::Status started = server.Start(
      {}, [&api](const api::Request& request) { return api.Handle(request); }, &logger);
  ASSERT_TRUE(started.ok()) << started.message();

  const std::string target =
      "/api/v1/cameras/" + std::to_string(cam->id) + "/live.mjpeg?fps=10&overlay=true";
  MjpegClient a(server->port(), target);
  MjpegClient b(server->port(), target);
  std::vector<std::string> frames;
  for (MjpegClient* c : {&a, &b}) {
    ASSERT_TRUE(c->ReadHeader()) << c->error;
    ASSERT_EQ(c->status, 200);
    ASSERT_TRUE(c->ReadPrologue(kBoundary)) << c->error;
  }
  const std::int64_t encodes_before = live.live_jpeg_encodes();
  const std::int64_t sent_before = server->Stats().mjpeg_parts_sent;
  for (int i = 0; i < 6; ++i) {
    for (MjpegClient* c : {&a, &b}) {
      std::optional<MjpegClient::Part> part = c->ReadPart(kBoundary);
      ASSERT_TRUE(part) << c->error;
      if (c == &a) frames.push_back(part->body);
    }
  }
  const std::int64_t encodes = live.live_jpeg_encodes() - encodes_before;
  const std::int64_t sent = server->Stats().mjpeg_parts_sent - sent_before;
  // Two clients at one rate ask at the same ticks: a frame they both got was encoded once.
  EXPECT_LT(encodes, sent) << encodes << " encodings for " << sent << " parts";

  std::vector<unsigned char> bytes(frames.back().begin(), frames.back().end());
  cv::Mat image = cv::imdecode(bytes, cv::IMREAD_COLOR);
  ASSERT_FALSE(image.empty());
  auto status = live.Status(cam->id);
  ASSERT_TRUE(status.ok());
  EXPECT_EQ(image.cols, status->width);
  EXPECT_EQ(image.rows, status->height);
  // Each part a newer frame than the one before (the simulated people walk).
  for (std::size_t i = 1; i < frames.size(); ++i) EXPECT_NE(frames[i], frames[i - 1]) << i;

  ASSERT_TRUE(server.Stop());
  EXPECT_TRUE(a.WaitClosed());
  server.Reset();
  live.Stop();
}

}  // namespace
}  // namespace campos::server
