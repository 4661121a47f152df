// The calibration commands on real calibrations (PETS 2009's Tsai files and reference points,
// WILDTRACK's OpenCV files, OpenCV's chessboard photos; tests/data/calib/SOURCE.md): import,
// solve, project, and the refusal of bad input without touching an existing output file.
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

const std::string kCalibData = TestDataDir() + "/calib/";

// View_001's reference ground points as u,v,x,y,z rows in metres (valid ones only).
std::filesystem::path WritePetsPoints(const TempDir& dir) {
  std::ifstream in(kCalibData + "pets2009/tsai_reference_world_to_image.csv");
  std::ofstream out(dir.path() / "points.csv");
  out << "u,v,x,y,z\n";
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    int view = 0;
    int valid = 0;
    double x = 0, y = 0, z = 0, u = 0, v = 0;
    if (std::sscanf(line.c_str(), "%d,%lf,%lf,%lf,%lf,%lf,%d", &view, &x, &y, &z, &u, &v, &valid) ==
            7 &&
        view == 1 && valid == 1) {
      out << u << "," << v << "," << x / 1000 << "," << y / 1000 << "," << z / 1000 << "\n";
    }
  }
  return dir.path() / "points.csv";
}

TEST(CalibrateCommand, TsaiImportAndPointsSolveAgreeOnPets) {
  TempDir dir;
  const auto points = WritePetsPoints(dir);
  const auto tsai = dir.path() / "tsai.json";
  RunResult imported =
      RunCampos({"calibration", "import", "--tsai", kCalibData + "pets2009/View_001.xml", "--check",
                 points.string(), "--out", tsai.string()});
  ASSERT_EQ(imported.exit_code, 0) << imported.output;
  json report = json::parse(imported.output);
  EXPECT_LT(report["quality"]["rms_px"].get<double>(), 0.01);  // the reference, reproduced
  json cal = json::parse(ReadFile(tsai));
  EXPECT_EQ(cal["version"], 1);
  EXPECT_EQ(cal["distortion"]["model"], "tsai");

  // Unknown focal length, ground points only: close to Tsai's camera.
  const auto solved = dir.path() / "solved.json";
  RunResult r = RunCampos({"calibrate", "points", "--image-size", "768x576", "--correspondences",
                           points.string(), "--out", solved.string()});
  ASSERT_EQ(r.exit_code, 0) << r.output;
  json s = json::parse(ReadFile(solved));
  double d2 = 0;
  for (int i = 0; i < 3; ++i) {
    double d = s["camera_centre_m"][i].get<double>() - cal["camera_centre_m"][i].get<double>();
    d2 += d * d;
  }
  EXPECT_LT(std::sqrt(d2), 0.5);
  EXPECT_NEAR(s["intrinsics"]["fx"].get<double>(), cal["intrinsics"]["fy"].get<double>(), 30);
  EXPECT_THAT(s["summary"]["message"].get<std::string>(), HasSubstr("focal length"));

  // Known intrinsics: the pose is Tsai's to the millimetre.
  RunResult pose = RunCampos({"calibrate", "points", "--image-size", "768x576", "--correspondences",
                              points.string(), "--intrinsics", tsai.string()});
  ASSERT_EQ(pose.exit_code, 0) << pose.output;
  json p = json::parse(pose.output);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(p["calibration"]["camera_centre_m"][i].get<double>(),
                cal["camera_centre_m"][i].get<double>(), 1e-3);
  }
}

// PETS View_001's published calibration, imported into DIR/tsai.json; empty when that failed.
std::filesystem::path ImportPetsView001(const TempDir& dir) {
  const auto tsai = dir.path() / "tsai.json";
  RunResult r = RunCampos({"calibration", "import", "--tsai", kCalibData + "pets2009/View_001.xml",
                           "--out", tsai.string()});
  EXPECT_EQ(r.exit_code, 0) << r.output;
  return r.exit_code == 0 ? tsai : std::filesystem::path();
}

TEST(CalibrateCommand, ProjectMapsPixelsToTheGroundAndBack) {
  TempDir dir;
  const auto tsai = ImportPetsView001(dir);
  ASSERT_FALSE(tsai.empty());
  // First reference row: (-4212.426, -7431.976, 0) mm <-> (514.7109, 232.8581) px.
  std::ofstream(dir.path() / "px.txt") << "514.7109,232.8581\n400,-3000\n";
  RunResult fwd = RunCampos(
      {"project", "--calibration", tsai.string(), "--in", (dir.path() / "px.txt").string()});
  EXPECT_EQ(fwd.exit_code, 1);  // the second pixel is above the horizon
  EXPECT_THAT(fwd.output, HasSubstr("-4.2124,-7.4320"));
  EXPECT_THAT(fwd.output, HasSubstr("line 2: the pixel is on or above the horizon"));
  EXPECT_THAT(fwd.output, HasSubstr("nan,nan"));
  std::ofstream(dir.path() / "xy.txt") << "-4.212426,-7.431976\n";
  RunResult inv = RunCampos({"project", "--calibration", tsai.string(), "--inverse", "--in",
                             (dir.path() / "xy.txt").string()});
  ASSERT_EQ(inv.exit_code, 0) << inv.output;
  EXPECT_THAT(inv.output, HasSubstr("514.711,232.858"));
}

