// Why streams fail: the classifier on FFmpeg 5.1's own texts (as OpenCV's FFmpeg backend makes
// FFmpeg log them on this machine), and each class from a real failure made on 127.0.0.1: a
// port with nothing listening (refused), the project's RTSP server asked for a path it does not
// serve (404) or without its credentials (401), a server that accepts and says nothing
// (timeout), a server killed mid-stream (closed), a file that is not a video (codec), and an
// address in a network namespace without routes (no route; it needs CAP_SYS_ADMIN and is skipped
// without it: an unroutable address on the host's own network does not fail deterministically,
// the test machines' networks answer or drop every address, and a drop is a timeout).
#include "server/live/ingest/stream_failure.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sched.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <set>
#include <sstream>
#include <thread>

#include "server/live/ingest/camera_capture.hpp"
#include "server/live/ingest/ffmpeg_log.hpp"
#include "server/live/ingest/frame_source.hpp"
#include "tests/support/loopback.hpp"
#include "tests/support/rtsp_fixture.hpp"
#include "tests/support/temp_dir.hpp"
#include "tests/support/wait_for.hpp"

namespace campos::server::ingest {
namespace {

using ::campos::testing::SilentServer;
using ::campos::testing::UnusedPort;
using ::testing::HasSubstr;

TEST(ClassifyFfmpegLineTest, FfmpegsOwnTexts) {
  struct Case {
    const char* line;
    StreamFailure failure;
  };
  // Texts as FFmpeg 5.1 logs them (the first five measured here through OpenCV 4.6, the others
  // from FFmpeg's sources: libavformat/network.c, rtsp.c, http.c, mov.c, utils' av_strerror).
  const Case cases[] = {
      {"Connection to tcp://127.0.0.1:1?timeout=0 failed: Connection refused",
       StreamFailure::kRefused},
      {"method DESCRIBE failed: 404 Not Found", StreamFailure::kNotFound},
      {"method DESCRIBE failed: 401 Unauthorized", StreamFailure::kUnauthorized},
      {"HTTP error 404 File not found", StreamFailure::kNotFound},
      {"HTTP error 401 Unauthorized", StreamFailure::kUnauthorized},
      {"HTTP error 403 Forbidden", StreamFailure::kUnauthorized},
      {"method DESCRIBE failed: 403 Forbidden", StreamFailure::kUnauthorized},
      {"Connection to tcp://10.0.0.7:554?timeout=0 failed: No route to host",
       StreamFailure::kNoRoute},
      {"Connection to tcp://10.0.0.7:554?timeout=0 failed: Network is unreachable",
       StreamFailure::kNoRoute},
      {"Failed to resolve hostname cam.invalid: Name or service not known",
       StreamFailure::kNoRoute},
      {"Connection to tcp://10.0.0.7:554?timeout=0 failed: Connection timed out",
       StreamFailure::kTimeout},
      {"moov atom not found", StreamFailure::kCodec},
      {"Could not find codec parameters for stream 0 (Video: h264, none): unspecified size",
       StreamFailure::kCodec},
      {"Invalid data found when processing input", StreamFailure::kCodec},
      {"non-existing PPS 0 referenced", StreamFailure::kCodec},
      {"error while decoding MB 12 34, bytestream -5", StreamFailure::kCodec},
      {"Connection reset by peer", StreamFailure::kClosed},
  };
  for (const Case& c : cases) {
    std::optional<StreamFailure> got = ClassifyFfmpegLine(c.line);
    ASSERT_TRUE(got.has_value()) << c.line;
    EXPECT_EQ(StreamFailureName(*got), std::string(StreamFailureName(c.failure))) << c.line;
  }
  // Lines that say nothing about a failure.
  for (const char* line :
       {"Format mov,mp4,m4a,3gp,3g2,mj2 detected only with low score of 1, misdetection possible!",
        "max delay reached. need to consume packet", "Starting connection attempt to 10.0.0.7"}) {
    EXPECT_FALSE(ClassifyFfmpegLine(line).has_value()) << line;
  }
  // A port that looks like a status does not make one.
  EXPECT_EQ(ClassifyFfmpegLine("Connection to tcp://h:404?timeout=0 failed: Connection refused"),
            StreamFailure::kRefused);
}

TEST(ClassifyStreamFailureTest, TheFirstLineThatNamesAClassDecides) {
  std::string cause;
  EXPECT_EQ(ClassifyStreamFailure({"max delay reached", "method DESCRIBE failed: 404 Not Found",
                                   "Connection refused"},
                                  0.1, 5, StreamFailure::kOther, &cause),
            StreamFailure::kNotFound);
  EXPECT_EQ(cause, "method DESCRIBE failed: 404 Not Found");
}

TEST(ClassifyStreamFailureTest, SilenceIsATimeoutOnlyWhenTheWholeTimeoutPassed) {
  std::string cause = "x";
  // OpenCV's interrupt callback ends FFmpeg's wait without a word.
  EXPECT_EQ(ClassifyStreamFailure({}, 5.01, 5, StreamFailure::kOther, &cause),
            StreamFailure::kTimeout);
  EXPECT_EQ(cause, "");
  EXPECT_EQ(ClassifyStreamFailure({}, 0.01, 5, StreamFailure::kClosed), StreamFailure::kClosed);
  EXPECT_EQ(ClassifyStreamFailure({"nothing to see"}, 1, 5, StreamFailure::kOther),
            StreamFailure::kOther);
}

TEST(StreamFailureTest, EveryClassHasANameAndAdvice) {
  std::set<std::string> names;
  for (StreamFailure f : kAllStreamFailures) {
    names.insert(StreamFailureName(f));
    EXPECT_GT(std::string(StreamFailureAdvice(f)).size(), 5u);
  }
  EXPECT_EQ(names, (std::set<std::string>{"refused", "no_route", "unauthorized", "not_found",
                                          "timeout", "codec", "closed", "other"}));
}

// --- real failures ------------------------------------------------------------------------

struct Opened {
  engine::Status status;
  StreamFailure failure = StreamFailure::kOther;
};

Opened OpenOnce(const std::string& url, double timeout_s = 5) {
  SourceOptions options;
  options.open_timeout_s = timeout_s;
  options.read_timeout_s = timeout_s;
  auto source = MakeFrameSourceForUrl(url, options);
  if (!source.ok()) return {source.status(), StreamFailure::kOther};
  engine::Status s = (*source)->Open();
  return {s, (*source)->failure()};
}

TEST(RealStreamFailureTest, NothingListeningIsRefused) {
  Opened o = OpenOnce("rtsp://127.0.0.1:" + std::to_string(UnusedPort()) + "/cam");
  ASSERT_FALSE(o.status.ok());
  EXPECT_EQ(o.status.code(), engine::StatusCode::kUnavailable);
  EXPECT_EQ(StreamFailureName(o.failure), std::string("refused"));
  EXPECT_THAT(o.status.message(), HasSubstr("connection refused"));
  EXPECT_THAT(o.status.message(), HasSubstr("(FFmpeg: Connection to tcp://127.0.0.1:"));
}

TEST(RealStreamFailureTest, AnUnknownPathIsNotFoundAndMissingCredentialsUnauthorized) {
  std::string failure;
  auto open = campos::testing::RtspServer::Start("test", "", &failure);
  ASSERT_NE(open, nullptr) << failure;
  Opened missing = OpenOnce("rtsp://127.0.0.1:" + std::to_string(open->port()) + "/nope");
  ASSERT_FALSE(missing.status.ok());
  EXPECT_EQ(StreamFailureName(missing.failure), std::string("not_found"));
  EXPECT_THAT(missing.status.message(), HasSubstr("404 Not Found"));

  auto guarded = campos::testing::RtspServer::Start("test", "", &failure, "admin:secret");
  ASSERT_NE(guarded, nullptr) << failure;
  const std::string port = std::to_string(guarded->port());
  for (const std::string& url :
       {"rtsp://127.0.0.1:" + port + "/test", "rtsp://admin:wrong@127.0.0.1:" + port + "/test"}) {
    Opened refused = OpenOnce(url);
    ASSERT_FALSE(refused.status.ok()) << url;
    EXPECT_EQ(StreamFailureName(refused.failure), std::string("unauthorized")) << url;
    EXPECT_THAT(refused.status.message(), HasSubstr("401 Unauthorized"));
    EXPECT_THAT(refused.status.message(), ::testing::Not(HasSubstr("wrong")));  // masked
  }
  EXPECT_TRUE(OpenOnce("rtsp://admin:secret@127.0.0.1:" + port + "/test").status.ok());
}

TEST(RealStreamFailureTest, AServerThatSaysNothingIsATimeout) {
  SilentServer silent;
  Opened o = OpenOnce("rtsp://127.0.0.1:" + std::to_string(silent.port()) + "/cam", 1);
  ASSERT_FALSE(o.status.ok());
  EXPECT_EQ(StreamFailureName(o.failure), std::string("timeout"));
  EXPECT_THAT(o.status.message(), HasSubstr("no answer within 1 s (timeout)"));
}

TEST(RealStreamFailureTest, NoNetworkRouteIsNoRoute) {
  // In a child in a network namespace of its own (no interface up, no route), a connection to
  // any address fails at once with ENETUNREACH, as on a host whose network is down.
  int fds[2];
  ASSERT_EQ(pipe(fds), 0);
  pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    close(fds[0]);
    if (unshare(CLONE_NEWNET) != 0) _exit(2);
    Opened o = OpenOnce("rtsp://10.0.0.7/cam");
    std::string out = std::string(StreamFailureName(o.failure)) + "\n" + o.status.message();
    ssize_t written = write(fds[1], out.data(), out.size());
    _exit(written == static_cast<ssize_t>(out.size()) ? 0 : 3);
  }
  close(fds[1]);
  std::string got;
  char buffer[512];
  for (ssize_t n; (n = read(fds[0], buffer, sizeof buffer)) > 0;) got.append(buffer, n);
  close(fds[0]);
  int status = 0;
  ASSERT_EQ(waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status));
  if (WEXITSTATUS(status) == 2) GTEST_SKIP() << "no network namespace here (needs CAP_SYS_ADMIN)";
  ASSERT_EQ(WEXITSTATUS(status), 0);
  std::size_t newline = got.find('\n');
  ASSERT_NE(newline, std::string::npos) << got;
  EXPECT_EQ(got.substr(0, newline), "no_route") << got;
  EXPECT_THAT(got, HasSubstr("Network is unreachable"));
}

