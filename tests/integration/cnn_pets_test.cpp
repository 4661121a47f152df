// The installed CNN detector on real frames: NanoDet-G (scripts/setup installs it, with its
// checksum) on five frames of PETS 2009 S2L1 View_001 finds the people where the ground truth
// (tests/data/pets, 25 boxes) has them, gives the same boxes for the same frame on any thread,
// and refuses the installed file with one byte changed.
// Needs the installed model ($CAMPOS_MODEL, or /usr/local/share/campos/models/nanodet-g.onnx) and
// the video ($CAMPOS_VTEST, or build/data/vtest.avi of the checkout: scripts/fetch-vtest); without
// either the tests fail and say how to get it: they are part of the setup every build has.
#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>

#include "engine/detect/cnn_detector.hpp"
#include "engine/eval/detection_metrics.hpp"
#include "server/live/model_file.hpp"
#include "tests/support/same_detections.hpp"
#include "tests/support/test_paths.hpp"

namespace campos {
namespace {

using engine::detect::CnnModel;
using engine::detect::CnnOptions;
using engine::detect::Detection;

// AVI frames k are MOT frames k + 1.
const std::vector<int> kFrames = {0, 100, 200, 300, 400};

std::string VideoPath() {
  const char* env = std::getenv("CAMPOS_VTEST");
  if (env && *env) return env;
  // tests/data -> the checkout's root -> build/data/vtest.avi (where scripts/fetch-vtest puts it).
  return (std::filesystem::path(testing::TestDataDir()).parent_path().parent_path() / "build" /
          "data" / "vtest.avi")
      .string();
}

// The installed model, or a test failure that says to run scripts/setup.
std::shared_ptr<const CnnModel> InstalledModel() {
  const std::string path = server::DefaultModelPath();
  auto model = server::LoadModelFile(path);
  EXPECT_TRUE(model.ok()) << model.status().ToString()
                          << "\nThe CNN detector's model is not installed (or is damaged): run "
                             "scripts/setup, which installs "
                          << path << " and its checksum.";
  return model.ok() ? *model : nullptr;
}

// The frames of kFrames, or none with a test failure that says to run scripts/fetch-vtest.
std::map<int, cv::Mat> PetsFrames() {
  const std::string path = VideoPath();
  std::map<int, cv::Mat> frames;
  cv::VideoCapture video(path, cv::CAP_FFMPEG);
  if (!video.isOpened()) {
    ADD_FAILURE() << "cannot open the PETS video " << path
                  << ": run scripts/fetch-vtest (or set CAMPOS_VTEST to vtest.avi)";
    return frames;
  }
  cv::Mat frame;
  for (int k = 0; k <= kFrames.back() && video.read(frame); ++k) {
    if (std::find(kFrames.begin(), kFrames.end(), k) != kFrames.end()) frames[k] = frame.clone();
  }
  EXPECT_EQ(frames.size(), kFrames.size()) << path << " has fewer frames than expected";
  return frames;
}

// Ground-truth boxes by AVI frame.
std::map<int, std::vector<cv::Rect2f>> Truth() {
  std::map<int, std::vector<cv::Rect2f>> truth;
  const std::string path = testing::TestDataDir() + "/pets/gt_view001_frames_1_101_201_301_401.txt";
  std::ifstream in(path);
  EXPECT_TRUE(in.good()) << "cannot read " << path;
  std::string line;
  while (std::getline(in, line)) {
    std::stringstream row(line);
    std::string cell;
    std::vector<float> v;
    while (std::getline(row, cell, ',')) v.push_back(std::stof(cell));
    if (v.size() >= 6) truth[static_cast<int>(v[0]) - 1].emplace_back(v[2], v[3], v[4], v[5]);
  }
  return truth;
}

std::vector<cv::Rect2f> Persons(const std::vector<Detection>& found, float min_score) {
  std::vector<cv::Rect2f> boxes;
  for (const Detection& d : found) {
    if (d.cls == engine::ObjectClass::kPerson && d.score >= min_score) boxes.push_back(d.box_px);
  }
  return boxes;
}

TEST(CnnPets, FindsThePeopleWhereTheGroundTruthHasThem) {
  auto model = InstalledModel();
  const auto frames = PetsFrames();
  const auto truth = Truth();
  ASSERT_TRUE(model);
  ASSERT_EQ(frames.size(), kFrames.size());
  ASSERT_EQ(truth.size(), kFrames.size());
  EXPECT_EQ(model->InputSize(frames.begin()->second.size(), CnnOptions()), cv::Size(416, 320));
  engine::eval::DetectionCounts counts;
  for (const auto& [k, frame] : frames) {
    auto found = model->Detect(frame, CnnOptions());
    ASSERT_TRUE(found.ok()) << found.status().ToString();
    for (const Detection& d : *found) {
      // Boxes in the frame's pixels, and the points the tracker and positioning use.
      EXPECT_GE(d.box_px.x, 0);
      EXPECT_GE(d.box_px.y, 0);
      EXPECT_LE(d.box_px.br().x, static_cast<float>(frame.cols) + 1e-3f);
      EXPECT_LE(d.box_px.br().y, static_cast<float>(frame.rows) + 1e-3f);
      EXPECT_FLOAT_EQ(d.foot_px.y, d.box_px.y + d.box_px.height);
      EXPECT_FLOAT_EQ(d.foot_px.x, d.box_px.x + d.box_px.width / 2);
      EXPECT_GE(d.score, CnnOptions().min_score);
    }
    const auto frame_counts = engine::eval::MatchFrame(truth.at(k), Persons(*found, 0.5f), 0.5);
    counts += frame_counts;
    // Every frame on its own finds most of its people, not just the sum.
    EXPECT_GE(frame_counts.Recall(), 0.6) << "AVI frame " << k;
  }
  EXPECT_GE(counts.Recall(), 0.7) << counts.true_positives << " of "
                                  << counts.true_positives + counts.false_negatives;
  EXPECT_GE(counts.Precision(), 0.7) << counts.false_positives << " false positives";
}

TEST(CnnPets, SameFrameSameBoxesOnAnyThread) {
  auto model = InstalledModel();
  const auto frames = PetsFrames();
  ASSERT_TRUE(model);
  ASSERT_FALSE(frames.empty());
  const cv::Mat& a = frames.begin()->second;
  const cv::Mat& b = frames.rbegin()->second;
  auto first = model->Detect(a, CnnOptions());
  ASSERT_TRUE(first.ok()) << first.status().ToString();
  ASSERT_FALSE(first->empty());
  ASSERT_TRUE(model->Detect(b, CnnOptions()).ok());  // another frame in between
  auto again = model->Detect(a, CnnOptions());
  ASSERT_TRUE(again.ok());
  EXPECT_TRUE(testing::SameDetections(*first, *again));
  // Another thread builds its own net from the same bytes: the same boxes.
  std::vector<Detection> elsewhere;
  std::thread other([&] {
    auto found = model->Detect(a, CnnOptions());
    if (found.ok()) elsewhere = std::move(found).value();
  });
  other.join();
  EXPECT_TRUE(testing::SameDetections(*first, elsewhere));
}

TEST(CnnPets, TheInstalledFileWithOneByteChangedIsRefused) {
  const std::string path = server::DefaultModelPath();
  std::ifstream in(path, std::ios::binary);
  ASSERT_TRUE(in.good()) << "cannot read " << path << ": run scripts/setup";
  std::stringstream bytes;
  bytes << in.rdbuf();
  std::ifstream sidecar(path + ".sha256");
  ASSERT_TRUE(sidecar.good()) << path << ".sha256 is missing: run scripts/setup";
  std::string expected;
  sidecar >> expected;
  std::string corrupt = bytes.str();
  ASSERT_GT(corrupt.size(), 1000u);
  corrupt[corrupt.size() / 2] = static_cast<char>(corrupt[corrupt.size() / 2] ^ 1);
  auto refused = CnnModel::FromBytes(corrupt, expected);
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.status().code(), engine::StatusCode::kDataLoss);
  EXPECT_THAT(refused.status().message(), ::testing::HasSubstr(expected));
}

}  // namespace
}  // namespace campos