// The paper's check: a known length measured through the calibration.
TEST(CalibrateCommand, KnownSegmentsAreMeasured) {
  TempDir dir;
  // Two PETS reference ground points 5.7280 m apart, and a row that is not a segment.
  std::ofstream(dir.path() / "seg.csv") << "u1,v1,u2,v2,length_m,kind,name\n"
                                           "514.7109,232.8581,426.6289,303.9113,5.7280,ground,ab\n";
  RunResult r = RunCampos({"calibration", "import", "--tsai", kCalibData + "pets2009/View_001.xml",
                           "--segments", (dir.path() / "seg.csv").string()});
  ASSERT_EQ(r.exit_code, 0) << r.output;
  json j = json::parse(r.output);
  ASSERT_EQ(j["quality"]["segments"].size(), 1u);
  EXPECT_EQ(j["quality"]["segments"][0]["name"], "ab");
  EXPECT_NEAR(j["quality"]["segments"][0]["measured_m"].get<double>(), 5.7280, 1e-3);
  std::ofstream(dir.path() / "bad.csv") << "1,2,3,4,-1\n";
  RunResult bad =
      RunCampos({"calibration", "import", "--tsai", kCalibData + "pets2009/View_001.xml",
                 "--segments", (dir.path() / "bad.csv").string()});
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_THAT(bad.output, HasSubstr("line 1: the length must be positive"));
}

TEST(CalibrateCommand, WildtrackOpenCvImportInCentimetres) {
  TempDir dir;
  const auto out = dir.path() / "cvlab1.json";
  RunResult r =
      RunCampos({"calibration", "import", "--opencv-intrinsics",
                 kCalibData + "wildtrack/intrinsic_zero/intr_CVLab1.xml", "--opencv-extrinsics",
                 kCalibData + "wildtrack/extrinsic/extr_CVLab1.xml", "--extrinsics-unit", "cm",
                 "--image-size", "1920x1080", "--out", out.string()});
  ASSERT_EQ(r.exit_code, 0) << r.output;
  json c = json::parse(ReadFile(out));
  const double height = c["camera_centre_m"][2].get<double>();
  EXPECT_GT(height, 1.0);  // a camera mounted a few metres up, in metres
  EXPECT_LT(height, 5.0);
}

// PETS View_001's camera without its lens distortion: world lines along X, Y and Z projected
// through it (by `campos project --inverse`) are drawn as vanishing lines, and the fast
// calibration must find that camera again.
TEST(CalibrateCommand, VanishingLinesRecoverTheCameraTheyWereDrawnWith) {
  TempDir dir;
  const auto tsai = ImportPetsView001(dir);
  ASSERT_FALSE(tsai.empty());
  json cam = json::parse(ReadFile(tsai));
  cam["distortion"] = {{"model", "none"}};
  cam["intrinsics"]["fx"] = cam["intrinsics"]["fy"];  // square pixels, as the method assumes
  cam["intrinsics"]["cx"] = 383.5;
  cam["intrinsics"]["cy"] = 287.5;
  const auto pinhole = dir.path() / "pinhole.json";
  std::ofstream(pinhole) << cam.dump();
  // The world origin of the lines: a point the camera sees, here the PETS reference point 1.
  const double ox = -4.212426;
  const double oy = -7.431976;
  std::ostringstream world;
  world << ox << "," << oy << ",0\n";  // the origin
  for (int k = 0; k < 3; ++k) {        // x lines, y lines at three offsets; 4 m long
    world << ox << "," << oy + 2 * k << ",0\n" << ox + 4 << "," << oy + 2 * k << ",0\n";
    world << ox + 2 * k << "," << oy << ",0\n" << ox + 2 * k << "," << oy + 4 << ",0\n";
  }
  world << ox + 4 << "," << oy << ",0\n";  // the reference: 4 m along X
  std::ofstream(dir.path() / "world.txt") << world.str();
  RunResult px = RunCampos({"project", "--calibration", pinhole.string(), "--inverse", "--in",
                            (dir.path() / "world.txt").string()});
  ASSERT_EQ(px.exit_code, 0) << px.output;
  std::vector<std::pair<double, double>> p;
  std::istringstream rows(px.output);
  double u = 0;
  double v = 0;
  char comma = 0;
  while (rows >> u >> comma >> v) p.emplace_back(u, v);
  ASSERT_EQ(p.size(), 14u);
  json lines;
  lines["origin_px"] = {p[0].first, p[0].second};
  for (int k = 0; k < 3; ++k) {
    const auto& a = p[1 + 4 * k];
    const auto& b = p[2 + 4 * k];
    const auto& c = p[3 + 4 * k];
    const auto& d = p[4 + 4 * k];
    lines["x"].push_back({a.first, a.second, b.first, b.second});
    lines["y"].push_back({c.first, c.second, d.first, d.second});
  }
  lines["reference"] = {{"axis", "x"},
                        {"segment_px", {{p[0].first, p[0].second}, {p[13].first, p[13].second}}},
                        {"length_m", 4.0}};
  std::ofstream(dir.path() / "lines.json") << lines.dump();
  RunResult r = RunCampos({"calibrate", "vanishing", "--image-size", "768x576", "--lines",
                           (dir.path() / "lines.json").string()});
  ASSERT_EQ(r.exit_code, 0) << r.output;
  json out = json::parse(r.output.substr(0, r.output.rfind('}') + 1));
  EXPECT_EQ(out["vanishing"]["vanishing_points"].size(), 2u);
  EXPECT_NEAR(out["calibration"]["intrinsics"]["fx"].get<double>(),
              cam["intrinsics"]["fx"].get<double>(), 0.5);
  // The world frame of the lines is the PETS frame shifted to the origin point.
  EXPECT_NEAR(out["calibration"]["camera_centre_m"][0].get<double>(),
              cam["camera_centre_m"][0].get<double>() - ox, 0.01);
  EXPECT_NEAR(out["calibration"]["camera_centre_m"][1].get<double>(),
              cam["camera_centre_m"][1].get<double>() - oy, 0.01);
  EXPECT_NEAR(out["calibration"]["camera_centre_m"][2].get<double>(),
              cam["camera_centre_m"][2].get<double>(), 0.01);

  std::ofstream(dir.path() / "bad.json") << R"({"x": [[0, 0, 10, 0]], "y": []})";
  RunResult bad = RunCampos({"calibrate", "vanishing", "--image-size", "1280x720", "--lines",
                             (dir.path() / "bad.json").string()});
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_THAT(bad.output, HasSubstr("/origin_px"));
  EXPECT_THAT(bad.output, HasSubstr("/reference"));
}

