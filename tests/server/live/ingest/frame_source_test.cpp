#include "server/live/ingest/frame_source.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "tests/server/live/ingest/test_video.hpp"
#include "tests/support/temp_dir.hpp"

namespace campos::server::ingest {
namespace {

using engine::StatusCode;
using ::testing::HasSubstr;
using Clock = std::chrono::steady_clock;

std::unique_ptr<FrameSource> Make(const std::string& url) {
  auto spec = ParseSourceUrl(url);
  EXPECT_TRUE(spec.ok()) << spec.status().message();
  if (!spec.ok()) return nullptr;
  auto source = MakeFrameSource(*spec, SourceOptions{});
  EXPECT_TRUE(source.ok()) << source.status().message();
  return source.ok() ? std::move(source).value() : nullptr;
}

class FileSourceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    path_ = dir_.File("clip.avi");
    ASSERT_TRUE(testing::WriteTestVideo(path_, kFrames, kFps)) << "cannot write " << path_;
  }

  static constexpr int kFrames = 10;
  static constexpr double kFps = 40;
  campos::testing::TempDir dir_;
  std::string path_;
};

TEST_F(FileSourceTest, FastReadsEveryFrameThenSaysEndOfFile) {
  auto source = Make("file://" + path_ + "?pace=fast");
  ASSERT_NE(source, nullptr);
  ASSERT_TRUE(source->Open().ok());
  double last_stream_time = -1;
  for (int i = 0; i < kFrames; ++i) {
    auto frame = source->Read();
    ASSERT_TRUE(frame.ok()) << "frame " << i << ": " << frame.status().message();
    EXPECT_EQ(frame->seq, i);
    EXPECT_EQ(frame->image.size(), cv::Size(64, 48));
    EXPECT_EQ(frame->image.type(), CV_8UC3);
    // MJPEG is lossy; a flat grey survives within a few levels.
    EXPECT_NEAR(cv::mean(frame->image)[0], cv::mean(testing::TestImage(i))[0], 4) << i;
    ASSERT_FALSE(std::isnan(frame->stream_time_s));
    EXPECT_GE(frame->stream_time_s, last_stream_time);
    last_stream_time = frame->stream_time_s;
    EXPECT_GT(frame->capture_unix_s, 1.6e9);
  }
  auto end = source->Read();
  ASSERT_FALSE(end.ok());
  EXPECT_EQ(end.status().code(), StatusCode::kOutOfRange);
  EXPECT_EQ(end.status().message(), "end of file after 10 frames");
}

TEST_F(FileSourceTest, RealtimeIsPacedAtTheFilesFrameRate) {
  auto source = Make("file:" + path_);
  ASSERT_NE(source, nullptr);
  ASSERT_TRUE(source->Open().ok());
  Clock::time_point first;
  Clock::time_point last;
  for (int i = 0; i < kFrames; ++i) {
    auto frame = source->Read();
    ASSERT_TRUE(frame.ok()) << frame.status().message();
    (i == 0 ? first : last) = frame->captured;
  }
  // A lower bound only (pacing sleeps at least this long); a slow machine may take longer.
  double elapsed = std::chrono::duration<double>(last - first).count();
  EXPECT_GE(elapsed, (kFrames - 1) / kFps - 0.005);
  EXPECT_EQ(source->Read().status().code(), StatusCode::kOutOfRange);
}

TEST_F(FileSourceTest, LoopStartsAgainAndCountsOn) {
  auto source = Make("file://" + path_ + "?pace=fast&loop=1");
  ASSERT_NE(source, nullptr);
  ASSERT_TRUE(source->Open().ok());
  std::vector<cv::Mat> images;
  for (int i = 0; i < 2 * kFrames + 5; ++i) {
    auto frame = source->Read();
    ASSERT_TRUE(frame.ok()) << "frame " << i << ": " << frame.status().message();
    EXPECT_EQ(frame->seq, i);
    images.push_back(frame->image);
  }
  // The same encoded frame decodes to the same pixels: pass two repeats pass one.
  for (int i = 0; i < kFrames + 5; ++i) {
    EXPECT_EQ(cv::norm(images[static_cast<std::size_t>(i)],
                       images[static_cast<std::size_t>(i + kFrames)], cv::NORM_INF),
              0)
        << i;
  }
  // Frames are owned: the first frame did not change under later reads.
  EXPECT_NEAR(cv::mean(images[0])[0], cv::mean(testing::TestImage(0))[0], 4);
}

TEST_F(FileSourceTest, MissingAndUndecodableFilesSayWhich) {
  auto missing = Make("file://" + dir_.File("nope.mp4"));
  ASSERT_NE(missing, nullptr);
  engine::Status s = missing->Open();
  EXPECT_EQ(s.code(), StatusCode::kNotFound);
  EXPECT_THAT(s.message(), HasSubstr("nope.mp4' does not exist"));

  std::string junk = dir_.File("junk.mp4");
  std::FILE* f = std::fopen(junk.c_str(), "w");
  ASSERT_NE(f, nullptr);
  std::fputs("this is not a video", f);
  std::fclose(f);
  auto bad = Make("file://" + junk);
  ASSERT_NE(bad, nullptr);
  s = bad->Open();
  EXPECT_EQ(s.code(), StatusCode::kUnavailable);
  // FFmpeg's own words say why (stream_failure.hpp).
  EXPECT_THAT(s.message(), HasSubstr("the stream cannot be decoded (FFmpeg: moov atom not found)"));
  EXPECT_EQ(bad->failure(), StreamFailure::kCodec);
  EXPECT_EQ(missing->failure(), StreamFailure::kNotFound);
}