TEST(RealStreamFailureTest, AKilledServerIsClosed) {
  std::string failure;
  auto server = campos::testing::RtspServer::Start("test", "", &failure);
  ASSERT_NE(server, nullptr) << failure;
  SourceOptions options;
  auto source = MakeFrameSourceForUrl(server->url(), options);
  ASSERT_TRUE(source.ok());
  ASSERT_TRUE((*source)->Open().ok());
  ASSERT_TRUE((*source)->Read().ok());
  server->Kill();
  engine::Result<Frame> read = (*source)->Read();
  for (int i = 0; i < 200 && read.ok(); ++i) read = (*source)->Read();  // frames buffered
  ASSERT_FALSE(read.ok());
  EXPECT_EQ(StreamFailureName((*source)->failure()), std::string("closed"))
      << read.status().message();
  EXPECT_THAT(read.status().message(), HasSubstr("lost rtsp://127.0.0.1:"));
}

TEST(RealStreamFailureTest, AFileThatIsNotAVideoIsCodec) {
  campos::testing::TempDir dir;
  std::string path = dir.File("noise.mp4");
  {
    std::ofstream out(path, std::ios::binary);
    std::mt19937 random(7);
    for (int i = 0; i < 100000; ++i) out.put(static_cast<char>(random() & 0xff));
  }
  Opened o = OpenOnce("file://" + path);
  ASSERT_FALSE(o.status.ok());
  EXPECT_EQ(StreamFailureName(o.failure), std::string("codec")) << o.status.message();
  EXPECT_THAT(o.status.message(), HasSubstr("moov atom not found"));
}