TEST(CalibrateCommand, ChessboardPhotosGiveTheKnownIntrinsics) {
  TempDir dir;
  std::vector<std::string> args = {"calibrate", "chessboard", "--board",
                                   "9x6",       "--square",   "0.025"};
  for (int i : {1, 2, 3, 4, 5, 6, 7, 8, 9, 11, 12, 13, 14}) {
    char name[32];
    std::snprintf(name, sizeof name, "left%02d.jpg", i);
    args.push_back(kCalibData + "chessboard/" + name);
  }
  args.push_back("--out");
  args.push_back((dir.path() / "cam.json").string());
  RunResult r = RunCampos(args);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  json c = json::parse(ReadFile(dir.path() / "cam.json"));
  EXPECT_NEAR(c["intrinsics"]["fx"].get<double>(), 535.9157, 0.6);  // left_intrinsics.yml
  EXPECT_NEAR(c["summary"]["final_rms_px"].get<double>(), 0.39259, 0.01);
  EXPECT_EQ(c["distortion"]["model"], "opencv");
}

TEST(CalibrateCommand, BadInputIsRefusedAndAnExistingOutputIsKept) {
  TempDir dir;
  const auto out = dir.path() / "cal.json";
  std::ofstream(out) << "precious";
  std::ofstream(dir.path() / "bad.csv") << "u,v,x,y,z\n10,20,1,2,0\n30,forty,1,2,0\n";
  RunResult r = RunCampos({"calibrate", "points", "--image-size", "768x576", "--correspondences",
                           (dir.path() / "bad.csv").string(), "--out", out.string()});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.output, HasSubstr("line 3: field 2 is not a number"));
  EXPECT_EQ(ReadFile(out), "precious");
  std::ofstream(dir.path() / "few.csv") << "10,20,1,2,0\n30,40,1,3,0\n";
  RunResult few = RunCampos({"calibrate", "points", "--image-size", "768x576", "--correspondences",
                             (dir.path() / "few.csv").string(), "--out", out.string()});
  EXPECT_EQ(few.exit_code, 1);
  EXPECT_THAT(few.output, HasSubstr("at least 4"));
  EXPECT_EQ(ReadFile(out), "precious");
  EXPECT_EQ(RunCampos({"calibrate", "points", "--image-size", "big"}).exit_code, 2);
  EXPECT_EQ(RunCampos({"calibrate", "sideways"}).exit_code, 2);
  RunResult both = RunCampos({"calibration", "import", "--tsai", "a.xml", "--homography", "h.txt"});
  EXPECT_EQ(both.exit_code, 2);
  EXPECT_THAT(both.output, HasSubstr("one of"));
  std::ofstream(dir.path() / "cal2.json") << R"({"version": 1})";
  RunResult broken = RunCampos({"project", "--calibration", (dir.path() / "cal2.json").string()});
  EXPECT_EQ(broken.exit_code, 1);
  EXPECT_THAT(broken.output, HasSubstr("/image_size"));
}

}  // namespace
}  // namespace campos::testing
