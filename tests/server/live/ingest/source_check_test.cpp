// The door's real checker on this machine's filesystem and simulator: what it refuses, in
// words, and what it lets through unprobed.
#include "server/live/ingest/source_check.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "tests/support/temp_dir.hpp"

namespace campos::server::ingest {
namespace {

using ::testing::HasSubstr;

class SourceCheckTest : public ::testing::Test {
 protected:
  engine::Status Check(const std::string& url) { return checker_.Check(url); }
  LocalSourceChecker checker_;
  campos::testing::TempDir dir_;
};

TEST_F(SourceCheckTest, AFileMustExistBeAFileAndBeReadable) {
  std::string video = dir_.File("a.mp4");
  std::ofstream(video) << "bytes";
  EXPECT_TRUE(Check("file://" + video).ok());
  EXPECT_TRUE(Check("file://" + video + "?loop=1&pace=fast").ok());

  engine::Status missing = Check("file:///nonexistent.mp4");
  EXPECT_EQ(missing.code(), engine::StatusCode::kNotFound);
  EXPECT_EQ(missing.message(), "file '/nonexistent.mp4' does not exist");
  EXPECT_THAT(Check("file:" + dir_.File("nope.mp4")).message(), HasSubstr("does not exist"));
  EXPECT_THAT(Check("file://" + dir_.File("")).message(), HasSubstr("is a directory"));
  EXPECT_THAT(Check("file://" + video + "?bogus=1").message(), HasSubstr("bogus"));
}

TEST_F(SourceCheckTest, AFileTheServerCannotReadIsRefused) {
  std::string video = dir_.File("locked.mp4");
  std::ofstream(video) << "bytes";
  ASSERT_EQ(chmod(video.c_str(), 0), 0);
  auto refused = [&] {
    engine::Status s = Check("file://" + video);
    return !s.ok() &&
           s.message().find("cannot be read by the server: Permission denied") != std::string::npos;
  };
  if (geteuid() != 0) {
    EXPECT_TRUE(refused()) << Check("file://" + video).message();
    return;
  }
  // Root reads every file (CI runs as root): the check runs in a child that is user nobody.
  ASSERT_EQ(chmod(dir_.File("").c_str(), 0755), 0);
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    if (setgid(65534) != 0 || setuid(65534) != 0) _exit(2);
    _exit(refused() ? 0 : 1);
  }
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0) << "2: cannot become nobody; 1: the file was not refused";
}

TEST_F(SourceCheckTest, AnImageSequenceNeedsItsFolderAndOneMatchingImage) {
  std::filesystem::create_directories(dir_.File("frames"));
  EXPECT_THAT(Check(dir_.File("frames") + "/%06d.jpg").message(), HasSubstr("no file in"));
  std::ofstream(dir_.File("frames/000001.jpg")) << "x";
  std::ofstream(dir_.File("frames/notes.txt")) << "x";
  EXPECT_TRUE(Check(dir_.File("frames") + "/%06d.jpg?fps=5").ok());
  EXPECT_THAT(Check(dir_.File("frames") + "/img%03d.png").message(), HasSubstr("matches it"));
  EXPECT_THAT(Check(dir_.File("none") + "/%06d.jpg").message(),
              HasSubstr("folder '" + dir_.File("none") + "' does not exist"));
}

TEST_F(SourceCheckTest, ASimCameraMustBeInItsScene) {
  EXPECT_TRUE(Check("sim://demo").ok());
  EXPECT_TRUE(Check("sim://demo?camera=cam4").ok());
  EXPECT_TRUE(Check("sim://demo?cameras=9&camera=cam9").ok());
  engine::Status cam9 = Check("sim://demo?camera=cam9");
  EXPECT_EQ(cam9.code(), engine::StatusCode::kNotFound);
  EXPECT_EQ(cam9.message(),
            "no camera 'cam9' in the scene 'demo' (cameras: cam1, cam2, cam3, cam4)");
  EXPECT_THAT(Check("sim://demo?bogus=1").message(), HasSubstr("bogus"));
  EXPECT_THAT(Check("sim://" + dir_.File("none.json")).message(), HasSubstr("none.json"));
}

TEST_F(SourceCheckTest, NetworkSourcesAndDevicesAreNotProbed) {
  EXPECT_TRUE(Check("rtsp://127.0.0.1:1/nothing-listens").ok());
  EXPECT_TRUE(Check("http://127.0.0.1:1/video.mjpg").ok());
  EXPECT_TRUE(Check("/dev/video987").ok());
}

}  // namespace
}  // namespace campos::server::ingest
