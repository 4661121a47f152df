// FFmpeg's log through ours: av_log called as FFmpeg calls it (with a context of its own
// AVClass), and what our log file then holds: one JSON object a line, FFmpeg's levels mapped,
// the thread's camera, repeats left out and counted, lines split over calls joined, passwords
// masked (and a thread's secret scrubbed); and what a FfmpegLineCapture keeps for explaining a
// failure.
#include "server/live/ingest/ffmpeg_log.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <thread>

#include "tests/support/temp_dir.hpp"

extern "C" {
#include <libavutil/log.h>
#include <libavutil/version.h>
}

namespace campos::server::ingest {
namespace {

using nlohmann::json;
using ::testing::ElementsAre;

// An FFmpeg "context": a struct whose first member points at its AVClass, as av_log expects.
struct FakeContext {
  const AVClass* av_class;
};
AVClass MakeTcpClass() {
  AVClass cls{};  // every other member zero, as FFmpeg's own static classes leave them
  cls.class_name = "tcp";
  cls.item_name = av_default_item_name;
  cls.version = LIBAVUTIL_VERSION_INT;
  return cls;
}
const AVClass kTcpClass = MakeTcpClass();
FakeContext tcp_context{&kTcpClass};

class FfmpegLogTest : public ::testing::Test {
 protected:
  void SetUp() override {
    path_ = dir_.File("log.jsonl");
    file_ = std::fopen(path_.c_str(), "w");
    ASSERT_NE(file_, nullptr);
    logger_ = std::make_unique<Logger>(LogLevel::kDebug, file_);
    InstallFfmpegLog();
    SetFfmpegLogger(logger_.get());
    SetFfmpegRepeatWindow(3600);
  }
  void TearDown() override {
    SetFfmpegLogger(nullptr);
    logger_.reset();
    std::fclose(file_);
  }
  // Every line written so far, parsed (a line that is not JSON fails the test).
  std::vector<json> Lines() {
    std::fflush(file_);
    std::ifstream in(path_);
    std::vector<json> lines;
    std::string line;
    while (std::getline(in, line)) {
      json j = json::parse(line, nullptr, false);
      EXPECT_FALSE(j.is_discarded()) << "not JSON: " << line;
      if (!j.is_discarded()) lines.push_back(j);
    }
    return lines;
  }

