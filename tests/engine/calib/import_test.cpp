// The importers against real files: the 8 PETS 2009 Tsai calibrations reproduce a reference Tsai
// implementation's test vectors, the 7 WILDTRACK OpenCV calibrations put annotated people where
// the dataset says they stand, and OpenCV's sample YAML reads as written. Plus the error cases,
// each with a message naming what is wrong. Fixtures: tests/data/calib (see SOURCE.md there).
#include "engine/calib/import.hpp"
#include "engine/calib/points_solver.hpp"
#include "tests/support/test_paths.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "tests/support/read_file.hpp"

namespace campos::engine::calib {
namespace {

using ::campos::testing::ReadFile;

using ::testing::HasSubstr;

const std::string kData = campos::testing::TestDataDir() + "/calib/";

std::string PetsView(int view) {
  char name[32];
  std::snprintf(name, sizeof(name), "View_%03d.xml", view);
  return name;
}

Calibration ImportPetsOrDie(int view) {
  const std::string name = PetsView(view);
  auto c = ImportTsaiXml(ReadFile(kData + "pets2009/" + name), name);
  EXPECT_TRUE(c.ok()) << c.status().message();
  return c.ok() ? *c : Calibration{};
}

// The numeric rows of a CSV whose comment lines start with '#'.
std::vector<std::vector<double>> ReadCsv(const std::string& path) {
  std::vector<std::vector<double>> rows;
  std::istringstream in(ReadFile(path));
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::vector<double> row;
    std::istringstream fields(line);
    std::string field;
    while (std::getline(fields, field, ',')) row.push_back(std::stod(field));
    rows.push_back(row);
  }
  return rows;
}

// ---------------------------------------------------------------------------------------------
// Tsai (PETS 2009)

TEST(TsaiImport, ParametersOfView001) {
  auto p = ParseTsaiXml(ReadFile(kData + "pets2009/View_001.xml"), "View_001.xml");
  ASSERT_TRUE(p.ok()) << p.status().message();
  EXPECT_EQ(p->width, 768);
  EXPECT_EQ(p->height, 576);
  EXPECT_DOUBLE_EQ(p->ncx, 795);
  EXPECT_DOUBLE_EQ(p->nfx, 752);
  EXPECT_DOUBLE_EQ(p->dx, 4.85e-3);
  EXPECT_DOUBLE_EQ(p->dy, 4.65e-3);
  EXPECT_DOUBLE_EQ(p->dpx, 5.1273271277e-03);
  EXPECT_DOUBLE_EQ(p->dpy, 4.65e-3);
  EXPECT_DOUBLE_EQ(p->focal, 5.5549183034e+00);
  EXPECT_DOUBLE_EQ(p->kappa1, 5.1113043639e-03);
  EXPECT_DOUBLE_EQ(p->cx, 3.2422149053e+02);
  EXPECT_DOUBLE_EQ(p->cy, 2.8256650051e+02);
  EXPECT_DOUBLE_EQ(p->sx, 1.0937855397e+00);
  EXPECT_DOUBLE_EQ(p->tx, 8.2873214225e+02);
  EXPECT_DOUBLE_EQ(p->ty, -3.1754796051e+03);
  EXPECT_DOUBLE_EQ(p->tz, 3.5469298547e+04);
  EXPECT_DOUBLE_EQ(p->rx, 2.0405458695e+00);
  EXPECT_DOUBLE_EQ(p->ry, -8.9337703748e-01);
  EXPECT_DOUBLE_EQ(p->rz, -4.3056124791e-01);
  // The file's dpx is Tsai's dx ncx / nfx.
  EXPECT_NEAR(p->dpx, p->dx * p->ncx / p->nfx, 1e-12);

  const Calibration c = ImportPetsOrDie(1);
  EXPECT_EQ(c.source, "tsai View_001.xml");
  EXPECT_EQ(c.ground_z_m, 0);
  const CameraModel& cam = c.camera;
  EXPECT_EQ(cam.image_size, cv::Size(768, 576));
  EXPECT_EQ(cam.distortion.model, DistortionModel::kTsai);
  EXPECT_DOUBLE_EQ(cam.intrinsics.fx, p->sx * p->focal / p->dpx);
  EXPECT_DOUBLE_EQ(cam.intrinsics.fy, p->focal / p->dpy);
  EXPECT_DOUBLE_EQ(cam.intrinsics.cx, p->cx);
  EXPECT_DOUBLE_EQ(cam.intrinsics.cy, p->cy);
  EXPECT_EQ(cam.intrinsics.skew, 0);
  EXPECT_DOUBLE_EQ(cam.distortion.k1, p->kappa1 * p->focal * p->focal);
  EXPECT_NEAR(cam.translation.z(), 35.469298547, 1e-12);  // metres
}

// Every valid reference vector of all 8 views, world (mm) to image, to 0.01 px.
TEST(TsaiImport, ReproducesReferenceWorldToImageAllViews) {
  const auto rows = ReadCsv(kData + "pets2009/tsai_reference_world_to_image.csv");
  ASSERT_EQ(rows.size(), 384u);
  std::map<int, Calibration> views;
  for (int v = 1; v <= 8; ++v) views[v] = ImportPetsOrDie(v);
  std::map<int, double> max_error;
  std::map<int, int> checked;
  for (const auto& r : rows) {
    ASSERT_EQ(r.size(), 7u);
    if (r[6] != 1) continue;
    const int view = static_cast<int>(r[0]);
    const Eigen::Vector3d world = Eigen::Vector3d(r[1], r[2], r[3]) / 1000.0;
    auto pixel = views.at(view).camera.Project(world);
    ASSERT_TRUE(pixel.ok()) << "view " << view << ": " << pixel.status().message();
    const double e = (*pixel - Eigen::Vector2d(r[4], r[5])).norm();
    EXPECT_LT(e, 0.01) << "view " << view << " world " << world.transpose();
    max_error[view] = std::max(max_error[view], e);
    ++checked[view];
  }
  double overall = 0;
  for (int v = 1; v <= 8; ++v) {
    EXPECT_GE(checked[v], 28) << "view " << v;
    std::printf("[ measure  ] Tsai world->image View_%03d: %d points, max error %.2e px\n", v,
                checked[v], max_error[v]);
    overall = std::max(overall, max_error[v]);
  }
  RecordProperty("max_world_to_image_error_px", std::to_string(overall));
}

// The reference back-projection of every GT foot pixel of View_001 to Z = 0, to 1 cm.
TEST(TsaiImport, ReproducesReferenceFootToWorldView001) {
  const auto rows = ReadCsv(kData + "pets2009/tsai_reference_foot_to_world_frames_0-449.csv");
  ASSERT_GT(rows.size(), 2500u);
  const Calibration c = ImportPetsOrDie(1);
  double max_error = 0;
  for (const auto& r : rows) {
    ASSERT_EQ(r.size(), 6u);
    auto ground = c.camera.BackProjectToPlane(Eigen::Vector2d(r[2], r[3]), c.ground_z_m);
    ASSERT_TRUE(ground.ok()) << ground.status().message();
    EXPECT_NEAR(ground->z(), 0, 1e-9);
    const double e = (ground->head<2>() - Eigen::Vector2d(r[4], r[5]) / 1000.0).norm();
    EXPECT_LT(e, 0.01) << "frame " << r[0] << " id " << r[1];
    max_error = std::max(max_error, e);
  }
  std::printf("[ measure  ] Tsai foot->world View_001: %zu points, max error %.2e m\n", rows.size(),
              max_error);
  RecordProperty("max_foot_to_world_error_m", std::to_string(max_error));
}

const char kMinimalTsai[] =
    "<Camera name=\"x\">\n"
    "<Geometry width=\"768\" height=\"576\" ncx=\"795\" nfx=\"752\" dx=\"0.00485\" "
    "dy=\"0.00465\" dpx=\"0.0051273271277\" dpy=\"0.00465\"/>\n"
    "<Intrinsic focal=\"5.5\" kappa1=\"0.005\" cx=\"324\" cy=\"282\" sx=\"1.09\"/>\n"
    "<Extrinsic tx=\"800\" ty=\"-3000\" tz=\"35000\" rx=\"2.04\" ry=\"-0.89\" rz=\"-0.43\"/>\n"
    "</Camera>\n";

std::string Replace(std::string text, const std::string& from, const std::string& to) {
  const size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

TEST(TsaiImport, ToleratesLayoutCommentsAndQuotes) {
  auto base = ImportTsaiXml(kMinimalTsai, "a.xml");
  ASSERT_TRUE(base.ok()) << base.status().message();
  // Attributes reordered, single quotes, whitespace around '=', a comment hiding a decoy.
  const std::string odd =
      "<?xml version='1.0'?>\n<!-- <Geometry width=\"1\"/> -->\n<Camera>\n"
      "<Extrinsic rz='-0.43' ry = '-0.89' rx='2.04' tz='35000' ty='-3000' tx='800' />\n"
      "<Intrinsic\n  sx=\"1.09\"\n  cy=\" 282 \" cx=\"+324\" kappa1=\"5e-3\" focal=\"5.5\">"
      "</Intrinsic>\n"
      "<Geometry dpy='0.00465' dpx='0.0051273271277' dy='0.00465' dx='0.00485' nfx='752' "
      "ncx='795' height='576' width='768'/>\n</Camera>";
  auto c = ImportTsaiXml(odd, "b.xml");
  ASSERT_TRUE(c.ok()) << c.status().message();
  EXPECT_TRUE(c->camera.K().isApprox(base->camera.K()));
  EXPECT_DOUBLE_EQ(c->camera.distortion.k1, base->camera.distortion.k1);
  EXPECT_TRUE(c->camera.rotation.isApprox(base->camera.rotation));
  EXPECT_EQ(c->source, "tsai b.xml");
}

TEST(TsaiImport, DerivesDpxWhenAbsent) {
  auto c = ImportTsaiXml(Replace(kMinimalTsai, "dpx=\"0.0051273271277\" ", ""), "a.xml");
  ASSERT_TRUE(c.ok()) << c.status().message();
  EXPECT_NEAR(c->camera.intrinsics.fx, 1.09 * 5.5 / (0.00485 * 795 / 752), 1e-9);
  auto none = ImportTsaiXml(
      Replace(Replace(kMinimalTsai, "dpx=\"0.0051273271277\" ", ""), "dx=\"0.00485\" ", ""),
      "a.xml");
  ASSERT_FALSE(none.ok());
  EXPECT_THAT(none.status().message(), HasSubstr("'dpx'"));
}

TEST(TsaiImport, MissingAttributeIsNamed) {
  auto c = ImportTsaiXml(Replace(kMinimalTsai, "kappa1=\"0.005\" ", ""), "View_009.xml");
  ASSERT_FALSE(c.ok());
  EXPECT_EQ(c.status().code(), StatusCode::kInvalidArgument);
  EXPECT_THAT(c.status().message(), HasSubstr("View_009.xml"));
  EXPECT_THAT(c.status().message(), HasSubstr("<Intrinsic>"));
  EXPECT_THAT(c.status().message(), HasSubstr("'kappa1'"));
  auto no_rz = ImportTsaiXml(Replace(kMinimalTsai, " rz=\"-0.43\"", ""), "v.xml");
  ASSERT_FALSE(no_rz.ok());
  EXPECT_THAT(no_rz.status().message(), HasSubstr("'rz'"));
}

TEST(TsaiImport, NonNumericAttributeIsNamed) {
  for (const std::string bad : {"abc", "", "5.5mm", "1e999", "nan", "5.5 6"}) {
    auto c = ImportTsaiXml(Replace(kMinimalTsai, "focal=\"5.5\"", "focal=\"" + bad + "\""), "v");
    ASSERT_FALSE(c.ok()) << bad;
    EXPECT_THAT(c.status().message(), HasSubstr("'focal'")) << bad;
    EXPECT_THAT(c.status().message(), HasSubstr("not a number")) << bad;
  }
  auto w = ImportTsaiXml(Replace(kMinimalTsai, "width=\"768\"", "width=\"768.5\""), "v");
  ASSERT_FALSE(w.ok());
  EXPECT_THAT(w.status().message(), HasSubstr("'width'"));
}

TEST(TsaiImport, MalformedXmlFailsClearly) {
  struct Case {
    std::string text;
    std::string message;
  };
  const Case cases[] = {
      {"", "no <Geometry> element"},
      {"{\"camera_matrix\": 1}", "no <Geometry> element"},
      {Replace(kMinimalTsai, "<Extrinsic", "<Extrinsics"), "no <Extrinsic> element"},
      {std::string(kMinimalTsai) + "<Intrinsic focal=\"1\"/>", "more than one <Intrinsic>"},
      {Replace(kMinimalTsai, "cx=\"324\"", "cx=324"), "not quoted"},
      {Replace(kMinimalTsai, "cx=\"324\"", "cx=\"324\" cx=\"325\""), "given twice"},
      {Replace(kMinimalTsai, "cy=\"282\"", "cy"), "no '='"},
      {Replace(kMinimalTsai, "sx=\"1.09\"", "sx=\"1.09"), "malformed <Intrinsic>"},
      {"<Geometry width=\"768\"", "never closed"},
      {std::string("<!-- ") + kMinimalTsai, "comment"},
  };
  for (const Case& c : cases) {
    auto r = ImportTsaiXml(c.text, "bad.xml");
    ASSERT_FALSE(r.ok()) << c.text;
    EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
    EXPECT_THAT(r.status().message(), HasSubstr(c.message)) << c.text;
    EXPECT_THAT(r.status().message(), HasSubstr("bad.xml"));
  }
}

// Found by tests/fuzz/fuzz_calibration_import: the importers took image sides up to 10^6 pixels,
// but the calibration JSON campos writes them to reads at most kMaxImageSidePx, so an imported
// file could not be read back (nor uploaded).
TEST(TsaiImport, ImageSidesAreThoseTheCalibrationJsonReads) {
  auto at_limit = ImportTsaiXml(Replace(kMinimalTsai, "width=\"768\"", "width=\"100000\""), "v");
  ASSERT_TRUE(at_limit.ok()) << at_limit.status().message();
  EXPECT_EQ(at_limit->camera.image_size.width, kMaxImageSidePx);
  auto wide = ImportTsaiXml(Replace(kMinimalTsai, "width=\"768\"", "width=\"200000\""), "v");
  ASSERT_FALSE(wide.ok());
  EXPECT_THAT(wide.status().message(), HasSubstr("'width'"));
  EXPECT_THAT(wide.status().message(), HasSubstr("1 to 100000"));

  const std::string yaml =
      "%YAML:1.0\n---\nimage_width: 200000\nimage_height: 480\n"
      "camera_matrix: [500, 0, 320, 0, 500, 240, 0, 0, 1]\n";
  auto opencv = ImportOpenCv(yaml, "");
  ASSERT_FALSE(opencv.ok());
  EXPECT_THAT(opencv.status().message(), HasSubstr("1 to 100000"));
  OpenCvImportOptions options;
  options.image_size = cv::Size(200000, 480);
  std::string why;
  EXPECT_FALSE(options.IsValid(&why));
  EXPECT_THAT(why, HasSubstr("1 to 100000"));
}

TEST(TsaiImport, NonPositiveLengthsFail) {
  for (const auto& [from, to] :
       std::vector<std::pair<std::string, std::string>>{{"focal=\"5.5\"", "focal=\"0\""},
                                                        {"dpy=\"0.00465\"", "dpy=\"-0.00465\""},
                                                        {"sx=\"1.09\"", "sx=\"0\""}}) {
    auto c = ImportTsaiXml(Replace(kMinimalTsai, from, to), "v.xml");
    ASSERT_FALSE(c.ok()) << to;
    EXPECT_THAT(c.status().message(), HasSubstr("must be positive")) << to;
  }
}

TEST(TsaiImport, ZeroKappaIsAPinhole) {
  auto c = ImportTsaiXml(Replace(kMinimalTsai, "kappa1=\"0.005\"", "kappa1=\"0\""), "v.xml");
  ASSERT_TRUE(c.ok()) << c.status().message();
  EXPECT_EQ(c->camera.distortion.model, DistortionModel::kNone);
}

// ---------------------------------------------------------------------------------------------
// OpenCV FileStorage (WILDTRACK, OpenCV's sample)

const char* const kWildtrackCameras[] = {"CVLab1", "CVLab2", "CVLab3", "CVLab4",
                                         "IDIAP1", "IDIAP2", "IDIAP3"};

Result<Calibration> ImportWildtrack(int view, const std::string& intrinsic_folder) {
  const std::string cam = kWildtrackCameras[view];
  OpenCvImportOptions options;
  options.translation_unit_m = 0.01;  // WILDTRACK is in centimetres
  options.image_size = cv::Size(1920, 1080);
  options.intrinsics_name = "intr_" + cam + ".xml";
  options.extrinsics_name = "extr_" + cam + ".xml";
  return ImportOpenCv(ReadFile(kData + "wildtrack/" + intrinsic_folder + "/intr_" + cam + ".xml"),
                      ReadFile(kData + "wildtrack/extrinsic/extr_" + cam + ".xml"), options);
}

TEST(OpenCvImport, WildtrackSevenCamerasAreSane) {
  for (int view = 0; view < 7; ++view) {
    auto zero = ImportWildtrack(view, "intrinsic_zero");
    ASSERT_TRUE(zero.ok()) << zero.status().message();
    auto original = ImportWildtrack(view, "intrinsic_original");
    ASSERT_TRUE(original.ok()) << original.status().message();
    EXPECT_EQ(zero->camera.distortion.model, DistortionModel::kNone);
    EXPECT_EQ(original->camera.distortion.model, DistortionModel::kOpenCv);
    EXPECT_LT(original->camera.distortion.k1, 0);  // barrel, as wide lenses are
    EXPECT_TRUE(zero->camera.K().isApprox(original->camera.K()));
    EXPECT_EQ(zero->camera.image_size, cv::Size(1920, 1080));
    const std::string cam = kWildtrackCameras[view];
    EXPECT_EQ(zero->source, "opencv intr_" + cam + ".xml + extr_" + cam + ".xml");

    // Cameras on the buildings around the square: a couple of metres up, within 30 m of the
    // annotated area (X in [-3, 9] m, Y in [-9, 27] m), looking down at it.
    const Eigen::Vector3d centre = zero->camera.Centre();
    std::printf("[ measure  ] WILDTRACK %s: centre (%.2f, %.2f, %.2f) m\n", cam.c_str(), centre.x(),
                centre.y(), centre.z());
    EXPECT_GT(centre.z(), 1.0) << cam;
    EXPECT_LT(centre.z(), 5.0) << cam;
    EXPECT_LT((centre.head<2>() - Eigen::Vector2d(3, 9)).norm(), 30) << cam;
    const Eigen::Vector3d forward = zero->camera.rotation.row(2).transpose();
    EXPECT_LT(forward.z(), 0) << cam << " looks up";
    // The middle of the annotated area is in front of every camera.
    auto middle = zero->camera.Project(Eigen::Vector3d(3, 9, 0));
    EXPECT_TRUE(middle.ok()) << cam;
  }
}

// A minimal reader of the annotation JSON: the integers of the keys we need, in file order.
struct Box {
  int view;
  double xmin, ymin, xmax, ymax;
};
struct Person {
  int position_id = -1;
  std::vector<Box> boxes;
};

std::vector<Person> ReadAnnotations(const std::string& text) {
  std::vector<Person> people;
  Box box{};
  size_t pos = 0;
  while ((pos = text.find('"', pos)) != std::string::npos) {
    const size_t end = text.find('"', pos + 1);
    if (end == std::string::npos) break;
    const std::string key = text.substr(pos + 1, end - pos - 1);
    pos = end + 1;
    const size_t colon = text.find_first_not_of(" \t\r\n", pos);
    if (colon == std::string::npos || text[colon] != ':') continue;
    const double value = std::strtod(text.c_str() + colon + 1, nullptr);
    if (key == "personID") {
      people.emplace_back();
    } else if (key == "positionID") {
      people.back().position_id = static_cast<int>(value);
    } else if (key == "viewNum") {
      box.view = static_cast<int>(value);
    } else if (key == "xmax") {
      box.xmax = value;
    } else if (key == "xmin") {
      box.xmin = value;
    } else if (key == "ymax") {
      box.ymax = value;
    } else if (key == "ymin") {
      box.ymin = value;
      people.back().boxes.push_back(box);  // ymin is each view's last key
    }
  }
  return people;
}

// WILDTRACK's ground truth through the imported calibrations: the bottom centre of every visible
// box of frame 0, back-projected to Z = 0, lands near the person's annotated ground position (the
// dataset README's baseline: 7-12 cm median per view), and the position projects near the foot.
TEST(OpenCvImport, WildtrackAnnotatedPeopleLandWhereTheyStand) {
  const auto people = ReadAnnotations(ReadFile(kData + "wildtrack/00000000.json"));
  ASSERT_GT(people.size(), 10u);
  for (int view = 0; view < 7; ++view) {
    auto c = ImportWildtrack(view, "intrinsic_zero");
    ASSERT_TRUE(c.ok()) << c.status().message();
    std::vector<double> ground_errors;
    std::vector<double> pixel_errors;
    for (const Person& person : people) {
      ASSERT_GE(person.position_id, 0);
      const Eigen::Vector2d truth(-3.0 + 0.025 * (person.position_id % 480),
                                  -9.0 + 0.025 * (person.position_id / 480));
      for (const Box& b : person.boxes) {
        if (b.view != view || b.xmin < 0) continue;
        // Boxes cut by the image's bottom edge have no foot in view.
        if (b.ymax >= 1079) continue;
        const Eigen::Vector2d foot((b.xmin + b.xmax) / 2, b.ymax);
        auto ground = c->camera.BackProjectToPlane(foot, 0.0);
        if (!ground.ok()) continue;
        ground_errors.push_back((ground->head<2>() - truth).norm());
        auto pixel = c->camera.Project(Eigen::Vector3d(truth.x(), truth.y(), 0));
        if (pixel.ok()) pixel_errors.push_back((*pixel - foot).norm());
      }
    }
    ASSERT_GE(ground_errors.size(), 5u) << kWildtrackCameras[view];
    auto median = [](std::vector<double> v) {
      std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
      return v[v.size() / 2];
    };
    const double ground_median = median(ground_errors);
    const double pixel_median = median(pixel_errors);
    std::printf(
        "[ measure  ] WILDTRACK %s frame 0: %zu feet, median ground error %.3f m, median "
        "foot reprojection %.1f px\n",
        kWildtrackCameras[view], ground_errors.size(), ground_median, pixel_median);
    EXPECT_LT(ground_median, 0.25) << kWildtrackCameras[view];
    EXPECT_LT(pixel_median, 40) << kWildtrackCameras[view];
  }
}

// PnP from WILDTRACK's frame 0 alone: the feet of the annotated people and their true ground
// positions recover each camera's given pose. Frame 0 has 5-30 feet per view and the annotations
// disagree with the given extrinsics by 5-21 cm in camera height even over all 200 files
// (scripts/bench-calib), so the bounds here are those of this data, not of the solver (which
// recovers synthetic poses to 1e-6, points_solver_test.cpp).
TEST(OpenCvImport, WildtrackPnPFromFootPointsRecoversTheGivenPose) {
  const auto people = ReadAnnotations(ReadFile(kData + "wildtrack/00000000.json"));
  for (int view = 0; view < 7; ++view) {
    auto c = ImportWildtrack(view, "intrinsic_zero");
    ASSERT_TRUE(c.ok()) << c.status().message();
    std::vector<Correspondence> points;
    for (const Person& person : people) {
      const Eigen::Vector3d truth(-3.0 + 0.025 * (person.position_id % 480),
                                  -9.0 + 0.025 * (person.position_id / 480), 0);
      for (const Box& b : person.boxes) {
        if (b.view != view || b.xmin < 0 || b.ymax >= 1079) continue;
        points.push_back({{(b.xmin + b.xmax) / 2, b.ymax}, truth, ""});
      }
    }
    ASSERT_GE(points.size(), 5u) << kWildtrackCameras[view];
    PointsOptions o;
    o.ransac = true;
    o.ransac_threshold_px = 10;
    auto solved = SolvePose(c->camera, points, o);
    ASSERT_TRUE(solved.ok()) << solved.status().message();
    const double centre_m = (solved->calibration.camera.Centre() - c->camera.Centre()).norm();
    const double degrees =
        RotationAngleDegrees(solved->calibration.camera.rotation, c->camera.rotation);
    std::printf(
        "[ measure  ] WILDTRACK %s frame 0 PnP: %zu feet, centre %.3f m, rotation %.3f deg\n",
        kWildtrackCameras[view], points.size(), centre_m, degrees);
    EXPECT_LT(centre_m, 0.5) << kWildtrackCameras[view];
    EXPECT_LT(degrees, 1.0) << kWildtrackCameras[view];
  }
}

TEST(OpenCvImport, OpenCvSampleYaml) {
  OpenCvImportOptions options;
  options.intrinsics_name = "left_intrinsics.yml";
  auto c = ImportOpenCv(ReadFile(kData + "chessboard/left_intrinsics.yml"), "", options);
  ASSERT_TRUE(c.ok()) << c.status().message();
  const CameraModel& cam = c->camera;
  EXPECT_EQ(cam.image_size, cv::Size(640, 480));  // from image_width, image_height
  EXPECT_DOUBLE_EQ(cam.intrinsics.fx, 5.3591573396163199e+02);
  EXPECT_DOUBLE_EQ(cam.intrinsics.fy, 5.3591573396163199e+02);
  EXPECT_DOUBLE_EQ(cam.intrinsics.cx, 3.4228315473308373e+02);
  EXPECT_DOUBLE_EQ(cam.intrinsics.cy, 2.3557082909788173e+02);
  EXPECT_EQ(cam.intrinsics.skew, 0);
  EXPECT_EQ(cam.distortion.model, DistortionModel::kOpenCv);
  EXPECT_DOUBLE_EQ(cam.distortion.k1, -2.6637260909660682e-01);
  EXPECT_DOUBLE_EQ(cam.distortion.k2, -3.8588898922304653e-02);
  EXPECT_DOUBLE_EQ(cam.distortion.p1, 1.7831947042852964e-03);
  EXPECT_DOUBLE_EQ(cam.distortion.p2, -2.8122100441115472e-04);
  EXPECT_DOUBLE_EQ(cam.distortion.k3, 2.3839153080878486e-01);
  EXPECT_TRUE(cam.rotation.isIdentity());  // no extrinsics: identity pose
  EXPECT_TRUE(cam.translation.isZero());
  EXPECT_EQ(c->source, "opencv left_intrinsics.yml");

  // The image size passed in overrides the file's.
  options.image_size = cv::Size(1280, 960);
  auto resized = ImportOpenCv(ReadFile(kData + "chessboard/left_intrinsics.yml"), "", options);
  ASSERT_TRUE(resized.ok());
  EXPECT_EQ(resized->camera.image_size, cv::Size(1280, 960));
}

std::string YamlIntrinsics(const std::string& distortion) {
  return "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\n"
         "camera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n"
         "   data: [ 500., 0., 320., 0., 510., 240., 0., 0., 1. ]\n" +
         distortion;
}

std::string YamlDistortion(const std::vector<double>& values) {
  std::string s =
      "distortion_coefficients: !!opencv-matrix\n   rows: " + std::to_string(values.size()) +
      "\n   cols: 1\n   dt: d\n   data: [ ";
  for (size_t i = 0; i < values.size(); ++i) s += (i ? ", " : "") + std::to_string(values[i]);
  return s + " ]\n";
}

TEST(OpenCvImport, DistortionCoefficientCounts) {
  // Four: k3 = 0.
  auto four = ImportOpenCv(YamlIntrinsics(YamlDistortion({-0.1, 0.01, 0.001, 0.002})), "");
  ASSERT_TRUE(four.ok()) << four.status().message();
  EXPECT_EQ(four->camera.distortion.model, DistortionModel::kOpenCv);
  EXPECT_DOUBLE_EQ(four->camera.distortion.p2, 0.002);
  EXPECT_EQ(four->camera.distortion.k3, 0);
  // Five, all zero: no distortion.
  auto zeros = ImportOpenCv(YamlIntrinsics(YamlDistortion({0, 0, 0, 0, 0})), "");
  ASSERT_TRUE(zeros.ok());
  EXPECT_EQ(zeros->camera.distortion.model, DistortionModel::kNone);
  // Absent: no distortion.
  auto absent = ImportOpenCv(YamlIntrinsics(""), "");
  ASSERT_TRUE(absent.ok()) << absent.status().message();
  EXPECT_EQ(absent->camera.distortion.model, DistortionModel::kNone);
  EXPECT_DOUBLE_EQ(absent->camera.intrinsics.fy, 510);
  // Eight with the rational terms zero (as OpenCV's sample writes them): the 5-term model.
  auto eight = ImportOpenCv(YamlIntrinsics(YamlDistortion({-0.1, 0.01, 0, 0, 0.02, 0, 0, 0})), "");
  ASSERT_TRUE(eight.ok()) << eight.status().message();
  EXPECT_DOUBLE_EQ(eight->camera.distortion.k3, 0.02);
  // Eight with a rational term: unsupported, said so.
  auto rational =
      ImportOpenCv(YamlIntrinsics(YamlDistortion({-0.1, 0.01, 0, 0, 0.02, 0.3, 0, 0})), "");
  ASSERT_FALSE(rational.ok());
  EXPECT_THAT(rational.status().message(), HasSubstr("rational"));
  EXPECT_THAT(rational.status().message(), HasSubstr("coefficient 6 of 8"));
  // Three or six: not an OpenCV model.
  auto three = ImportOpenCv(YamlIntrinsics(YamlDistortion({-0.1, 0.01, 0})), "");
  ASSERT_FALSE(three.ok());
  EXPECT_THAT(three.status().message(), HasSubstr("3 values"));
}

TEST(OpenCvImport, AcceptsYamlWithoutHeaderAndSequences) {
  const std::string text =
      "camera_matrix: [500, 0, 320, 0, 500, 240, 0, 0, 1]\ndistortion_coefficients: [-0.1, 0.01, "
      "0, 0]\n";
  OpenCvImportOptions options;
  options.image_size = cv::Size(640, 480);
  auto c = ImportOpenCv(text, "rvec: [0, 0, 0.5]\ntvec: [100, 200, 300]\n", options);
  ASSERT_TRUE(c.ok()) << c.status().message();
  EXPECT_DOUBLE_EQ(c->camera.intrinsics.cx, 320);
  EXPECT_TRUE(c->camera.rotation.isApprox(RotationZ(0.5)));
  EXPECT_TRUE(c->camera.translation.isApprox(Eigen::Vector3d(100, 200, 300)));
  // A byte order mark before an XML text.
  auto bom = ImportOpenCv(
      "\xEF\xBB\xBF" + ReadFile(kData + "wildtrack/intrinsic_zero/intr_CVLab1.xml"), "", options);
  ASSERT_TRUE(bom.ok()) << bom.status().message();
  EXPECT_DOUBLE_EQ(bom->camera.intrinsics.fx, 1743.4478759765625);
}

TEST(OpenCvImport, ExtrinsicsAsMatricesAndUnits) {
  const std::string intrinsics = YamlIntrinsics("");
  const std::string extrinsics =
      "<?xml version=\"1.0\"?>\n<opencv_storage>\n"
      "<rvec type_id=\"opencv-matrix\"><rows>3</rows><cols>1</cols><dt>d</dt>"
      "<data>0.1 -0.2 0.3</data></rvec>\n"
      "<tvec type_id=\"opencv-matrix\"><rows>1</rows><cols>3</cols><dt>f</dt>"
      "<data>1000 -2000 5000</data></tvec>\n</opencv_storage>\n";
  OpenCvImportOptions options;
  options.translation_unit_m = 0.001;  // millimetres
  auto c = ImportOpenCv(intrinsics, extrinsics, options);
  ASSERT_TRUE(c.ok()) << c.status().message();
  EXPECT_TRUE(c->camera.translation.isApprox(Eigen::Vector3d(1, -2, 5)));
  EXPECT_TRUE(c->camera.rotation.isApprox(RotationFromRodrigues(Eigen::Vector3d(0.1, -0.2, 0.3))));
  EXPECT_EQ(c->source, "opencv intrinsics + extrinsics");
}

// An intrinsics and extrinsics text ImportOpenCv refuses, and what its message must say.
struct RefusedCase {
  std::string intrinsics;
  std::string extrinsics;
  std::string message;
};

template <size_t N>
void ExpectRefused(const RefusedCase (&cases)[N]) {
  for (const RefusedCase& c : cases) {
    auto r = ImportOpenCv(c.intrinsics, c.extrinsics);
    ASSERT_FALSE(r.ok()) << c.intrinsics << " | " << c.extrinsics;
    EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
    EXPECT_THAT(r.status().message(), HasSubstr(c.message))
        << c.intrinsics << " | " << c.extrinsics;
  }
}

TEST(OpenCvImport, ErrorsNameTheProblem) {
  const std::string good = YamlIntrinsics("");
  const RefusedCase cases[] = {
      {"", "", "not a readable OpenCV FileStorage"},
      {"<opencv_storage><camera_matrix>", "", "not a readable OpenCV FileStorage"},
      {"%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\n", "", "no camera_matrix"},
      {"%YAML:1.0\n---\ncamera_matrix: [1, 2, 3]\n", "", "must be 3x3"},
      {"%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\ncamera_matrix: [500, 0, 320, 0, "
       "500, 240, 0.1, 0, 1]\n",
       "", "not of the form"},
      {"%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\ncamera_matrix: [500, 0, 320, 0, "
       "500, 240, 0, 0, x]\n",
       "", "not a number"},
      {"%YAML:1.0\n---\ncamera_matrix: [500, 0, 320, 0, 500, 240, 0, 0, 1]\n", "",
       "no image_width and image_height"},
      {"%YAML:1.0\n---\nimage_width: 640\ncamera_matrix: [500, 0, 320, 0, 500, 240, 0, 0, 1]\n", "",
       "image_width and image_height must both"},
      {"%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\ncamera_matrix: [-500, 0, 320, 0, "
       "500, 240, 0, 0, 1]\n",
       "", "focal"},
      {good, "%YAML:1.0\n---\ntvec: [1, 2, 3]\n", "no rvec"},
      {good, "%YAML:1.0\n---\nrvec: [1, 2, 3]\n", "no tvec"},
      {good, "%YAML:1.0\n---\nrvec: [1, 2]\ntvec: [1, 2, 3]\n", "rvec must have 3 values"},
      {good, "<opencv_storage><rvec>1 2 3</rvec>", "not a readable"},
  };
  ExpectRefused(cases);
}

// Found by tests/fuzz/fuzz_calibration_import: texts that crashed OpenCV 4.6's reader (a null
// pointer dereferenced when the XML ends inside a tag), made it allocate gigabytes (a matrix of
// 2^31 columns) or throw what is not a cv::Exception are refused, saying why.
TEST(OpenCvImport, RefusesTextsOpenCvCannotReadSafely) {
  const std::string good = YamlIntrinsics("");
  const std::string matrix_of =
      "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\n"
      "camera_matrix: !!opencv-matrix\n   rows: 3\n   cols: ";
  const RefusedCase cases[] = {
      {"<?xml version=", "", "ends inside a tag"},
      {"<?xml version=\"1.0\"?>\n<opencv_storage><camera_matrix a=  \n", "", "ends inside a tag"},
      {good, "<?xml version=\"1.0\"?><opencv_storage><rvec x='1", "ends inside a tag"},
      {"<?xml version=\"1.0\"?><!-- never closed", "", "ends inside a tag or comment"},
      {matrix_of + "2147483647\n   dt: d\n   data: [ 1, 2, 3 ]\n", "", "a 3x2147483647 matrix"},
      {matrix_of + "30\n   dt: d\n   data: [ 1 ]\n", "", "matrices of 1 to 64 values"},
      {matrix_of + "x\n   dt: d\n   data: [ 1 ]\n", "", "not an opencv-matrix"},
      // A key OpenCV measures as negative: std::length_error from its YAML reader, which
      // terminated the process before campos caught more than cv::Exception.
      {"%YAML:1.0\n---\ncamera_matrix:\n   rows: 3\n   : 2\n", "", "its key is missing"},
      {"%YAML:1.0\n---\ncamera_matrix: {rows: 3, : 2}\n", "", "not a readable OpenCV"},
      // A second document starting with '-' made OpenCV loop forever; one mapping at column 0.
      {good + "...\n-x\n", "", "holds one document"},
      {"%YAML:1.0\n -x\nd\n-", "", "root must be a mapping of keys at column 0"},
      {"%YAML:1.0\n--- camera_matrix: [1]\n", "", "its mapping starts on the next line"},
      // OpenCV ends a line at a CR but reads on from the next LF: this tag was left open.
      {"<?xml a=\r>", "", "not a readable OpenCV FileStorage"},
      // OpenCV stops at the first NUL byte: here inside the first tag.
      {good, std::string("<?xml version=\0\"1.0\"?><opencv_storage></opencv_storage>", 55),
       "a NUL byte"},
  };
  ExpectRefused(cases);
  // Windows line ends read as any others.
  std::string crlf = YamlIntrinsics("");
  for (size_t at = crlf.find('\n'); at != std::string::npos; at = crlf.find('\n', at + 2)) {
    crlf.replace(at, 1, "\r\n");
  }
  auto windows = ImportOpenCv(crlf, "rvec: [0, 0, 0.5]\r\ntvec: [1, 2, 3]\r\n");
  ASSERT_TRUE(windows.ok()) << windows.status().message();
  EXPECT_DOUBLE_EQ(windows->camera.intrinsics.fy, 510);
  // Tags in a comment are not tags; a text whose tags are all closed is read.
  auto ok = ImportOpenCv(
      "<?xml version=\"1.0\"?>\n<!-- <K> -->\n<opencv_storage><K type_id=\"opencv-matrix\">"
      "<rows>3</rows><cols>3</cols><dt>d</dt><data>500 0 320 0 500 240 0 0 1</data></K>"
      "<image_width>640</image_width><image_height>480</image_height></opencv_storage>\n",
      "");
  EXPECT_TRUE(ok.ok()) << ok.status().message();
}

TEST(OpenCvImport, OptionsAreChecked) {
  std::string why;
  EXPECT_TRUE(OpenCvImportOptions{}.IsValid(&why));
  OpenCvImportOptions bad_unit;
  bad_unit.translation_unit_m = 0;
  EXPECT_FALSE(bad_unit.IsValid(&why));
  EXPECT_THAT(why, HasSubstr("translation_unit_m"));
  auto r = ImportOpenCv(YamlIntrinsics(""), "", bad_unit);
  ASSERT_FALSE(r.ok());
  EXPECT_THAT(r.status().message(), HasSubstr("translation_unit_m"));
  OpenCvImportOptions half_size;
  half_size.image_size = cv::Size(640, 0);
  EXPECT_FALSE(half_size.IsValid(&why));
  EXPECT_THAT(why, HasSubstr("image_size"));
}

}  // namespace
}  // namespace campos::engine::calib
