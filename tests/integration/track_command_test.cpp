// `campos track` on a generated image sequence, with the detector and with given detections.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <set>
#include <sstream>

#include "tests/integration/number_rows.hpp"
#include "tests/support/campos_process.hpp"
#include "tests/support/temp_dir.hpp"

namespace campos::testing {
namespace {

using ::testing::HasSubstr;

// Two targets walk in from frame 21 on; returns the pattern of the frames.
std::string WriteScene(const TempDir& dir) {
  cv::RNG rng(5);
  cv::Mat ground(120, 200, CV_8UC3);
  rng.fill(ground, cv::RNG::UNIFORM, cv::Scalar::all(100), cv::Scalar::all(120));
  cv::blur(ground, ground, cv::Size(9, 9));
  for (int i = 1; i <= 50; ++i) {
    cv::Mat f = ground.clone();
    if (i > 20) {
      cv::rectangle(f, cv::Rect(10 + 3 * (i - 20), 20, 16, 40), cv::Scalar(20, 200, 230),
                    cv::FILLED);
      cv::rectangle(f, cv::Rect(170 - 3 * (i - 20), 70, 16, 40), cv::Scalar(200, 40, 40),
                    cv::FILLED);
    }
    char name[32];
    std::snprintf(name, sizeof name, "/%04d.png", i);
    EXPECT_TRUE(cv::imwrite(dir.path().string() + name, f));
  }
  return dir.path().string() + "/%04d.png";
}

TEST(TrackCommand, TracksTwoTargetsWithTheDetector) {
  TempDir dir;
  std::string pattern = WriteScene(dir);
  std::string out = dir.File("tracks.txt");
  RunResult r = RunCampos({"track", pattern, "--detector", "motion", "--out", out});
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_THAT(r.output, HasSubstr("50 frames"));
  auto rows = ReadNumberRows(out);
  std::set<double> ids;
  for (const auto& v : rows) {
    ASSERT_EQ(v.size(), 10u);
    EXPECT_GT(v[0], 20);
    ids.insert(v[1]);
  }
  EXPECT_EQ(ids, (std::set<double>{1, 2}));
  EXPECT_GE(rows.size(), 2u * 25);  // both, from their confirmation on
}

TEST(TrackCommand, TakesGivenDetections) {
  TempDir dir;
  std::string pattern = WriteScene(dir);
  std::string det = dir.File("det.txt");
  {
    std::ofstream d(det);
    for (int i = 21; i <= 50; ++i)
      d << i << ",-1," << 10 + 3 * (i - 20) << ",20,16,40,0.9,-1,-1,-1\n";
    d << "30,-1,5,5,3,3,0.1,-1,-1,-1\n";  // under --min-score
  }
  std::string out = dir.File("tracks.txt");
  RunResult r =
      RunCampos({"track", pattern, "--detections", det, "--min-score", "0.5", "--out", out});
  ASSERT_EQ(r.exit_code, 0) << r.output;
  auto rows = ReadNumberRows(out);
  ASSERT_EQ(rows.size(), 28u);  // frames 23-50: confirmed at the third hit
  for (const auto& v : rows) {
    EXPECT_EQ(v[1], 1);
    EXPECT_NEAR(v[3], 20, 2);
  }
}

TEST(TrackCommand, RefusesBadInput) {
  TempDir dir;
  std::string det = dir.File("bad.txt");
  std::ofstream(det) << "1,-1,x,2,3,4\n";
  RunResult bad = RunCampos({"track", "/no/video.mp4", "--detections", det});
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_THAT(bad.output, HasSubstr("line 1"));
  EXPECT_EQ(RunCampos({"track"}).exit_code, 2);
  EXPECT_EQ(RunCampos({"track", "v.mp4", "--min-hits", "0"}).exit_code, 2);
  RunResult missing = RunCampos({"track", "/no/video.mp4"});
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_THAT(missing.output, HasSubstr("cannot open"));
}

}  // namespace
}  // namespace campos::testing
