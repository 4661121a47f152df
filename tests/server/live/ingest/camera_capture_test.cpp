#include "server/live/ingest/camera_capture.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <atomic>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <thread>

#include "engine/thread_annotations.hpp"
#include "tests/server/live/ingest/test_video.hpp"
#include "tests/support/temp_dir.hpp"
#include "tests/support/wait_for.hpp"

namespace campos::server::ingest {
namespace {

using api::CameraState;
using ::testing::HasSubstr;
using ::testing::Not;
using Clock = std::chrono::steady_clock;

using ::campos::testing::WaitFor;

// What the fake sources do, shared with the test. Thread-safe.
struct Script {
  Mutex mutex;
  CondVar changed;
  std::vector<bool> open_fails GUARDED_BY(mutex);  // open i fails when open_fails[i]
  bool always_fail_open GUARDED_BY(mutex) = false;
  int frames_left GUARDED_BY(mutex) = -1;   // frames before a read fails; -1: no failure
  int block_after GUARDED_BY(mutex) = -1;   // frames before reads block; -1: never
  bool released GUARDED_BY(mutex) = false;  // a blocked read returns
  int opens GUARDED_BY(mutex) = 0;
  int blocked_reads GUARDED_BY(mutex) = 0;

  void Release() {
    MutexLock lock(&mutex);
    released = true;
    changed.NotifyAll();
  }
};

class FakeSource final : public FrameSource {
 public:
  FakeSource(std::shared_ptr<Script> script, std::string url)
      : script_(std::move(script)), url_(std::move(url)) {}

  engine::Status Open() override {
    MutexLock lock(&script_->mutex);
    auto i = static_cast<std::size_t>(script_->opens++);
    if (script_->always_fail_open || (i < script_->open_fails.size() && script_->open_fails[i])) {
      return engine::Unavailable("connection refused (fake)");
    }
    return engine::Status::Ok();
  }

  engine::Result<Frame> Read() override {
    {
      MutexLock lock(&script_->mutex);
      if (script_->block_after == 0) {
        // A frozen stream: nothing until released, or a "read timeout" of 20 s.
        script_->block_after = -1;
        ++script_->blocked_reads;
        const auto deadline = Clock::now() + std::chrono::seconds(20);
        while (!script_->released && script_->changed.WaitUntil(lock, deadline)) {
        }
        return engine::Unavailable("read timed out (fake)");
      }
      if (script_->block_after > 0) --script_->block_after;
      if (script_->frames_left == 0) {
        script_->frames_left = -1;
        return engine::Unavailable("connection reset (fake)");
      }
      if (script_->frames_left > 0) --script_->frames_left;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
    Frame frame;
    frame.image = cv::Mat(8, 16, CV_8UC3, cv::Scalar::all(7));
    frame.capture_unix_s =
        std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
    frame.captured = Clock::now();
    return frame;
  }

  void Close() override {}
  std::string Describe() const override { return MaskCredentials(url_); }

 private:
  std::shared_ptr<Script> script_;
  std::string url_;
};

SourceFactory FakeFactory(std::shared_ptr<Script> script) {
  return [script](const std::string& url,
                  const SourceOptions&) -> engine::Result<std::unique_ptr<FrameSource>> {
    return std::unique_ptr<FrameSource>(std::make_unique<FakeSource>(script, url));
  };
}

// Records what the sinks see. Thread-safe.
class Recorder {
 public:
  CameraCapture::FrameSink FrameSink() {
    return [this](Frame&& frame) {
      MutexLock lock(&mutex_);
      seqs_.push_back(frame.seq);
    };
  }
  CameraCapture::StateSink StateSink() {
    return [this](CameraState state, const std::string& error) {
      MutexLock lock(&mutex_);
      states_.push_back(state);
      errors_.push_back(error);
    };
  }
  std::vector<CameraState> states() const {
    MutexLock lock(&mutex_);
    return states_;
  }
  std::vector<std::string> errors() const {
    MutexLock lock(&mutex_);
    return errors_;
  }
  std::vector<long> seqs() const {
    MutexLock lock(&mutex_);
    return seqs_;
  }

