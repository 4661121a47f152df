// `campos simulate` end to end on a small scene (2 cameras, 3 people, 2 s at 10 fps, 320x240):
// the videos decode with the expected frames, site.json holds each camera's calibration, the
// ground truth has its rows, the scene file it writes reproduces the run, and bad input fails
// with a message.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <sys/wait.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <set>
#include <sstream>

#include "tests/integration/number_rows.hpp"
#include "tests/support/campos_process.hpp"
#include "tests/support/read_file.hpp"
#include "tests/support/temp_dir.hpp"
#include "tests/support/test_paths.hpp"

namespace campos::testing {
namespace {

using nlohmann::json;
using ::testing::HasSubstr;

const std::vector<std::string> kSmall = {"--cameras", "2",     "--targets", "3",      "--seconds",
                                         "2",         "--fps", "10",        "--size", "320x240"};

std::vector<std::string> Args(const std::string& out, std::vector<std::string> extra = {}) {
  std::vector<std::string> a = {"simulate", "--out", out};
  a.insert(a.end(), kSmall.begin(), kSmall.end());
  a.insert(a.end(), extra.begin(), extra.end());
  return a;
}

TEST(SimulateCommand, WritesVideosCalibrationsAndGroundTruth) {
  TempDir dir;
  const std::string out = dir.File("site");
  RunResult r = RunCampos(Args(out, {"--masks"}));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_THAT(r.output, HasSubstr("2 cameras x 20 frames (320x240, 10 fps)"));
  EXPECT_THAT(r.output, HasSubstr("simulate ["));  // the progress bar

  // site.json: the bounds and, per camera, its files and a calibration JSON.
  json site = json::parse(ReadFile(out + "/site.json"), nullptr, false);
  ASSERT_FALSE(site.is_discarded());
  EXPECT_EQ(site["version"], 1);
  EXPECT_EQ(site["site"]["min_m"], json::array({0.0, 0.0}));
  EXPECT_EQ(site["site"]["max_m"], json::array({20.0, 15.0}));
  EXPECT_EQ(site["frames"], 20);
  ASSERT_EQ(site["cameras"].size(), 2u);
  std::vector<std::string> names;
  for (const json& cam : site["cameras"]) {
    const std::string name = cam["name"];
    names.push_back(name);
    const json& c = cam["calibration"];
    EXPECT_EQ(c["version"], 1);
    EXPECT_EQ(c["source"], "simulated");
    EXPECT_EQ(c["image_size"]["width"], 320);
    EXPECT_EQ(c["image_size"]["height"], 240);
    EXPECT_EQ(c["ground_z_m"], 0);
    EXPECT_EQ(c["distortion"]["model"], "none");
    EXPECT_GT(c["intrinsics"]["fx"].get<double>(), 100);
    ASSERT_EQ(c["camera_from_world"]["rotation"].size(), 3u);
    ASSERT_EQ(c["camera_from_world"]["translation_m"].size(), 3u);
    // The camera stands 3 to 8 m up, around the site.
    const double z = c["camera_centre_m"][2];
    EXPECT_GE(z, 3);
    EXPECT_LE(z, 8);

    // Its video: H.264 (.mp4) on this machine, else the fallback the command named.
    const std::string video = cam["video"];
    if (video.size() > 4 && video.substr(video.size() - 4) == ".mp4") {
      if (r.output.find("does not open") == std::string::npos) {
        EXPECT_EQ(video, name + ".mp4");
      }
    } else {
      EXPECT_THAT(r.output, HasSubstr("does not open on this machine"));
    }
    cv::VideoCapture capture(out + "/" + video, cv::CAP_FFMPEG);
    ASSERT_TRUE(capture.isOpened()) << video;
    cv::Mat frame;
    int frames = 0;
    while (capture.read(frame)) {
      ++frames;
      EXPECT_EQ(frame.size(), cv::Size(320, 240));
      EXPECT_EQ(frame.type(), CV_8UC3);
    }
    EXPECT_EQ(frames, 20) << video;

    // Its MOT ground truth: frames 1-20, known ids, boxes inside the image, and a mask per frame
    // with people's pixels inside the boxes.
    const auto rows = ReadNumberRows(out + "/gt/" + name + ".txt");
    EXPECT_GE(rows.size(), 20u) << name << " should see the people most of the time";
    std::map<int, std::vector<std::vector<double>>> by_frame;
    for (const auto& v : rows) {
      ASSERT_EQ(v.size(), 10u);
      EXPECT_GE(v[0], 1);
      EXPECT_LE(v[0], 20);
      EXPECT_GE(v[1], 1);
      EXPECT_GE(v[2], -0.5);
      EXPECT_GE(v[3], -0.5);
      EXPECT_LE(v[2] + v[4], 319.5 + 0.01);
      EXPECT_LE(v[3] + v[5], 239.5 + 0.01);
      EXPECT_GT(v[4], 0);
      EXPECT_GT(v[5], 0);
      EXPECT_EQ(v[6], 1);
      EXPECT_EQ(v[7], -1);
      EXPECT_EQ(v[8], -1);
      EXPECT_GT(v[9], 0);
      EXPECT_LE(v[9], 1);
      by_frame[static_cast<int>(v[0])].push_back(v);
    }
    for (int f = 1; f <= 20; ++f) {
      char file[64];
      std::snprintf(file, sizeof file, "/gt/%s-mask/%06d.png", name.c_str(), f);
      cv::Mat mask = cv::imread(out + file, cv::IMREAD_UNCHANGED);
      ASSERT_FALSE(mask.empty()) << file;
      ASSERT_EQ(mask.type(), CV_8U);
      ASSERT_EQ(mask.size(), cv::Size(320, 240));
      cv::Mat inside = cv::Mat::zeros(mask.size(), CV_8U);
      for (const auto& v : by_frame[f]) {
        cv::rectangle(
            inside,
            cv::Rect(static_cast<int>(std::floor(v[2])), static_cast<int>(std::floor(v[3])),
                     static_cast<int>(std::ceil(v[4])) + 2, static_cast<int>(std::ceil(v[5])) + 2),
            cv::Scalar(255), cv::FILLED);
      }
      EXPECT_EQ(cv::countNonZero(mask & ~inside), 0) << "mask pixels outside every box, " << file;
      if (!by_frame[f].empty()) {
        EXPECT_GT(cv::countNonZero(mask), 20) << file;
      }
    }
  }
  EXPECT_EQ(names, (std::vector<std::string>{"cam1", "cam2"}));

  // gt/world.csv: a header, then frame,id,x,y,height; 3 people at frame 1, on the site.
  const auto world = ReadNumberRows(out + "/gt/world.csv", true);
  EXPECT_THAT(ReadFile(out + "/gt/world.csv"), ::testing::StartsWith("frame,id,x,y,height\n"));
  int at_first = 0;
  std::set<int> ids;
  for (const auto& v : world) {
    ASSERT_EQ(v.size(), 5u);
    EXPECT_GE(v[4], 1.5);
    EXPECT_LE(v[4], 1.9);
    ids.insert(static_cast<int>(v[1]));
    if (v[0] == 1) {
      ++at_first;
      EXPECT_GE(v[2], 0);
      EXPECT_LE(v[2], 20);
      EXPECT_GE(v[3], 0);
      EXPECT_LE(v[3], 15);
    }
  }
  EXPECT_EQ(at_first, 3);
  EXPECT_GE(world.size(), 3u * 20u - 3u);
  EXPECT_GE(ids.size(), 3u);
}

// The scene.json it writes renders the same ground truth again; so does the same seed.
TEST(SimulateCommand, SceneFileReproducesTheRun) {
  TempDir dir;
  RunResult a = RunCampos(Args(dir.File("a"), {"--images", "--seed", "7"}));
  ASSERT_EQ(a.exit_code, 0) << a.output;
  EXPECT_THAT(a.output, HasSubstr("PNG image sequences"));
  ASSERT_TRUE(std::filesystem::exists(dir.File("a/cam1/000001.png")));
  ASSERT_TRUE(std::filesystem::exists(dir.File("a/cam2/000020.png")));
  EXPECT_FALSE(std::filesystem::exists(dir.File("a/cam1/000021.png")));
  RunResult b = RunCampos(
      {"simulate", "--out", dir.File("b"), "--scene", dir.File("a/scene.json"), "--images"});
  ASSERT_EQ(b.exit_code, 0) << b.output;
  for (const char* f : {"gt/cam1.txt", "gt/cam2.txt", "gt/world.csv", "site.json"}) {
    EXPECT_EQ(ReadFile(dir.File(std::string("a/") + f)), ReadFile(dir.File(std::string("b/") + f)))
        << f;
  }
  cv::Mat fa = cv::imread(dir.File("a/cam2/000013.png"));
  cv::Mat fb = cv::imread(dir.File("b/cam2/000013.png"));
  ASSERT_FALSE(fa.empty());
  EXPECT_EQ(cv::norm(fa, fb, cv::NORM_INF), 0) << "the same pixels";
  RunResult c = RunCampos(Args(dir.File("c"), {"--images", "--seed", "8"}));
  ASSERT_EQ(c.exit_code, 0) << c.output;
  EXPECT_NE(ReadFile(dir.File("a/gt/world.csv")), ReadFile(dir.File("c/gt/world.csv")));
}

// A scene file of our own: explicit cameras (one from a calibration JSON, one placed by position
// and look-at, with lens distortion), a box, no tree; and its faults, each named.
TEST(SimulateCommand, ReadsASceneFileAndNamesItsFaults) {
  TempDir dir;
  RunResult first = RunCampos(Args(dir.File("first"), {"--images", "--seconds", "0.3"}));
  ASSERT_EQ(first.exit_code, 0) << first.output;
  json site = json::parse(ReadFile(dir.File("first/site.json")));
  json scene = {
      {"seed", 3},
      {"fps", 5},
      {"duration_s", 1},
      {"site", {{"size_x_m", 12}, {"size_y_m", 10}}},
      {"cameras",
       {{{"name", "gate"}, {"calibration", site["cameras"][0]["calibration"]}},
        {{"name", "pole"},
         {"image_size", {{"width", 160}, {"height", 120}}},
         {"horizontal_fov_deg", 80},
         {"position_m", {6, -2, 4}},
         {"look_at_m", {6, 5, 0}},
         {"distortion", {{"model", "opencv"}, {"k1", -0.2}}}}}},
      {"boxes", {{{"centre_m", {3, 6}}, {"length_m", 2}, {"width_m", 0.3}, {"height_m", 1}}}},
      {"targets", {{"count", 2}, {"colours_bgr", {{0, 0, 255}, {255, 0, 0}}}}},
      {"lighting", {{"sun_elevation_deg", 40}}},
      {"sensor", {{"noise_sigma", 1}}},
      {"ground", {{"style", "asphalt"}, {"texels_per_m", 20}}}};
  { std::ofstream(dir.File("scene.json")) << scene.dump(); }
  RunResult r =
      RunCampos({"simulate", "--out", dir.File("mine"), "--scene", dir.File("scene.json")});
  ASSERT_EQ(r.exit_code, 0) << r.output;
  json mine = json::parse(ReadFile(dir.File("mine/site.json")));
  ASSERT_EQ(mine["cameras"].size(), 2u);
  EXPECT_EQ(mine["cameras"][0]["name"], "gate");
  EXPECT_EQ(mine["cameras"][0]["calibration"]["camera_from_world"],
            site["cameras"][0]["calibration"]["camera_from_world"]);
  EXPECT_EQ(mine["cameras"][1]["calibration"]["distortion"]["model"], "opencv");
  EXPECT_EQ(mine["cameras"][1]["calibration"]["image_size"]["width"], 160);
  EXPECT_EQ(mine["frames"], 5);
  EXPECT_EQ(mine["site"]["max_m"], json::array({12.0, 10.0}));
  cv::VideoCapture capture(dir.File("mine/") + mine["cameras"][1]["video"].get<std::string>(),
                           cv::CAP_FFMPEG);
  ASSERT_TRUE(capture.isOpened());
  cv::Mat frame;
  ASSERT_TRUE(capture.read(frame));
  EXPECT_EQ(frame.size(), cv::Size(160, 120));

  // Each fault named by its field.
  const std::vector<std::pair<json, std::string>> faults = {
      {{{"targets", {{"count", 2}, {"max_speed_mps", 0.5}}}},
       "targets.max_speed_mps must be at least targets.min_speed_mps"},
      {{{"boxes", {{{"centre_m", {1, 2}}, {"hieght_m", 3}}}}}, "/boxes/0/hieght_m: unknown field"},
      {{{"ground", {{"style", "lava"}}}}, "/ground/style: style must be tiles, asphalt or grass"},
      {{{"lighting", {{"ambient", "bright"}}}},
       "/lighting/ambient: ambient must be a finite number"},
      {{{"cameras", {{{"name", "x"}}}}}, "/cameras/0: a camera needs a calibration"},
      {{{"cameras", {{{"name", "x"}, {"calibration", {{"version", 1}}}}}}},
       "/cameras/0/calibration/image_size"},
      {{{"auto_cameras", {{"count", 0}}}}, "auto_cameras.count must be in [1, 64]"},
      {{{"frames", 3}}, "/frames: unknown field"},
  };
  for (const auto& [body, message] : faults) {
    { std::ofstream(dir.File("bad.json")) << body.dump(); }
    RunResult bad =
        RunCampos({"simulate", "--out", dir.File("bad"), "--scene", dir.File("bad.json")});
    EXPECT_EQ(bad.exit_code, 2) << body.dump() << "\n" << bad.output;
    EXPECT_THAT(bad.output, HasSubstr(message)) << body.dump();
  }
  { std::ofstream(dir.File("broken.json")) << "{\"seed\": "; }
  RunResult broken =
      RunCampos({"simulate", "--out", dir.File("bad"), "--scene", dir.File("broken.json")});
  EXPECT_EQ(broken.exit_code, 2);
  EXPECT_THAT(broken.output, HasSubstr("is not valid JSON"));
  RunResult missing =
      RunCampos({"simulate", "--out", dir.File("bad"), "--scene", dir.File("none.json")});
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_THAT(missing.output, HasSubstr("none.json"));
  RunResult both = RunCampos(
      {"simulate", "--out", dir.File("bad"), "--scene", dir.File("scene.json"), "--cameras", "3"});
  EXPECT_EQ(both.exit_code, 2);
  EXPECT_THAT(both.output, HasSubstr("lists its own"));
}

TEST(SimulateCommand, RefusesBadArgumentsAndUnwritableOutput) {
  struct Case {
    std::vector<std::string> args;
    std::string message;
  };
  const std::vector<Case> cases = {
      {{"simulate"}, "--out DIR is required"},
      {{"simulate", "--out", "x", "--cameras", "0"}, "--cameras needs 1 to 64"},
      {{"simulate", "--out", "x", "--targets", "many"}, "--targets needs 0 to 200"},
      {{"simulate", "--out", "x", "--seconds", "-1"}, "--seconds needs"},
      {{"simulate", "--out", "x", "--fps", "0"}, "--fps needs"},
      {{"simulate", "--out", "x", "--size", "320by240"}, "--size needs WIDTHxHEIGHT"},
      {{"simulate", "--out", "x", "--seed", "-4"}, "--seed needs"},
      {{"simulate", "--out", "x", "--colour"}, "unexpected argument '--colour'"},
      {{"simulate", "--out"}, "--out needs a directory"},
  };
  for (const Case& c : cases) {
    RunResult r = RunCampos(c.args);
    EXPECT_EQ(r.exit_code, 2) << c.args.back() << "\n" << r.output;
    EXPECT_THAT(r.output, HasSubstr(c.message));
  }
  TempDir dir;
  { std::ofstream(dir.File("a-file")) << "not a directory"; }
  RunResult r = RunCampos(Args(dir.File("a-file/site")));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_THAT(r.output, HasSubstr("cannot make"));
  RunResult help = RunCampos({"simulate", "--help"});
  EXPECT_EQ(help.exit_code, 0);
  EXPECT_THAT(help.output, HasSubstr("frame,id,left,top,width,height,1,-1,-1,visibility"));
  EXPECT_THAT(help.output, HasSubstr("\"auto_cameras\""));
  RunResult listed = RunCampos({"--help"});
  EXPECT_THAT(listed.output, HasSubstr("simulate"));
}

}  // namespace
}  // namespace campos::testing

