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

TEST(MaskCredentialsTest, ReplacesThePasswordAndKeepsTheUser) {
  EXPECT_EQ(MaskCredentials("rtsp://admin:s3cret@10.0.0.7:554/s?x=1"),
            "rtsp://admin:***@10.0.0.7:554/s?x=1");
  EXPECT_EQ(MaskCredentials("rtsp://admin:s3cret@10.0.0.5/stream"),
            "rtsp://admin:***@10.0.0.5/stream");
  EXPECT_EQ(MaskCredentials("RTSPS://Admin:x@cam.local"), "RTSPS://Admin:***@cam.local");
  EXPECT_EQ(MaskCredentials("https://u:p@[::1]:8443/mjpeg"), "https://u:***@[::1]:8443/mjpeg");
  EXPECT_EQ(MaskCredentials("http://u:p@[fe80::1%25eth0]/v"), "http://u:***@[fe80::1%25eth0]/v");
}

TEST(MaskCredentialsTest, AnEmptyPasswordIsMaskedTooSoThatTheMaskSaysNothingOfIt) {
  EXPECT_EQ(MaskCredentials("rtsp://admin:@10.0.0.7/s"), "rtsp://admin:***@10.0.0.7/s");
  EXPECT_EQ(MaskCredentials("rtsp://:pw@10.0.0.7/s"), "rtsp://:***@10.0.0.7/s");
}

TEST(MaskCredentialsTest, EncodedOrRawAtAndColonInThePasswordAreMaskedWhole) {
  EXPECT_EQ(MaskCredentials("rtsp://admin:p%40ss%3Aw0rd@10.0.0.7/s"),
            "rtsp://admin:***@10.0.0.7/s");
  // A raw '@' or ':' in the password: the user info ends at the last '@', the user at the first
  // ':', as FFmpeg reads them.
  EXPECT_EQ(MaskCredentials("rtsp://admin:p@ss:w@10.0.0.7:554/s"),
            "rtsp://admin:***@10.0.0.7:554/s");
  EXPECT_EQ(MaskCredentials("rtsp://ad%3Amin:pw@10.0.0.7/s"), "rtsp://ad%3Amin:***@10.0.0.7/s");
}

TEST(MaskCredentialsTest, UrlsWithoutAPasswordComeBackUnchanged) {
  for (const char* url : {"rtsp://admin@10.0.0.7/s", "rtsp://10.0.0.7/s", "rtsp://[::1]:554/s",
                          "http://10.0.0.7/a?b=c", "file:///a:b@c.mp4", "file:rel/a:b@c.mp4",
                          "v4l2:///dev/video0", "/dev/video0?width=640", "frames/%06d.jpg",
                          "sim://demo?camera=cam1", "sim://a:b@c.json", ""}) {
    EXPECT_EQ(MaskCredentials(url), url);
    EXPECT_EQ(ParseUrlCredentials(url).has_value(), std::string(url) == "rtsp://admin@10.0.0.7/s")
        << url;
  }
}

TEST(ParseUrlCredentialsTest, SplitsUserAndPasswordAsWritten) {
  auto both = ParseUrlCredentials("rtsp://admin:p%40ss@10.0.0.7/s");
  ASSERT_TRUE(both.has_value());
  EXPECT_EQ(both->user, "admin");
  EXPECT_EQ(both->password, "p%40ss");
  auto user_only = ParseUrlCredentials("http://viewer@10.0.0.7/");
  ASSERT_TRUE(user_only.has_value());
  EXPECT_EQ(user_only->user, "viewer");
  EXPECT_FALSE(user_only->password.has_value());
  auto empty = ParseUrlCredentials("rtsp://admin:@h");
  ASSERT_TRUE(empty.has_value());
  EXPECT_EQ(empty->password, "");
  auto ipv6 = ParseUrlCredentials("rtsp://u:v@[2001:db8::5]:8554/x");
  ASSERT_TRUE(ipv6.has_value());
  EXPECT_EQ(ipv6->user, "u");
  EXPECT_EQ(ipv6->password, "v");
}

TEST(MaskCredentialsInTextTest, MasksEveryUrlOfAnySchemeAndNothingElse) {
  EXPECT_EQ(MaskCredentialsInText("a http://u:p@h/x and rtsp://v:q@k:554 b"),
            "a http://u:***@h/x and rtsp://v:***@k:554 b");
  EXPECT_EQ(MaskCredentialsInText("Opening 'tcp://u:secret@10.0.0.7:554?timeout=0' failed"),
            "Opening 'tcp://u:***@10.0.0.7:554?timeout=0' failed");
  EXPECT_EQ(MaskCredentialsInText("tcp://127.0.0.1:554 user@host"),
            "tcp://127.0.0.1:554 user@host");
  EXPECT_EQ(MaskCredentialsInText("no url: a:b@c"), "no url: a:b@c");
  EXPECT_EQ(MaskCredentialsInText("ends rtsp://u:p@h"), "ends rtsp://u:***@h");
  EXPECT_EQ(MaskCredentialsInText("://"), "://");
}