 private:
  mutable Mutex mutex_;
  std::vector<CameraState> states_ GUARDED_BY(mutex_);
  std::vector<std::string> errors_ GUARDED_BY(mutex_);
  std::vector<long> seqs_ GUARDED_BY(mutex_);
};

CaptureOptions FastOptions() {
  CaptureOptions options;
  options.backoff_initial_s = 0.01;
  options.backoff_max_s = 0.04;
  options.stall_timeout_s = 5;
  return options;
}

TEST(CaptureOptionsTest, IsValidNamesTheField) {
  std::string error;
  EXPECT_TRUE(CaptureOptions{}.IsValid(&error));
  CaptureOptions options;
  options.backoff_max_s = 0.1;
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_THAT(error, HasSubstr("backoff_max_s"));
  options = {};
  options.stall_timeout_s = -1;
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_THAT(error, HasSubstr("stall_timeout_s"));
  options = {};
  options.source.open_timeout_s = 0;
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_THAT(error, HasSubstr("source.open_timeout_s"));
}

TEST(CameraCaptureTest, BacksOffDoublingToTheMaximumThenStreams) {
  auto script = std::make_shared<Script>();
  {
    MutexLock lock(&script->mutex);
    script->open_fails = {true, true, true, true};
  }
  Recorder recorder;
  CameraCapture capture("rtsp://cam/fake", FastOptions(), recorder.FrameSink(),
                        recorder.StateSink(), nullptr, FakeFactory(script));
  capture.Start();
  ASSERT_TRUE(WaitFor([&] { return capture.Snapshot().frames_in >= 5; }));
  CaptureSnapshot s = capture.Snapshot();
  EXPECT_EQ(s.state, CameraState::kStreaming);
  EXPECT_EQ(s.reconnects, 4);
  EXPECT_EQ(s.width, 16);
  EXPECT_EQ(s.height, 8);
  EXPECT_GT(s.last_frame_ms, 0);
  EXPECT_THAT(s.last_error, HasSubstr("connection refused (fake)"));
  capture.Stop();

  std::vector<CameraState> states = recorder.states();
  std::vector<std::string> errors = recorder.errors();
  // The waits double from 0.01 s and stop at the 0.04 s maximum; the fourth failure repeats the
  // third's error word for word, so the sink is not called again (nothing changed).
  std::vector<CameraState> expected = {CameraState::kConnecting, CameraState::kReconnecting,
                                       CameraState::kReconnecting, CameraState::kReconnecting,
                                       CameraState::kStreaming};
  EXPECT_EQ(states, expected);
  std::vector<std::string> expected_errors = {"", "connection refused (fake); next try in 0.01 s",
                                              "connection refused (fake); next try in 0.02 s",
                                              "connection refused (fake); next try in 0.04 s", ""};
  EXPECT_EQ(errors, expected_errors);
  MutexLock lock(&script->mutex);
  EXPECT_EQ(script->opens, 5);
}

TEST(CameraCaptureTest, AFrameResetsTheBackoffAndSeqCountsAcrossReconnects) {
  auto script = std::make_shared<Script>();
  // Two failed opens, three frames, a dropped connection, one more failed open, then frames.
  {
    MutexLock lock(&script->mutex);
    script->open_fails = {true, true, false, true};
    script->frames_left = 3;
  }
  Recorder recorder;
  CameraCapture capture("rtsp://cam/fake", FastOptions(), recorder.FrameSink(),
                        recorder.StateSink(), nullptr, FakeFactory(script));
  capture.Start();
  ASSERT_TRUE(WaitFor(
      [&] { return capture.Snapshot().reconnects >= 4 && capture.Snapshot().frames_in >= 10; }));
  capture.Stop();
  std::vector<std::string> errors = recorder.errors();
  std::vector<std::string> retries;
  for (const std::string& e : errors) {
    if (!e.empty()) retries.push_back(e);
  }
  ASSERT_GE(retries.size(), 4u);
  EXPECT_EQ(retries[0], "connection refused (fake); next try in 0.01 s");
  EXPECT_EQ(retries[1], "connection refused (fake); next try in 0.02 s");
  // Frames came in between: back to the shortest wait.
  EXPECT_EQ(retries[2], "connection reset (fake); next try in 0.01 s");
  EXPECT_EQ(retries[3], "connection refused (fake); next try in 0.02 s");
  std::vector<long> seqs = recorder.seqs();
  for (std::size_t i = 0; i < seqs.size(); ++i) EXPECT_EQ(seqs[i], static_cast<long>(i));
}

TEST(CameraCaptureTest, AStallIsReportedThenTheSourceIsReopened) {
  auto script = std::make_shared<Script>();
  {
    MutexLock lock(&script->mutex);
    script->block_after = 3;
  }
  Recorder recorder;
  CaptureOptions options = FastOptions();
  options.stall_timeout_s = 0.2;
  CameraCapture capture("rtsp://cam/fake", options, recorder.FrameSink(), recorder.StateSink(),
                        nullptr, FakeFactory(script));
  capture.Start();
  ASSERT_TRUE(WaitFor([&] { return capture.Snapshot().state == CameraState::kStalled; }))
      << "state " << static_cast<int>(capture.Snapshot().state);
  CaptureSnapshot stalled = capture.Snapshot();
  EXPECT_EQ(stalled.frames_in, 3);
  EXPECT_EQ(stalled.last_error, "no frame for 0.2 s");
  EXPECT_EQ(stalled.reconnects, 0);
  EXPECT_EQ(stalled.failure, StreamFailure::kTimeout);  // a stall is a timeout, counted once
  EXPECT_EQ(stalled.failures[static_cast<std::size_t>(StreamFailure::kTimeout)], 0);
  script->Release();  // the frozen read times out
  ASSERT_TRUE(WaitFor([&] { return capture.Snapshot().frames_in >= 10; }));
  CaptureSnapshot resumed = capture.Snapshot();
  EXPECT_EQ(resumed.state, CameraState::kStreaming);
  EXPECT_EQ(resumed.reconnects, 1);
  EXPECT_EQ(resumed.failures[static_cast<std::size_t>(StreamFailure::kTimeout)], 1);
  capture.Stop();

  std::vector<CameraState> states = recorder.states();
  std::vector<std::string> errors = recorder.errors();
  std::vector<CameraState> expected = {CameraState::kConnecting, CameraState::kStreaming,
                                       CameraState::kStalled, CameraState::kReconnecting,
                                       CameraState::kStreaming};
  EXPECT_EQ(states, expected);
  ASSERT_EQ(errors.size(), expected.size());
  EXPECT_EQ(errors[3], "stalled: no frame for 0.2 s (read timed out (fake)); next try in 0.01 s");
  MutexLock lock(&script->mutex);
  EXPECT_EQ(script->opens, 2);
}

TEST(CameraCaptureTest, StopReturnsDuringABackoffWait) {
  auto script = std::make_shared<Script>();
  {
    MutexLock lock(&script->mutex);
    script->always_fail_open = true;
  }
  CaptureOptions options;
  options.backoff_initial_s = 600;  // a wait that Stop must cut short
  options.backoff_max_s = 600;
  CameraCapture capture("rtsp://cam/fake", options, nullptr, nullptr, nullptr, FakeFactory(script));
  capture.Start();
  ASSERT_TRUE(WaitFor([&] { return capture.Snapshot().state == CameraState::kReconnecting; }));
  capture.Stop();  // would hang for 10 minutes if the wait were not interrupted
  capture.Stop();  // idempotent
  EXPECT_EQ(capture.Snapshot().reconnects, 1);
}

TEST(CameraCaptureTest, AnUnparsableUrlFailsForGood) {
  Recorder recorder;
  CameraCapture capture("ftp://cam/stream", FastOptions(), recorder.FrameSink(),
                        recorder.StateSink(), nullptr);
  capture.Start();
  ASSERT_TRUE(WaitFor([&] { return capture.Snapshot().state == CameraState::kFailed; }));
  EXPECT_THAT(capture.Snapshot().last_error, HasSubstr("not a supported source"));
  EXPECT_EQ(capture.Snapshot().reconnects, 0);
  capture.Stop();
  EXPECT_EQ(recorder.states().back(), CameraState::kFailed);
}

TEST(CameraCaptureTest, AFileThatEndsFailsWithItsFrameCount) {
  campos::testing::TempDir dir;
  std::string path = dir.File("clip.avi");
  ASSERT_TRUE(testing::WriteTestVideo(path, 12, 25));
  Recorder recorder;
  CameraCapture capture("file://" + path + "?pace=fast", FastOptions(), recorder.FrameSink(),
                        recorder.StateSink(), nullptr);
  capture.Start();
  ASSERT_TRUE(WaitFor([&] { return capture.Snapshot().state == CameraState::kFailed; }));
  CaptureSnapshot s = capture.Snapshot();
  EXPECT_EQ(s.last_error, "end of file after 12 frames");
  EXPECT_EQ(s.frames_in, 12);
  EXPECT_EQ(s.width, 64);
  capture.Stop();
  std::vector<long> seqs = recorder.seqs();
  ASSERT_EQ(seqs.size(), 12u);
  EXPECT_EQ(seqs.back(), 11);
}

TEST(CameraCaptureTest, AMissingV4l2DeviceReconnectsWhileAnotherCameraStreams) {
  std::string log_path;
  campos::testing::TempDir dir;
  log_path = dir.File("log.jsonl");
  std::FILE* log_file = std::fopen(log_path.c_str(), "w");
  ASSERT_NE(log_file, nullptr);
  {
    Logger logger(LogLevel::kInfo, log_file);
    CaptureOptions options = FastOptions();
    options.backoff_initial_s = 0.05;
    options.backoff_max_s = 0.2;
    CameraCapture missing("/dev/video987", options, nullptr, nullptr, &logger);
    CameraCapture sim("sim://demo?cameras=2&targets=2&camera=cam2", options, nullptr, nullptr,
                      &logger);
    missing.Start();
    sim.Start();
    ASSERT_TRUE(WaitFor([&] { return missing.Snapshot().reconnects >= 3; }));
    ASSERT_TRUE(WaitFor([&] { return sim.Snapshot().frames_in >= 5; }, std::chrono::seconds(60)));
    CaptureSnapshot m = missing.Snapshot();
    EXPECT_EQ(m.state, CameraState::kReconnecting);
    EXPECT_THAT(m.last_error, HasSubstr("/dev/video987: no such V4L2 device; next try in"));
    EXPECT_EQ(m.frames_in, 0);
    CaptureSnapshot s = sim.Snapshot();
    EXPECT_EQ(s.state, CameraState::kStreaming);
    EXPECT_EQ(s.width, 768);
    EXPECT_EQ(s.height, 576);
    EXPECT_EQ(s.reconnects, 0);
    EXPECT_GT(s.fps_in, 0);
    missing.Stop();
    sim.Stop();
  }
  std::fclose(log_file);
  std::ifstream in(log_path);
  std::stringstream text;
  text << in.rdbuf();
  EXPECT_THAT(text.str(), HasSubstr("\"event\":\"camera_reconnecting\""));
  EXPECT_THAT(text.str(), HasSubstr("no such V4L2 device"));
  EXPECT_THAT(text.str(), HasSubstr("\"event\":\"camera_streaming\""));
}

TEST(CameraCaptureTest, LogsAndErrorsNeverShowThePassword) {
  auto script = std::make_shared<Script>();
  {
    MutexLock lock(&script->mutex);
    script->open_fails = {true};
  }
  campos::testing::TempDir dir;
  std::string log_path = dir.File("log.jsonl");
  std::FILE* log_file = std::fopen(log_path.c_str(), "w");
  ASSERT_NE(log_file, nullptr);
  {
    Logger logger(LogLevel::kDebug, log_file);
    CameraCapture capture("rtsp://admin:s3cret@cam/fake", FastOptions(), nullptr, nullptr, &logger,
                          FakeFactory(script));
    capture.Start();
    ASSERT_TRUE(WaitFor([&] { return capture.Snapshot().frames_in >= 1; }));
    capture.Stop();
  }
  std::fclose(log_file);
  std::ifstream in(log_path);
  std::stringstream text;
  text << in.rdbuf();
  EXPECT_THAT(text.str(), HasSubstr("rtsp://admin:***@cam/fake"));
  EXPECT_THAT(text.str(), Not(HasSubstr("s3cret")));
}

// A source whose failures repeat its URL as given and its password decoded, as FFmpeg's and
// OpenCV's messages may.
class EchoingSource final : public FrameSource {
 public:
  explicit EchoingSource(std::string url) : url_(std::move(url)) {}
  engine::Status Open() override {
    return engine::Unavailable("cannot open " + url_ + ": 401 for password 'p@ss:w0rd'");
  }
  engine::Result<Frame> Read() override { return engine::Unavailable("not open"); }
  void Close() override {}
  std::string Describe() const override { return url_; }