  campos::testing::TempDir dir_;
  std::string path_;
  std::FILE* file_ = nullptr;
  std::unique_ptr<Logger> logger_;
};

TEST_F(FfmpegLogTest, ALineIsJsonWithItsLevelComponentAndCamera) {
  {
    LogCamera camera{7, "gate"};
    ScopedLogCamera scope(camera);
    av_log(&tcp_context, AV_LOG_ERROR, "Connection to tcp://%s:%d?timeout=0 failed: %s\n",
           "127.0.0.1", 1, "Connection refused");
  }
  av_log(nullptr, AV_LOG_WARNING, "a warning of nobody's\n");
  av_log(nullptr, AV_LOG_INFO, "an info line\n");
  av_log(nullptr, AV_LOG_VERBOSE, "verbose: dropped\n");
  av_log(nullptr, AV_LOG_DEBUG, "debug: dropped\n");
  std::vector<json> lines = Lines();
  ASSERT_EQ(lines.size(), 3u);
  EXPECT_EQ(lines[0]["event"], "ffmpeg");
  EXPECT_EQ(lines[0]["level"], "error");
  EXPECT_EQ(lines[0]["component"], "tcp");
  EXPECT_EQ(lines[0]["message"],
            "Connection to tcp://127.0.0.1:1?timeout=0 failed: Connection refused");
  EXPECT_EQ(lines[0]["camera"], 7);
  EXPECT_EQ(lines[0]["name"], "gate");
  EXPECT_EQ(lines[1]["level"], "warn");
  EXPECT_FALSE(lines[1].contains("camera"));  // no camera on this thread any more
  EXPECT_EQ(lines[2]["level"], "debug");
  EXPECT_EQ(lines[2]["message"], "an info line");
}

TEST_F(FfmpegLogTest, OurLevelFiltersFfmpegs) {
  logger_ = std::make_unique<Logger>(LogLevel::kWarn, file_);
  SetFfmpegLogger(logger_.get());
  av_log(nullptr, AV_LOG_INFO, "info: below warn\n");
  av_log(nullptr, AV_LOG_WARNING, "warning: written\n");
  std::vector<json> lines = Lines();
  ASSERT_EQ(lines.size(), 1u);
  EXPECT_EQ(lines[0]["message"], "warning: written");
}

TEST_F(FfmpegLogTest, RepeatsAreLeftOutAndCountedOnTheNextLineWritten) {
  for (int i = 0; i < 5; ++i) av_log(&tcp_context, AV_LOG_WARNING, "RTP: missed %d packets\n", i);
  av_log(&tcp_context, AV_LOG_WARNING, "another line\n");
  ASSERT_EQ(Lines().size(), 2u);
  SetFfmpegRepeatWindow(0);  // the window is over: the next one is written, with the count
  av_log(&tcp_context, AV_LOG_WARNING, "RTP: missed %d packets\n", 99);
  std::vector<json> lines = Lines();
  ASSERT_EQ(lines.size(), 3u);
  EXPECT_EQ(lines[0]["message"], "RTP: missed 0 packets");
  EXPECT_FALSE(lines[0].contains("repeated"));
  EXPECT_EQ(lines[2]["message"], "RTP: missed 99 packets");
  EXPECT_EQ(lines[2]["repeated"], 4);
}

TEST_F(FfmpegLogTest, RepeatsAreCountedByThread) {
  av_log(nullptr, AV_LOG_WARNING, "same words\n");
  std::thread([] { av_log(nullptr, AV_LOG_WARNING, "same words\n"); }).join();
  EXPECT_EQ(Lines().size(), 2u);
}

TEST_F(FfmpegLogTest, ALineBuiltFromPiecesIsOneLine) {
  av_log(nullptr, AV_LOG_WARNING, "first piece, ");
  av_log(nullptr, AV_LOG_WARNING, "second piece");
  av_log(nullptr, AV_LOG_WARNING, "\n");
  std::vector<json> lines = Lines();
  ASSERT_EQ(lines.size(), 1u);
  EXPECT_EQ(lines[0]["message"], "first piece, second piece");
}

TEST_F(FfmpegLogTest, PasswordsAreMasked) {
  av_log(nullptr, AV_LOG_ERROR, "Opening 'rtsp://admin:hunter2@10.0.0.7/s' failed\n");
  std::vector<json> lines = Lines();
  ASSERT_EQ(lines.size(), 1u);
  EXPECT_EQ(lines[0]["message"], "Opening 'rtsp://admin:***@10.0.0.7/s' failed");
}

TEST_F(FfmpegLogTest, OnAThreadWithASecretItsPasswordIsScrubbedWrittenAndCaptured) {
  FfmpegLineCapture capture;
  {
    ScopedFfmpegSecret secret("rtsp://admin:hunter%402@10.0.0.7/s");
    av_log(&tcp_context, AV_LOG_ERROR, "auth with '%s' refused\n", "hunter@2");
    av_log(&tcp_context, AV_LOG_ERROR, "Opening 'rtsp://admin:hunter%%402@10.0.0.7' failed\n");
  }
  av_log(&tcp_context, AV_LOG_ERROR, "after: hunter@2\n");  // no secret on this thread now
  EXPECT_THAT(capture.lines(),
              ElementsAre("auth with '***' refused", "Opening 'rtsp://admin:***@10.0.0.7' failed",
                          "after: hunter@2"));
  std::vector<json> lines = Lines();
  ASSERT_EQ(lines.size(), 3u);
  EXPECT_EQ(lines[0]["message"], "auth with '***' refused");
  EXPECT_EQ(lines[1]["message"], "Opening 'rtsp://admin:***@10.0.0.7' failed");
}

TEST_F(FfmpegLogTest, ACaptureKeepsWarningsAndErrorsWhateverOurLevel) {
  logger_ = std::make_unique<Logger>(LogLevel::kError, file_);
  SetFfmpegLogger(logger_.get());
  FfmpegLineCapture capture;
  av_log(nullptr, AV_LOG_INFO, "info: not kept\n");
  av_log(nullptr, AV_LOG_WARNING, "HTTP error %d %s\n", 404, "Not Found");
  {
    FfmpegLineCapture inner;  // the innermost takes the lines
    av_log(nullptr, AV_LOG_ERROR, "inner\n");
    EXPECT_THAT(inner.lines(), ElementsAre("inner"));
  }
  av_log(nullptr, AV_LOG_ERROR, "method DESCRIBE failed: 401 Unauthorized\n");
  EXPECT_THAT(capture.lines(),
              ElementsAre("HTTP error 404 Not Found", "method DESCRIBE failed: 401 Unauthorized"));
  // Written: the errors only (the warning is below this logger's level).
  EXPECT_EQ(Lines().size(), 2u);
}

TEST_F(FfmpegLogTest, WithoutALoggerACaptureStillGetsTheLines) {
  SetFfmpegLogger(nullptr);  // FFmpeg's own printing (at the level OpenCV sets) comes back
  av_log_set_level(AV_LOG_QUIET);
  FfmpegLineCapture capture;
  av_log(nullptr, AV_LOG_ERROR, "Connection refused\n");
  EXPECT_THAT(capture.lines(), ElementsAre("Connection refused"));
  EXPECT_TRUE(Lines().empty());
}

}  // namespace
}  // namespace campos::server::ingest
