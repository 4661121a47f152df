// `campos detect` on an image sequence written by the test: MOT rows, frame numbers, errors.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "tests/support/campos_process.hpp"
#include "tests/support/temp_dir.hpp"

namespace campos::testing {
namespace {

using ::testing::HasSubstr;

TEST(DetectCommand, WritesMotRowsForAMovingTarget) {
  TempDir dir;
  cv::RNG rng(3);
  cv::Mat ground(120, 160, CV_8UC3);
  rng.fill(ground, cv::RNG::UNIFORM, cv::Scalar::all(100), cv::Scalar::all(120));
  cv::blur(ground, ground, cv::Size(9, 9));
  const int frames = 40;
  for (int i = 1; i <= frames; ++i) {
    cv::Mat f = ground.clone();
    if (i > 20)
      cv::rectangle(f, cv::Rect(10 + 3 * (i - 20), 30, 16, 40), cv::Scalar(20, 200, 230),
                    cv::FILLED);
    char name[32];
    std::snprintf(name, sizeof name, "/%04d.png", i);
    ASSERT_TRUE(cv::imwrite(dir.path().string() + name, f));
  }
  std::string out = dir.File("det.txt");
  RunResult r = RunCampos(
      {"detect", dir.path().string() + "/%04d.png", "--detector", "motion", "--out", out});
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_THAT(r.output, HasSubstr("40 frames (160x120)"));
  EXPECT_THAT(r.output, HasSubstr("ms per frame"));
  std::ifstream in(out);
  std::string line;
  int rows = 0;
  while (std::getline(in, line)) {
    std::vector<double> v;
    std::stringstream cells(line);
    std::string cell;
    while (std::getline(cells, cell, ',')) v.push_back(std::stod(cell));
    ASSERT_EQ(v.size(), 10u) << line;
    EXPECT_GT(v[0], 20) << "nothing moves before frame 21: " << line;
    EXPECT_EQ(v[1], -1);
    EXPECT_NEAR(v[3], 30, 2) << line;
    EXPECT_NEAR(v[5], 40, 3) << line;
    EXPECT_GT(v[6], 0.5);
    ++rows;
  }
  EXPECT_GE(rows, 18);
  EXPECT_LE(rows, 20);
}

TEST(DetectCommand, RefusesBadInput) {
  RunResult missing = RunCampos({"detect", "/no/such/video.mp4"});
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_THAT(missing.output, HasSubstr("cannot open"));
  RunResult model = RunCampos({"detect", "x.mp4", "--background", "gmm"});
  EXPECT_EQ(model.exit_code, 2);
  EXPECT_THAT(model.output, HasSubstr("ours or mog2"));
  RunResult kind = RunCampos({"detect", "x.mp4", "--detector", "yolo"});
  EXPECT_EQ(kind.exit_code, 1);
  EXPECT_THAT(kind.output, HasSubstr("not one of motion, cnn and hybrid"));
  // An explicit CNN kind without its model is an error, not a silent fall back to motion.
  RunResult no_model = RunCampos({"detect", "x.mp4", "--detector", "cnn", "--model", "/no/m.onnx"});
  EXPECT_EQ(no_model.exit_code, 1);
  EXPECT_THAT(no_model.output, HasSubstr("the cnn detector needs its model"));
  EXPECT_THAT(no_model.output, HasSubstr("/no/m.onnx"));
  RunResult classes = RunCampos({"detect", "x.mp4", "--classes", "person,dog"});
  EXPECT_EQ(classes.exit_code, 2);
  EXPECT_THAT(classes.output, HasSubstr("class 'dog'"));
  RunResult shadow = RunCampos({"detect", "x.mp4", "--shadow", "maybe"});
  EXPECT_EQ(shadow.exit_code, 2);
  RunResult none = RunCampos({"detect"});
  EXPECT_EQ(none.exit_code, 2);
  RunResult help = RunCampos({"detect", "--help"});
  EXPECT_EQ(help.exit_code, 0);
  EXPECT_THAT(help.output, HasSubstr("--shadow band|colour|texture|both|none"));
}

}  // namespace
}  // namespace campos::testing