// A capture counts its failures by class, says the class of its error, and its lines (its own
// and FFmpeg's) are JSON naming the camera.
TEST(RealStreamFailureTest, ACaptureCountsByClassAndItsLinesNameTheCamera) {
  campos::testing::TempDir dir;
  std::string log_path = dir.File("log.jsonl");
  std::FILE* file = std::fopen(log_path.c_str(), "w");
  ASSERT_NE(file, nullptr);
  {
    Logger logger(LogLevel::kInfo, file);
    InstallFfmpegLog();
    SetFfmpegLogger(&logger);
    SetFfmpegRepeatWindow(3600);  // every repeat falls in it, however slow the machine
    CaptureOptions options;
    options.backoff_initial_s = 0.05;
    options.backoff_max_s = 0.1;
    CameraCapture capture("rtsp://127.0.0.1:" + std::to_string(UnusedPort()) + "/gate", options,
                          nullptr, nullptr, &logger, {}, LogCamera{42, "gate"});
    capture.Start();
    ASSERT_TRUE(campos::testing::WaitFor(
        [&] {
          return capture.Snapshot().failures[static_cast<std::size_t>(StreamFailure::kRefused)] >=
                 3;
        },
        std::chrono::seconds(60)));
    capture.Stop();
    CaptureSnapshot s = capture.Snapshot();
    ASSERT_TRUE(s.failure.has_value());
    EXPECT_EQ(*s.failure, StreamFailure::kRefused);
    EXPECT_THAT(s.last_error, HasSubstr("connection refused"));
    long total = 0;
    for (long n : s.failures) total += n;
    EXPECT_EQ(total, s.failures[static_cast<std::size_t>(StreamFailure::kRefused)]);
    EXPECT_EQ(total, s.reconnects);
    SetFfmpegLogger(nullptr);
  }
  std::fclose(file);
  std::ifstream in(log_path);
  std::string line;
  int ffmpeg_lines = 0;
  int reconnect_lines = 0;
  while (std::getline(in, line)) {
    nlohmann::json j = nlohmann::json::parse(line);  // throws (fails) on a line that is not JSON
    EXPECT_EQ(j["camera"], 42) << line;
    EXPECT_EQ(j["name"], "gate") << line;
    if (j["event"] == "ffmpeg") {
      ++ffmpeg_lines;
      EXPECT_EQ(j["level"], "error");
      EXPECT_EQ(j["component"], "tcp");
      EXPECT_THAT(j["message"].get<std::string>(), HasSubstr("Connection refused"));
    }
    if (j["event"] == "camera_reconnecting") {
      ++reconnect_lines;
      EXPECT_EQ(j["failure"], "refused");
    }
  }
  // Repeats of the same FFmpeg line within the window are written once.
  EXPECT_EQ(ffmpeg_lines, 1);
  EXPECT_GE(reconnect_lines, 3);
}

}  // namespace
}  // namespace campos::server::ingest