namespace campos::testing {
namespace {

// --stream: raw BGR frames of one camera on stdout, paced in real time, until the reader leaves;
// the directory gets site.json (with that camera's calibration) and scene.json, nothing else.
TEST(SimulateStream, WritesRawFramesUntilTheReaderLeaves) {
  TempDir dir;
  const std::string out = dir.File("live");
  const std::string command = CamposBinary() + " simulate --out '" + out +
                              "' --cameras 2 --size 32x24 --fps 20 --seconds 2 --stream cam2";
  FILE* pipe = popen(command.c_str(), "r");
  ASSERT_NE(pipe, nullptr);
  const std::size_t frame_bytes = 32 * 24 * 3;
  std::vector<unsigned char> frames(frame_bytes * 3);
  const std::size_t got = std::fread(frames.data(), 1, frames.size(), pipe);
  const int status = pclose(pipe);  // closes the pipe: the next write fails, campos ends
  EXPECT_EQ(got, frames.size());
  EXPECT_TRUE(WIFEXITED(status)) << status;
  EXPECT_EQ(WEXITSTATUS(status), 0);
  // A rendered frame: not all one value (the paving, the walls and the sensor noise).
  const auto [lo, hi] = std::minmax_element(frames.begin(), frames.begin() + frame_bytes);
  EXPECT_GT(*hi - *lo, 20);

  json site = json::parse(ReadFile(out + "/site.json"));
  ASSERT_EQ(site["cameras"].size(), 2u);
  EXPECT_EQ(site["cameras"][1]["name"], "cam2");
  EXPECT_EQ(site["cameras"][1]["video"], "-");
  EXPECT_TRUE(site["cameras"][1]["calibration"]["intrinsics"].is_object()) << site.dump();
  EXPECT_FALSE(site.contains("world_truth"));
  EXPECT_TRUE(std::filesystem::exists(out + "/scene.json"));
  EXPECT_FALSE(std::filesystem::exists(out + "/gt"));
}

TEST(SimulateStream, RefusesAnUnknownCameraAndImageOptions) {
  TempDir dir;
  RunResult unknown = RunCampos({"simulate", "--out", dir.File("a"), "--cameras", "1", "--size",
                                 "32x24", "--stream", "nope"});
  EXPECT_EQ(unknown.exit_code, 2) << unknown.output;
  EXPECT_THAT(unknown.output, HasSubstr("nope"));
  RunResult images =
      RunCampos({"simulate", "--out", dir.File("b"), "--stream", "cam1", "--images"});
  EXPECT_EQ(images.exit_code, 2) << images.output;
}

}  // namespace
}  // namespace campos::testing
