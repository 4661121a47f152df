// `campos fuse` and `campos eval ground` on real geometry: WILDTRACK's seven calibrated cameras and
// the annotated boxes of its frame 0 (tests/data/calib), fused into positions on the ground and
// scored against the annotated positions; and their refusal of bad input.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "tests/support/campos_process.hpp"
#include "tests/support/read_file.hpp"
#include "tests/support/temp_dir.hpp"
#include "tests/support/test_paths.hpp"

namespace campos::testing {
namespace {

using nlohmann::json;
using ::testing::HasSubstr;

const std::string kWildtrackData = TestDataDir() + "/calib/wildtrack/";
const char* kViews[] = {"CVLab1", "CVLab2", "CVLab3", "CVLab4", "IDIAP1", "IDIAP2", "IDIAP3"};

// site.json (calibrations imported by `campos calibration import`), detections/<view>.txt with
// frame 0's boxes as frames 1 and 2 (a person standing still for 0.5 s), gt.csv.
void WriteSite(const TempDir& dir) {
  json site;
  for (const char* v : kViews) {
    const auto cal = dir.path() / (std::string(v) + ".json");
    RunResult r =
        RunCampos({"calibration", "import", "--opencv-intrinsics",
                   kWildtrackData + "intrinsic_zero/intr_" + v + ".xml", "--opencv-extrinsics",
                   kWildtrackData + "extrinsic/extr_" + v + ".xml", "--extrinsics-unit", "cm",
                   "--image-size", "1920x1080", "--out", cal.string()});
    ASSERT_EQ(r.exit_code, 0) << r.output;
    site["cameras"].push_back({{"name", v}, {"calibration_file", cal.filename().string()}});
  }
  std::ofstream(dir.path() / "site.json") << site.dump();
  std::filesystem::create_directories(dir.path() / "detections");
  json people = json::parse(ReadFile(kWildtrackData + "00000000.json"));
  std::vector<std::ofstream> det;
  for (const char* v : kViews)
    det.emplace_back(dir.path() / "detections" / (std::string(v) + ".txt"));
  std::ofstream gt(dir.path() / "gt.csv");
  gt << "frame,id,x,y\n";
  for (int frame = 1; frame <= 2; ++frame) {
    for (const auto& p : people) {
      const int pos = p["positionID"].get<int>();
      gt << frame << "," << p["personID"].get<int>() << "," << -3.0 + 0.025 * (pos % 480) << ","
         << -9.0 + 0.025 * (pos / 480) << "\n";
      for (const auto& view : p["views"]) {
        const int v = view["viewNum"].get<int>();
        const double l = view["xmin"].get<double>();
        const double t = view["ymin"].get<double>();
        const double r = view["xmax"].get<double>();
        const double b = view["ymax"].get<double>();
        if (l < 0 || r <= l) continue;
        det[static_cast<std::size_t>(v)] << frame << ",-1," << l << "," << t << "," << r - l << ","
                                         << b - t << ",1,-1,-1,-1\n";
      }
    }
  }
}

TEST(FuseCommand, WildtrackFrameZeroLandsWherePeopleStand) {
  TempDir dir;
  WriteSite(dir);
  const auto world = dir.path() / "world.csv";
  RunResult fused =
      RunCampos({"fuse", "--site", (dir.path() / "site.json").string(), "--detections",
                 (dir.path() / "detections").string(), "--fps", "2", "--out", world.string()});
  ASSERT_EQ(fused.exit_code, 0) << fused.output;
  EXPECT_THAT(fused.output, HasSubstr("7 cameras"));
  const std::string rows = ReadFile(world);
  EXPECT_THAT(rows, HasSubstr("\n2,"));
  RunResult eval = RunCampos(
      {"eval", "ground", "--gt", (dir.path() / "gt.csv").string(), "--pred", world.string()});
  ASSERT_EQ(eval.exit_code, 0) << eval.output;
  json m = json::parse(eval.output);
  // Frame 1 confirms the tracks (2 hits); frame 2 is scored fully.
  EXPECT_GT(m["precision"].get<double>(), 0.9);
  EXPECT_LT(m["median_error_m"].get<double>(), 0.12);
  EXPECT_GT(m["num_matches"].get<long>(), 15);
  EXPECT_EQ(m["num_switches"].get<long>(), 0);  // nobody moved: every id is kept
}

// A simulated scene (3 cameras, 3 people walking, 25 s at 10 frames/s, 480x360) whose exact
// truth scores fusion twice: from its true boxes, and end to end from its rendered videos through
// `campos detect`.
TEST(FuseCommand, SimulatedSceneFromTrueBoxesAndFromOurDetector) {
  TempDir dir;
  const std::string sim = dir.File("sim");
  RunResult made =
      RunCampos({"simulate", "--out", sim, "--cameras", "3", "--targets", "3", "--seconds", "25",
                 "--fps", "10", "--size", "480x360", "--seed", "5"});
  ASSERT_EQ(made.exit_code, 0) << made.output;
  auto fuse_and_score = [&](const std::string& detections, const std::string& frames) {
    const std::string world =
        dir.File("world-" + std::filesystem::path(detections).filename().string() + ".csv");
    RunResult fused = RunCampos({"fuse", "--site", sim + "/site.json", "--detections", detections,
                                 "--fps", "10", "--out", world});
    EXPECT_EQ(fused.exit_code, 0) << fused.output;
    std::vector<std::string> eval = {"eval",   "ground", "--gt", sim + "/gt/world.csv",
                                     "--pred", world};
    if (!frames.empty()) eval.insert(eval.end(), {"--frames", frames});
    RunResult scored = RunCampos(eval);
    EXPECT_EQ(scored.exit_code, 0) << scored.output;
    return json::parse(scored.output);
  };
  json truth = fuse_and_score(sim + "/gt", "");
  EXPECT_GT(truth["moda"].get<double>(), 0.9);
  EXPECT_LT(truth["median_error_m"].get<double>(), 0.06);

  std::filesystem::create_directories(dir.File("detections"));
  for (const char* camera : {"cam1", "cam2", "cam3"}) {
    RunResult d = RunCampos({"detect", sim + "/" + camera + ".mp4", "--detector", "motion", "--out",
                             dir.File("detections/" + std::string(camera) + ".txt")});
    ASSERT_EQ(d.exit_code, 0) << d.output;
  }
  // After the background model's 15 s warm-up.
  json detected = fuse_and_score(dir.File("detections"), "151-250");
  EXPECT_GT(detected["precision"].get<double>(), 0.6);
  EXPECT_GT(detected["num_matches"].get<long>(), 80);
  EXPECT_LT(detected["median_error_m"].get<double>(), 0.1);
}

TEST(FuseCommand, BadInputIsRefusedWithTheReason) {
  TempDir dir;
  RunResult none = RunCampos({"fuse", "--site", "/no/such/site.json", "--detections", "/tmp"});
  EXPECT_EQ(none.exit_code, 1);
  EXPECT_THAT(none.output, HasSubstr("cannot read"));
  std::ofstream(dir.path() / "site.json") << R"({"cameras": [{"name": "a", "calibration": {}}]})";
  RunResult bad = RunCampos(
      {"fuse", "--site", (dir.path() / "site.json").string(), "--detections", dir.path().string()});
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_THAT(bad.output, HasSubstr("/cameras/0"));
  EXPECT_THAT(bad.output, HasSubstr("/image_size"));
  EXPECT_EQ(RunCampos({"fuse", "--site", "x.json"}).exit_code, 2);
  EXPECT_EQ(RunCampos({"fuse", "--site", "x", "--detections", "y", "--fps", "0"}).exit_code, 2);
  std::ofstream(dir.path() / "gt.csv") << "1,1,0,0\n";
  std::ofstream(dir.path() / "bad.csv") << "1,1,zero,0\n";
  RunResult e = RunCampos({"eval", "ground", "--gt", (dir.path() / "gt.csv").string(), "--pred",
                           (dir.path() / "bad.csv").string()});
  EXPECT_EQ(e.exit_code, 1);
  EXPECT_THAT(e.output, HasSubstr("line 1"));
  EXPECT_EQ(RunCampos({"eval", "ground", "--gt", "a", "--pred", "b", "--radius", "-1"}).exit_code,
            2);
}

}  // namespace
}  // namespace campos::testing