TEST(ImageSequenceSourceTest, ReadsTheImagesInOrderAtItsRate) {
  campos::testing::TempDir dir;
  for (int i = 0; i < 5; ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "f%03d.png", i);
    ASSERT_TRUE(cv::imwrite(dir.File(name), testing::TestImage(i, {32, 24})));
  }
  auto source = Make(dir.File("f%03d.png") + "?fps=200");
  ASSERT_NE(source, nullptr);
  ASSERT_TRUE(source->Open().ok());
  for (int i = 0; i < 5; ++i) {
    auto frame = source->Read();
    ASSERT_TRUE(frame.ok()) << "image " << i << ": " << frame.status().message();
    EXPECT_EQ(frame->seq, i);
    EXPECT_EQ(frame->image.size(), cv::Size(32, 24));
    EXPECT_EQ(cv::norm(frame->image, testing::TestImage(i, {32, 24}), cv::NORM_INF), 0) << i;
    EXPECT_TRUE(std::isnan(frame->stream_time_s));
  }
  auto end = source->Read();
  EXPECT_EQ(end.status().code(), StatusCode::kOutOfRange);
  EXPECT_EQ(end.status().message(), "end of image sequence after 5 images");

  auto none = Make(dir.File("g%03d.png"));
  ASSERT_NE(none, nullptr);
  EXPECT_EQ(none->Open().code(), StatusCode::kNotFound);
  auto no_dir = Make(dir.File("missing/%03d.png"));
  ASSERT_NE(no_dir, nullptr);
  EXPECT_THAT(no_dir->Open().message(), HasSubstr("does not exist"));
}

TEST(SimSourceTest, CamerasOfOneSceneShareItAndStayInStep) {
  auto spec1 = ParseSourceUrl("sim://demo?cameras=2&targets=2");
  auto spec2 = ParseSourceUrl("sim://demo?cameras=2&targets=2&camera=cam2");
  ASSERT_TRUE(spec1.ok() && spec2.ok());
  auto scene1 = SharedLiveScene(*spec1);
  ASSERT_TRUE(scene1.ok()) << scene1.status().message();
  auto scene2 = SharedLiveScene(*spec2);
  ASSERT_TRUE(scene2.ok());
  EXPECT_EQ(scene1->get(), scene2->get());
  EXPECT_EQ((*scene1)->camera_count(), 2);
  EXPECT_EQ(SimCameraIndex(**scene1, *spec1).value(), 0);
  EXPECT_EQ(SimCameraIndex(**scene1, *spec2).value(), 1);
  // Another size is another scene.
  auto other = SharedLiveScene(ParseSourceUrl("sim://demo?cameras=1&targets=2").value());
  ASSERT_TRUE(other.ok()) << other.status().message();
  EXPECT_NE(other->get(), scene1->get());

  auto a = MakeFrameSource(*spec1, {});
  auto b = MakeFrameSource(*spec2, {});
  ASSERT_TRUE(a.ok() && b.ok());
  ASSERT_TRUE((*a)->Open().ok());
  ASSERT_TRUE((*b)->Open().ok());
  double fps = (*scene1)->fps();
  double previous = 0;
  for (int i = 0; i < 3; ++i) {
    auto fa = (*a)->Read();
    auto fb = (*b)->Read();
    ASSERT_TRUE(fa.ok()) << fa.status().message();
    ASSERT_TRUE(fb.ok()) << fb.status().message();
    EXPECT_EQ(fa->image.size(), cv::Size(768, 576));
    EXPECT_EQ(fa->image.type(), CV_8UC3);
    EXPECT_EQ(fb->image.size(), cv::Size(768, 576));
    EXPECT_EQ(fa->seq, i);
    // Frame times are whole frames of the scene, later each read.
    double frame_number = fa->capture_unix_s * fps;
    EXPECT_NEAR(frame_number, std::round(frame_number), 1e-3);
    EXPECT_GT(fa->capture_unix_s, previous);
    previous = fa->capture_unix_s;
    // The two cameras see different images of the same world.
    EXPECT_GT(cv::norm(fa->image, fb->image, cv::NORM_L1), 0);
  }
}

TEST(SimSourceTest, AnUnknownCameraIsAPermanentErrorNamingTheCameras) {
  auto spec = ParseSourceUrl("sim://demo?cameras=1&targets=1&camera=nope");
  ASSERT_TRUE(spec.ok());
  auto source = MakeFrameSource(*spec, {});
  ASSERT_TRUE(source.ok());
  engine::Status s = (*source)->Open();
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_THAT(s.message(), HasSubstr("no camera 'nope' in the scene (cameras: cam1)"));
}

TEST(SimSourceTest, AMissingSceneFileSaysSo) {
  auto spec = ParseSourceUrl("sim:///no/such/scene.json");
  ASSERT_TRUE(spec.ok());
  auto scene = SharedLiveScene(*spec);
  ASSERT_FALSE(scene.ok());
  EXPECT_THAT(scene.status().message(), HasSubstr("/no/such/scene.json"));
}

TEST(V4l2SourceTest, AMissingDeviceIsNotFoundInWords) {
  auto source = Make("/dev/video987?width=640&height=480");
  ASSERT_NE(source, nullptr);
  engine::Status s = source->Open();
  EXPECT_EQ(s.code(), StatusCode::kNotFound);
  EXPECT_EQ(s.message(), "/dev/video987: no such V4L2 device");
}

TEST(SourceOptionsTest, TimeoutsMustBePositive) {
  SourceOptions options;
  std::string error;
  EXPECT_TRUE(options.IsValid(&error));
  options.read_timeout_s = 0;
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_THAT(error, HasSubstr("read_timeout_s"));
  auto made = MakeFrameSource(ParseSourceUrl("/dev/video0").value(), options);
  EXPECT_EQ(made.status().code(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace campos::server::ingest