 private:
  std::string url_;
};

TEST(CameraCaptureTest, ErrorsThatEchoTheUrlAreScrubbedInTheSinkTheSnapshotAndTheLog) {
  campos::testing::TempDir dir;
  std::string log_path = dir.File("log.jsonl");
  std::FILE* log_file = std::fopen(log_path.c_str(), "w");
  ASSERT_NE(log_file, nullptr);
  Recorder recorder;
  const std::string url = "rtsp://admin:p%40ss%3Aw0rd@127.0.0.1:9/x";
  std::string last_error;
  {
    Logger logger(LogLevel::kDebug, log_file);
    CameraCapture capture(url, FastOptions(), nullptr, recorder.StateSink(), &logger,
                          [](const std::string& u,
                             const SourceOptions&) -> engine::Result<std::unique_ptr<FrameSource>> {
                            return std::unique_ptr<FrameSource>(std::make_unique<EchoingSource>(u));
                          });
    capture.Start();
    ASSERT_TRUE(WaitFor([&] { return capture.Snapshot().reconnects >= 2; }));
    last_error = capture.Snapshot().last_error;
    capture.Stop();
  }
  std::fclose(log_file);
  std::ifstream in(log_path);
  std::stringstream text;
  text << in.rdbuf();
  EXPECT_EQ(last_error.substr(0, last_error.find(';')),
            "cannot open rtsp://admin:***@127.0.0.1:9/x: 401 for password '***'");
  for (const std::string& error : recorder.errors()) {
    EXPECT_THAT(error, Not(HasSubstr("w0rd"))) << error;
  }
  EXPECT_THAT(recorder.errors(), ::testing::Contains(HasSubstr("rtsp://admin:***@127.0.0.1:9/x")));
  EXPECT_THAT(text.str(), HasSubstr("\"event\":\"camera_reconnecting\""));
  EXPECT_THAT(text.str(), Not(HasSubstr("w0rd")));
}

}  // namespace
}  // namespace campos::server::ingest
