#include "api/source_url.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace campos::api {
namespace {

using engine::StatusCode;
using ::testing::AllOf;
using ::testing::HasSubstr;

SourceSpec Parse(const std::string& url) {
  auto spec = ParseSourceUrl(url);
  EXPECT_TRUE(spec.ok()) << url << ": " << spec.status().message();
  return spec.ok() ? *spec : SourceSpec{};
}

std::string Error(const std::string& url) {
  auto spec = ParseSourceUrl(url);
  EXPECT_FALSE(spec.ok()) << url << " was accepted";
  if (spec.ok()) return "";
  EXPECT_EQ(spec.status().code(), StatusCode::kInvalidArgument) << url;
  return spec.status().message();
}

TEST(ParseSourceUrlTest, NetworkUrlsGoToFfmpegWithTheirQueryUntouched) {
  SourceSpec rtsp = Parse("rtsp://admin:pw@10.0.0.7:554/stream1?channel=2&subtype=0");
  EXPECT_EQ(rtsp.kind, SourceKind::kRtsp);
  EXPECT_EQ(rtsp.location, "rtsp://admin:pw@10.0.0.7:554/stream1?channel=2&subtype=0");
  EXPECT_EQ(Parse("RTSPS://cam.local/live").kind, SourceKind::kRtsp);
  SourceSpec http = Parse("http://10.0.0.8/video.mjpg?resolution=640x480");
  EXPECT_EQ(http.kind, SourceKind::kHttp);
  EXPECT_EQ(http.location, "http://10.0.0.8/video.mjpg?resolution=640x480");
  EXPECT_EQ(Parse("https://[::1]:8443/mjpeg").kind, SourceKind::kHttp);
}

TEST(ParseSourceUrlTest, V4l2DevicesWithTheirOptions) {
  SourceSpec plain = Parse("/dev/video0");
  EXPECT_EQ(plain.kind, SourceKind::kV4l2);
  EXPECT_EQ(plain.location, "/dev/video0");
  EXPECT_EQ(plain.width, 0);
  EXPECT_EQ(plain.fps, 0);
  SourceSpec scheme = Parse("v4l2:///dev/video12?width=1280&height=720&fps=29.97");
  EXPECT_EQ(scheme.kind, SourceKind::kV4l2);
  EXPECT_EQ(scheme.location, "/dev/video12");
  EXPECT_EQ(scheme.width, 1280);
  EXPECT_EQ(scheme.height, 720);
  EXPECT_DOUBLE_EQ(scheme.fps, 29.97);
  EXPECT_EQ(Parse("/dev/video1?width=640").width, 640);
}

TEST(ParseSourceUrlTest, FilesPacedByDefaultFastOrLoopingOnRequest) {
  SourceSpec absolute = Parse("file:///data/clips/lobby.mp4");
  EXPECT_EQ(absolute.kind, SourceKind::kFile);
  EXPECT_EQ(absolute.location, "/data/clips/lobby.mp4");
  EXPECT_TRUE(absolute.realtime);
  EXPECT_FALSE(absolute.loop);
  EXPECT_EQ(Parse("file://localhost/data/a.avi").location, "/data/a.avi");
  SourceSpec relative = Parse("file:clips/a.avi?pace=fast&loop=1");
  EXPECT_EQ(relative.location, "clips/a.avi");
  EXPECT_FALSE(relative.realtime);
  EXPECT_TRUE(relative.loop);
  EXPECT_TRUE(Parse("file:a.avi?pace=realtime&loop=true").realtime);
}

TEST(ParseSourceUrlTest, ImageSequencesWithAnFps) {
  SourceSpec plain = Parse("frames/%06d.jpg");
  EXPECT_EQ(plain.kind, SourceKind::kImageSequence);
  EXPECT_EQ(plain.location, "frames/%06d.jpg");
  EXPECT_DOUBLE_EQ(plain.fps, 25);
  SourceSpec options = Parse("/data/seq/img%d.png?fps=7.5&loop=1");
  EXPECT_EQ(options.location, "/data/seq/img%d.png");
  EXPECT_DOUBLE_EQ(options.fps, 7.5);
  EXPECT_TRUE(options.loop);
  SourceSpec file = Parse("file:///data/seq/%04d.png?fps=10");
  EXPECT_EQ(file.kind, SourceKind::kImageSequence);
  EXPECT_EQ(file.location, "/data/seq/%04d.png");
}

TEST(ParseSourceUrlTest, SimScenesAndTheirOptions) {
  SourceSpec demo = Parse("sim://demo");
  EXPECT_EQ(demo.kind, SourceKind::kSim);
  EXPECT_EQ(demo.location, "demo");
  EXPECT_EQ(demo.sim_camera, "");
  EXPECT_EQ(demo.sim_cameras, 4);
  EXPECT_EQ(demo.sim_targets, 6);
  SourceSpec sized = Parse("sim://demo?camera=cam3&cameras=3&targets=10");
  EXPECT_EQ(sized.sim_camera, "cam3");
  EXPECT_EQ(sized.sim_cameras, 3);
  EXPECT_EQ(sized.sim_targets, 10);
  SourceSpec file = Parse("sim://scenes/hall.json?camera=north");
  EXPECT_EQ(file.location, "scenes/hall.json");
  EXPECT_EQ(file.sim_camera, "north");
  EXPECT_EQ(Parse("sim:///abs/hall.json").location, "/abs/hall.json");
}

TEST(ParseSourceUrlTest, UnknownOptionsAreNamedWithTheKnownOnes) {
  EXPECT_THAT(Error("file:///a.mp4?speed=2"),
              AllOf(HasSubstr("unknown option 'speed'"), HasSubstr("pace, loop")));
  EXPECT_THAT(Error("/dev/video0?width=640&zoom=2&tilt=1"),
              AllOf(HasSubstr("unknown options 'tilt', 'zoom'"), HasSubstr("width, height, fps")));
  EXPECT_THAT(Error("sim://scene.json?cameras=3"), HasSubstr("unknown option 'cameras'"));
  EXPECT_THAT(Error("frames/%03d.png?pace=fast"), HasSubstr("unknown option 'pace'"));
}

TEST(ParseSourceUrlTest, BadValuesSayWhatIsAllowed) {
  EXPECT_THAT(Error("frames/%03d.png?fps=0"), HasSubstr("fps must be a number above 0"));
  EXPECT_THAT(Error("frames/%03d.png?fps=fast"), HasSubstr("not 'fast'"));
  EXPECT_THAT(Error("/dev/video0?width=abc"), HasSubstr("width must be a whole number"));
  EXPECT_THAT(Error("/dev/video0?height=-5"), HasSubstr("from 1 to 16384"));
  EXPECT_THAT(Error("file:a.avi?pace=slow"), HasSubstr("pace must be realtime or fast"));
  EXPECT_THAT(Error("file:a.avi?loop=yes"), HasSubstr("loop must be 1, 0, true or false"));
  EXPECT_THAT(Error("file:a.avi?loop=1&loop=0"), HasSubstr("'loop' is given twice"));
  EXPECT_THAT(Error("file:a.avi?loop"), HasSubstr("must be name=value"));
  EXPECT_THAT(Error("sim://demo?cameras=0"), HasSubstr("cameras must be a whole number"));
  EXPECT_THAT(Error("sim://demo?camera="), HasSubstr("camera must not be empty"));
}

TEST(ParseSourceUrlTest, UnsupportedFormsAreRefusedAsTheApiRefusesThem) {
  EXPECT_THAT(Error("ftp://cam/stream"), HasSubstr("not a supported source"));
  EXPECT_THAT(Error(""), HasSubstr("must not be empty"));
  EXPECT_THAT(Error("rtsp://"), HasSubstr("needs a host"));
  EXPECT_THAT(Error("v4l2:///dev/camera"), HasSubstr("v4l2:///dev/videoN"));
  EXPECT_THAT(Error("sim://?camera=a"), HasSubstr("must name a scene"));
  EXPECT_THAT(Error("file:///a b.mp4"), HasSubstr("spaces"));
}

TEST(MaskUrlPasswordTest, HidesThePasswordOnly) {
  EXPECT_EQ(MaskUrlPassword("rtsp://admin:s3cret@10.0.0.7:554/s?x=1"),
            "rtsp://admin:***@10.0.0.7:554/s?x=1");
  EXPECT_EQ(MaskUrlPassword("rtsp://admin@10.0.0.7/s"), "rtsp://admin@10.0.0.7/s");
  EXPECT_EQ(MaskUrlPassword("http://10.0.0.7/a@b"), "http://10.0.0.7/a@b");
  EXPECT_EQ(MaskUrlPassword("file:///a:b@c.mp4"), "file:///a:b@c.mp4");
  EXPECT_EQ(MaskUrlPassword("/dev/video0"), "/dev/video0");
}

}  // namespace
}  // namespace campos::api