TEST(ScrubSecretsTest, RemovesThePasswordRawDecodedAndEncodedFromFreeText) {
  const std::string url = "rtsp://admin:p%40ss%3Aw0rd!@10.0.0.7/s";
  // Written as in the URL, decoded, encoded again (both cases of hex), and inside a URL.
  std::string text =
      "auth p%40ss%3Aw0rd! failed; p@ss:w0rd! rejected; p%40ss%3Aw0rd%21 and p%40ss%3aw0rd%21; "
      "rtsp://admin:p%40ss%3Aw0rd!@10.0.0.7/s";
  std::string scrubbed = ScrubSecrets(text, url);
  EXPECT_EQ(scrubbed, "auth *** failed; *** rejected; *** and ***; rtsp://admin:***@10.0.0.7/s");
  EXPECT_THAT(scrubbed, ::testing::Not(HasSubstr("w0rd")));
}

TEST(ScrubSecretsTest, WithoutAPasswordOnlyUrlsAreMasked) {
  EXPECT_EQ(ScrubSecrets("admin failed at rtsp://x:y@h/", "rtsp://admin@10.0.0.7/s"),
            "admin failed at rtsp://x:***@h/");
  EXPECT_EQ(ScrubSecrets("cannot open file '/v/a.mp4'", "file:///v/a.mp4"),
            "cannot open file '/v/a.mp4'");
  EXPECT_EQ(ScrubSecrets("admin: nothing", "rtsp://admin:@h/"), "admin: nothing");
}

TEST(ScrubSecretsTest, TheUserStaysReadable) {
  EXPECT_EQ(ScrubSecrets("401 for admin with hunter2", "rtsp://admin:hunter2@10.0.0.7/s"),
            "401 for admin with ***");
}

std::string Merged(std::string_view sent, std::optional<std::string_view> stored) {
  auto merged = MergeKeptCredentials(sent, stored);
  EXPECT_TRUE(merged.ok()) << sent << ": " << merged.status().message();
  return merged.ok() ? *merged : "";
}

TEST(MergeKeptCredentialsTest, TheMaskedUrlSentBackKeepsTheStoredOne) {
  const std::string stored = "rtsp://admin:p%40ss@10.0.0.5:554/stream?ch=1";
  EXPECT_EQ(Merged(MaskCredentials(stored), stored), stored);
}

TEST(MergeKeptCredentialsTest, EditedInPlaceItKeepsThePassword) {
  const std::string stored = "rtsp://admin:pw@10.0.0.5/stream";
  EXPECT_EQ(Merged("rtsp://admin:***@10.0.0.9:8554/other", stored),
            "rtsp://admin:pw@10.0.0.9:8554/other");
  EXPECT_EQ(Merged("rtsp://operator:***@10.0.0.5/stream", stored),
            "rtsp://operator:pw@10.0.0.5/stream");
  EXPECT_EQ(Merged("rtsps://admin:***@[2001:db8::1]/s", stored),
            "rtsps://admin:pw@[2001:db8::1]/s");
  EXPECT_EQ(Merged("rtsp://admin:***@h/", "rtsp://admin:@h/"), "rtsp://admin:@h/");
}

TEST(MergeKeptCredentialsTest, NewUserInfoReplacesAndNoneRemoves) {
  const std::string stored = "rtsp://admin:pw@10.0.0.5/stream";
  EXPECT_EQ(Merged("rtsp://admin:new@10.0.0.5/stream", stored), "rtsp://admin:new@10.0.0.5/stream");
  EXPECT_EQ(Merged("rtsp://admin@10.0.0.5/stream", stored), "rtsp://admin@10.0.0.5/stream");
  EXPECT_EQ(Merged("rtsp://10.0.0.5/stream", stored), "rtsp://10.0.0.5/stream");
  EXPECT_EQ(Merged("sim://demo?camera=cam1", stored), "sim://demo?camera=cam1");
  EXPECT_EQ(Merged("rtsp://admin:****@h/", stored), "rtsp://admin:****@h/");
}

TEST(MergeKeptCredentialsTest, StarsWithNothingStoredAreRefused) {
  auto fresh = MergeKeptCredentials("rtsp://admin:***@10.0.0.5/s", std::nullopt);
  ASSERT_FALSE(fresh.ok());
  EXPECT_EQ(fresh.status().code(), StatusCode::kInvalidArgument);
  EXPECT_THAT(fresh.status().message(),
              AllOf(HasSubstr("***"), HasSubstr("stored password"), HasSubstr("a new camera")));
  for (const char* stored : {"rtsp://10.0.0.5/s", "rtsp://admin@10.0.0.5/s", "file:///a.mp4"}) {
    auto none = MergeKeptCredentials("rtsp://admin:***@10.0.0.5/s", stored);
    ASSERT_FALSE(none.ok()) << stored;
    EXPECT_THAT(none.status().message(), HasSubstr("this camera has none")) << stored;
  }
}

}  // namespace
}  // namespace campos::api
