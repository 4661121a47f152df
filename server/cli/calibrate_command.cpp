#include "server/cli/calibrate_command.hpp"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include <opencv2/imgcodecs.hpp>

#include "api/calibration_json.hpp"
#include "api/vanishing_json.hpp"
#include "engine/calib/chessboard.hpp"
#include "engine/calib/import.hpp"
#include "engine/calib/points_solver.hpp"
#include "engine/calib/vanishing.hpp"
#include "server/cli/calibration_files.hpp"
#include "server/cli/config.hpp"  // ReadTextFile
#include "server/cli/flags.hpp"

namespace campos::server::cli {
namespace {

using engine::Result;
using engine::Status;
using engine::calib::Calibration;
using engine::calib::Correspondence;
using nlohmann::json;
using nlohmann::ordered_json;

// --- arguments -------------------------------------------------------------------------------

// `--key value` options, `--flag` switches and positional arguments, checked against what the
// command accepts.
struct Args {
  std::map<std::string, std::string> values;
  std::set<std::string> flags;
  std::vector<std::string> positional;

  bool Has(const std::string& key) const { return values.count(key) || flags.count(key); }
  std::string Get(const std::string& key) const {
    auto it = values.find(key);
    return it == values.end() ? "" : it->second;
  }
};

// Parses argv from `from` on with the shared flags parser (flags.hpp); `command` as in Usage.
// nullopt: *out is filled, run the command; else its exit code (the help printed, or the usage
// error).
std::optional<int> ParseArgs(const std::vector<std::string>& argv, std::size_t from,
                             const std::string& command, const char* usage,
                             const std::set<std::string>& with_value,
                             const std::set<std::string>& switches, bool positional_allowed,
                             Args* out) {
  Flags flags(command.substr(std::string_view("campos ").size()), usage);
  for (const std::string& key : with_value) {
    flags.Value(key, "needs a value", [out, key](const std::string& v) {
      out->values[key] = v;
      return true;
    });
  }
  std::map<std::string, bool> given;
  for (const std::string& key : switches) flags.Switch(key, &given[key]);
  if (positional_allowed) flags.Positionals("IMAGE", &out->positional);
  if (auto exit =
          flags.ParseOrExit({argv.begin() + static_cast<std::ptrdiff_t>(from), argv.end()})) {
    return exit;
  }
  for (const auto& [key, on] : given) {
    if (on) out->flags.insert(key);
  }
  return std::nullopt;
}

Status AddSegments(const Args& args, const Calibration& calibration,
                   engine::calib::QualityReport* quality) {
  if (!args.Has("--segments")) return Status::Ok();
  auto segments = ReadSegments(args.Get("--segments"));
  if (!segments.ok()) return segments.status();
  auto measured = engine::calib::Assess(calibration, {}, segments.value());
  for (const auto& s : measured.segments) quality->segments.push_back(s);
  return Status::Ok();
}

// The file written: the calibration, plus how it was solved and its quality.
int Emit(const std::string& command, const Calibration& calibration,
         const engine::calib::SolverSummary* summary, const engine::calib::QualityReport& quality,
         const std::string& out_path, const ordered_json& extra = ordered_json::object()) {
  ordered_json file = api::CalibrationToJson(calibration);
  if (summary != nullptr) file["summary"] = api::SummaryToJson(*summary);
  file["quality"] = api::QualityToJson(quality);
  if (!out_path.empty()) {
    if (Status s = WriteFileAtomically(out_path, file.dump(2) + "\n"); !s.ok()) {
      std::fprintf(stderr, "%s: %s\n", command.c_str(), s.message().c_str());
      return 1;
    }
  }
  ordered_json report;
  if (summary != nullptr) report["summary"] = api::SummaryToJson(*summary);
  report["quality"] = api::QualityToJson(quality);
  for (auto it = extra.begin(); it != extra.end(); ++it) report[it.key()] = it.value();
  if (out_path.empty()) report["calibration"] = api::CalibrationToJson(calibration);
  std::cout << report.dump(2) << std::endl;  // before the warnings on stderr
  if (summary != nullptr) {
    for (const auto& w : summary->warnings) {
      std::fprintf(stderr, "%s: warning: %s\n", command.c_str(), w.c_str());
    }
  }
  return 0;
}

int Fail(const std::string& command, const std::string& message) {
  std::fprintf(stderr, "%s: %s\n", command.c_str(), message.c_str());
  return 1;
}

// A usage error of `command` ("campos calibrate points") in the shared form (flags.hpp).
int Usage(const std::string& command, const std::string& message) {
  return UsageError(command.substr(std::string_view("campos ").size()), message);
}

// --- campos calibrate points ---------------------------------------------------------------

constexpr const char* kPointsUsage =
    "Usage: campos calibrate points --image-size WxH --correspondences FILE.csv\n"
    "                               [--intrinsics CAL.json] [--ransac] [--threshold PX]\n"
    "                               [--ground-z M] [--out CAL.json]\n\n"
    "Solves a camera from control points: CSV rows u,v,x,y,z[,name] (pixels; metres, Z up).\n"
    "  with --intrinsics (a calibration whose intrinsics are known): the pose, from >= 4 points\n"
    "    (SQPnP, then Levenberg-Marquardt through the full lens model);\n"
    "  without, all points on one horizontal plane: the focal length (principal point at the\n"
    "    image centre) and the pose, from >= 4 points;\n"
    "  without, points not all on one plane: intrinsics and pose, from >= 6 points (DLT, then\n"
    "    Levenberg-Marquardt).\n"
    "Prints the solver's summary and the quality report (per-point reprojection error in px and\n"
    "ground error in m, and the ground error for 1 px across the image) as JSON.\n\n"
    "Options:\n"
    "  --image-size WxH         the image's size in pixels\n"
    "  --correspondences FILE   the control points\n"
    "  --intrinsics CAL.json    known intrinsics and distortion (its pose is ignored)\n"
    "  --ransac                 reject outlying points (named in the summary) before the fit\n"
    "  --threshold PX           RANSAC's reprojection threshold (default 4)\n"
    "  --ground-z M             height of the ground targets stand on (default 0)\n"
    "  --segments FILE          known lengths to check, rows u1,v1,u2,v2,length_m[,ground|\n"
    "                           vertical[,name]] (the paper's check)\n"
    "  --out CAL.json           write the calibration (else it is printed with the report)\n";

int CalibratePoints(const std::vector<std::string>& argv) {
  const std::string cmd = "campos calibrate points";
  Args args;
  if (auto exit = ParseArgs(argv, 1, cmd, kPointsUsage,
                            {"--image-size", "--correspondences", "--intrinsics", "--threshold",
                             "--ground-z", "--out"},
                            {"--ransac"}, false, &args)) {
    return *exit;
  }
  if (!args.Has("--image-size")) return Usage(cmd, "--image-size is required");
  if (!args.Has("--correspondences")) {
    return Usage(cmd, "--correspondences is required");
  }
  auto size = ParseSize(args.Get("--image-size"), "--image-size");
  if (!size.ok()) return Usage(cmd, size.status().message());
  engine::calib::PointsOptions options;
  options.ransac = args.Has("--ransac");
  if (args.Has("--threshold")) {
    auto t = ParseNumber(args.Get("--threshold"), "--threshold");
    if (!t.ok()) return Usage(cmd, t.status().message());
    options.ransac_threshold_px = t.value();
  }
  if (args.Has("--ground-z")) {
    auto z = ParseNumber(args.Get("--ground-z"), "--ground-z");
    if (!z.ok()) return Usage(cmd, z.status().message());
    options.ground_z_m = z.value();
  }
  auto points = ReadCorrespondences(args.Get("--correspondences"));
  if (!points.ok()) return Fail(cmd, points.status().message());
  std::optional<Calibration> intrinsics;
  if (args.Has("--intrinsics")) {
    auto c = ReadCalibration(args.Get("--intrinsics"));
    if (!c.ok()) return Fail(cmd, c.status().message());
    intrinsics = c.value();
  }
  auto solved = engine::calib::SolvePoints(size.value(), points.value(),
                                           intrinsics ? &intrinsics->camera : nullptr, options);
  if (!solved.ok()) return Fail(cmd, solved.status().message());
  if (Status st = AddSegments(args, solved->calibration, &solved->quality); !st.ok()) {
    return Fail(cmd, st.message());
  }
  return Emit(cmd, solved->calibration, &solved->summary, solved->quality, args.Get("--out"));
}

// --- campos calibration import -------------------------------------------------------------

constexpr const char* kImportUsage =
    "Usage: campos calibration import --tsai FILE [--check FILE.csv] [--out CAL.json]\n"
    "       campos calibration import --opencv-intrinsics FILE [--opencv-extrinsics FILE]\n"
    "                                 [--extrinsics-unit m|cm|mm] [--image-size WxH] ...\n"
    "       campos calibration import --homography FILE --image-size WxH [--ground-z M] ...\n\n"
    "Converts a calibration made elsewhere into campos's calibration JSON and prints its quality\n"
    "report (against the reference points of --check, rows u,v,x,y,z[,name], when given).\n\n"
    "  --tsai FILE          a Tsai calibration XML (PETS 2009: <Geometry> <Intrinsic>\n"
    "                       <Extrinsic>, world in mm); Tsai's kappa1 model is kept exactly\n"
    "  --opencv-intrinsics FILE   OpenCV FileStorage XML/YAML with camera_matrix and\n"
    "                       distortion_coefficients (image_width/height, or --image-size)\n"
    "  --opencv-extrinsics FILE   rvec and tvec (camera_from_world); without it the world\n"
    "                       frame is the camera's\n"
    "  --extrinsics-unit U  the unit of tvec: m (default), cm (WILDTRACK) or mm\n"
    "  --homography FILE    a 3x3 image-to-ground homography (9 numbers, row by row; pixels to\n"
    "                       metres on the ground): the focal length (principal point at the\n"
    "                       centre) and the pose are fitted to it\n"
    "  --image-size WxH     the image's size\n"
    "  --ground-z M         height of the ground (default 0)\n"
    "  --check FILE.csv     reference points for the quality report\n"
    "  --segments FILE      known lengths to check (u1,v1,u2,v2,length_m[,ground|vertical])\n"
    "  --out CAL.json       write the calibration (else it is printed with the report)\n";

int CalibrationImport(const std::vector<std::string>& argv) {
  const std::string cmd = "campos calibration import";
  Args args;
  if (auto exit = ParseArgs(
          argv, 1, cmd, kImportUsage,
          {"--tsai", "--opencv-intrinsics", "--opencv-extrinsics", "--extrinsics-unit",
           "--homography", "--image-size", "--ground-z", "--check", "--segments", "--out"},
          {}, false, &args)) {
    return *exit;
  }
  std::vector<Correspondence> check;
  if (args.Has("--check")) {
    auto c = ReadCorrespondences(args.Get("--check"));
    if (!c.ok()) return Fail(cmd, c.status().message());
    check = c.value();
  }
  engine::calib::PointsOptions options;
  if (args.Has("--ground-z")) {
    auto z = ParseNumber(args.Get("--ground-z"), "--ground-z");
    if (!z.ok()) return Usage(cmd, z.status().message());
    options.ground_z_m = z.value();
  }
  const int sources = static_cast<int>(args.Has("--tsai")) +
                      static_cast<int>(args.Has("--opencv-intrinsics")) +
                      static_cast<int>(args.Has("--homography"));
  if (sources != 1) {
    return Usage(cmd, "say what to import: one of --tsai, --opencv-intrinsics, --homography");
  }
  if (args.Has("--homography")) {
    if (!args.Has("--image-size")) {
      return Usage(cmd, "--homography needs --image-size");
    }
    auto size = ParseSize(args.Get("--image-size"), "--image-size");
    if (!size.ok()) return Usage(cmd, size.status().message());
    auto h = ReadHomography(args.Get("--homography"));
    if (!h.ok()) return Fail(cmd, h.status().message());
    auto solved = engine::calib::FromHomography(size.value(), h.value(), options);
    if (!solved.ok()) return Fail(cmd, solved.status().message());
    auto quality =
        check.empty() ? solved->quality : engine::calib::Assess(solved->calibration, check, {});
    if (Status st = AddSegments(args, solved->calibration, &quality); !st.ok()) {
      return Fail(cmd, st.message());
    }
    return Emit(cmd, solved->calibration, &solved->summary, quality, args.Get("--out"));
  }
  Result<Calibration> imported = engine::InvalidArgument("nothing imported");
  if (args.Has("--tsai")) {
    const std::string path = args.Get("--tsai");
    auto text = ReadTextFile(path);
    if (!text.ok()) return Fail(cmd, text.status().message());
    imported = engine::calib::ImportTsaiXml(text.value(), path);
  } else {
    engine::calib::OpenCvImportOptions o;
    const std::string unit = args.Has("--extrinsics-unit") ? args.Get("--extrinsics-unit") : "m";
    if (unit == "m") {
      o.translation_unit_m = 1;
    } else if (unit == "cm") {
      o.translation_unit_m = 0.01;
    } else if (unit == "mm") {
      o.translation_unit_m = 0.001;
    } else {
      return Usage(cmd, "--extrinsics-unit is m, cm or mm");
    }
    if (args.Has("--image-size")) {
      auto size = ParseSize(args.Get("--image-size"), "--image-size");
      if (!size.ok()) return Usage(cmd, size.status().message());
      o.image_size = size.value();
    }
    o.intrinsics_name = args.Get("--opencv-intrinsics");
    auto intrinsics = ReadTextFile(o.intrinsics_name);
    if (!intrinsics.ok()) return Fail(cmd, intrinsics.status().message());
    std::string extrinsics;
    if (args.Has("--opencv-extrinsics")) {
      o.extrinsics_name = args.Get("--opencv-extrinsics");
      auto e = ReadTextFile(o.extrinsics_name);
      if (!e.ok()) return Fail(cmd, e.status().message());
      extrinsics = e.value();
    }
    imported = engine::calib::ImportOpenCv(intrinsics.value(), extrinsics, o);
  }
  if (!imported.ok()) return Fail(cmd, imported.status().message());
  imported->ground_z_m = options.ground_z_m;
  auto quality = engine::calib::Assess(imported.value(), check, {});
  if (Status st = AddSegments(args, imported.value(), &quality); !st.ok()) {
    return Fail(cmd, st.message());
  }
  return Emit(cmd, imported.value(), nullptr, quality, args.Get("--out"));
}

// --- campos project ------------------------------------------------------------------------

constexpr const char* kProjectUsage =
    "Usage: campos project --calibration CAL.json [--inverse] [--in FILE]\n\n"
    "Reads lines 'u,v' (pixels) from FILE or standard input and writes 'x,y' (metres on the\n"
    "calibration's ground plane). With --inverse it reads 'x,y[,z]' (metres; z defaults to the\n"
    "ground's height) and writes 'u,v'. A line that cannot be mapped (above the horizon, behind\n"
    "the camera) is written as 'nan,nan' and explained on standard error; the exit status is\n"
    "then 1.\n";

int Project(const std::vector<std::string>& argv) {
  const std::string cmd = "campos project";
  Args args;
  if (auto exit = ParseArgs(argv, 0, cmd, kProjectUsage, {"--calibration", "--in"}, {"--inverse"},
                            false, &args)) {
    return *exit;
  }
  if (!args.Has("--calibration")) return Usage(cmd, "--calibration is required");
  auto cal = ReadCalibration(args.Get("--calibration"));
  if (!cal.ok()) return Fail(cmd, cal.status().message());
  const bool inverse = args.Has("--inverse");
  std::ifstream file;
  if (args.Has("--in")) {
    file.open(args.Get("--in"));
    if (!file) return Fail(cmd, "cannot read " + args.Get("--in"));
  }
  std::istream& input = args.Has("--in") ? static_cast<std::istream&>(file) : std::cin;
  std::string line;
  int number = 0;
  int failed = 0;
  char buf[128];
  while (std::getline(input, line)) {
    ++number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.find_first_not_of(" \t") == std::string::npos || line[0] == '#') continue;
    double a = 0;
    double b = 0;
    double z = cal->ground_z_m;
    int got = std::sscanf(line.c_str(), "%lf ,%lf ,%lf", &a, &b, &z);
    std::string why;
    if (got < 2 || (!inverse && got != 2)) {
      why = inverse ? "expected x,y[,z]" : "expected u,v";
    } else if (!inverse) {
      auto w = cal->camera.BackProjectToPlane({a, b}, cal->ground_z_m);
      if (w.ok()) {
        std::snprintf(buf, sizeof buf, "%.4f,%.4f\n", w->x(), w->y());
      } else {
        why = w.status().message();
      }
    } else {
      auto p = cal->camera.Project({a, b, z});
      if (p.ok() && p->allFinite()) {
        std::snprintf(buf, sizeof buf, "%.3f,%.3f\n", p->x(), p->y());
      } else {
        why = p.ok() ? "beyond the lens model's reach" : p.status().message();
      }
    }
    if (!why.empty()) {
      ++failed;
      std::fprintf(stderr, "%s: line %d: %s\n", cmd.c_str(), number, why.c_str());
      std::snprintf(buf, sizeof buf, "nan,nan\n");
    }
    std::fputs(buf, stdout);
  }
  std::fflush(stdout);
  return failed == 0 ? 0 : 1;
}

constexpr const char* kVanishingUsage =
    "Usage: campos calibrate vanishing --image-size WxH --lines FILE.json [--segments FILE]\n"
    "                                  [--out CAL.json]\n\n"
    "The paper's fast calibration: image segments along the world's X and Y on the ground (and\n"
    "optionally vertical Z) meet in vanishing points, which give the focal length (and, with Z,\n"
    "the principal point) and the rotation; the world origin's pixel and one known length (or\n"
    "the camera's height) give the translation. FILE.json:\n"
    "  {\"x\": [[u1,v1,u2,v2], ...], \"y\": [...], \"z\": [...],   (z optional)\n"
    "   \"origin_px\": [u,v],\n"
    "   \"reference\": {\"axis\": \"x\", \"segment_px\": [[u1,v1],[u2,v2]], \"length_m\": L}}\n"
    "  or \"reference\": {\"camera_height_m\": H}\n"
    "The first x segment, from its first point to its second, points along +X; Z is up.\n"
    "Prints each vanishing point (residual, confidence), the summary and the quality report.\n";

int CalibrateVanishing(const std::vector<std::string>& argv) {
  const std::string cmd = "campos calibrate vanishing";
  Args args;
  if (auto exit = ParseArgs(argv, 1, cmd, kVanishingUsage,
                            {"--image-size", "--lines", "--segments", "--out"}, {}, false, &args)) {
    return *exit;
  }
  if (!args.Has("--image-size") || !args.Has("--lines")) {
    return Usage(cmd, "--image-size and --lines are required");
  }
  auto size = ParseSize(args.Get("--image-size"), "--image-size");
  if (!size.ok()) return Usage(cmd, size.status().message());
  auto text = ReadTextFile(args.Get("--lines"));
  if (!text.ok()) return Fail(cmd, text.status().message());
  json body = json::parse(text.value(), nullptr, false);
  if (body.is_discarded()) return Fail(cmd, args.Get("--lines") + " is not valid JSON");
  std::vector<api::FieldError> errors;
  auto input = api::ParseVanishingLines(body, size.value(), &errors);
  if (!input) {
    std::string what = args.Get("--lines") + ":";
    for (const auto& e : errors) what += " " + e.field + ": " + e.detail + ";";
    return Fail(cmd, what);
  }
  auto solved = engine::calib::SolveFromVanishingPoints(*input);
  if (!solved.ok()) return Fail(cmd, solved.status().message());
  if (Status st = AddSegments(args, solved->calibration, &solved->quality); !st.ok()) {
    return Fail(cmd, st.message());
  }
  ordered_json extra;
  extra["vanishing"] = api::VanishingReportToJson(solved.value());
  return Emit(cmd, solved->calibration, &solved->summary, solved->quality, args.Get("--out"),
              extra);
}

constexpr const char* kChessboardUsage =
    "Usage: campos calibrate chessboard --board WxH --square M IMAGE... [--out CAL.json]\n\n"
    "Intrinsics and lens distortion (OpenCV's model) from photos of a chessboard, by Zhang's\n"
    "method: --board counts the inner corners (9x6 for OpenCV's sample board), --square is the\n"
    "side of a square in metres. Images without the whole board are skipped and named. Square\n"
    "pixels (fx = fy) are assumed. The pose written is the first board's: give the camera its\n"
    "real pose with 'campos calibrate points --intrinsics'.\n";

int CalibrateChessboard(const std::vector<std::string>& argv) {
  const std::string cmd = "campos calibrate chessboard";
  Args args;
  if (auto exit = ParseArgs(argv, 1, cmd, kChessboardUsage, {"--board", "--square", "--out"}, {},
                            true, &args)) {
    return *exit;
  }
  engine::calib::ChessboardOptions options;
  if (args.Has("--board")) {
    auto board = ParseSize(args.Get("--board"), "--board");
    if (!board.ok()) return Usage(cmd, board.status().message());
    options.inner_corners = board.value();
  }
  if (args.Has("--square")) {
    auto sq = ParseNumber(args.Get("--square"), "--square");
    if (!sq.ok()) return Usage(cmd, sq.status().message());
    options.square_size_m = sq.value();
  }
  if (args.positional.empty()) return Usage(cmd, "no images given");
  std::vector<cv::Mat> images;
  for (const std::string& path : args.positional) {
    cv::Mat image = cv::imread(path, cv::IMREAD_GRAYSCALE);
    if (image.empty()) return Fail(cmd, "cannot read the image " + path);
    images.push_back(image);
  }
  auto solved = engine::calib::CalibrateChessboard(images, options);
  if (!solved.ok()) return Fail(cmd, solved.status().message());
  ordered_json views = ordered_json::array();
  for (const auto& v : solved->views) {
    views.push_back({{"image", args.positional[static_cast<std::size_t>(v.image_index)]},
                     {"rms_px", v.rms_px}});
  }
  ordered_json skipped = ordered_json::array();
  for (int i : solved->images_without_board) {
    skipped.push_back(args.positional[static_cast<std::size_t>(i)]);
  }
  ordered_json extra;
  extra["views"] = views;
  extra["images_without_board"] = skipped;
  engine::calib::QualityReport quality;
  quality.rms_px = solved->summary.final_rms_px;
  return Emit(cmd, solved->calibration, &solved->summary, quality, args.Get("--out"), extra);
}

constexpr const char* kCalibrateUsage =
    "Usage: campos calibrate points|vanishing|chessboard [OPTIONS]\n\n"
    "  points       a camera from pixel <-> world control points\n"
    "  vanishing    the paper's fast calibration from vanishing lines\n"
    "  chessboard   intrinsics and distortion from chessboard photos\n"
    "Run 'campos calibrate METHOD --help' for its options.\n";

}  // namespace

int RunCalibrationImport(const std::vector<std::string>& args) {
  if (args.empty() || args[0] != "import") {
    if (!args.empty() && (args[0] == "-h" || args[0] == "--help")) {
      std::fputs(kImportUsage, stdout);
      return 0;
    }
    return Usage("campos calibration", "the only subcommand is 'import'");
  }
  return CalibrationImport(args);
}

int RunCalibrate(const std::vector<std::string>& args) {
  if (args.empty()) return Usage("campos calibrate", "say which method");
  if (args[0] == "-h" || args[0] == "--help") {
    std::fputs(kCalibrateUsage, stdout);
    return 0;
  }
  if (args[0] == "points") return CalibratePoints(args);
  if (args[0] == "vanishing") return CalibrateVanishing(args);
  if (args[0] == "chessboard") return CalibrateChessboard(args);
  return Usage("campos calibrate", "unknown method '" + args[0] + "'");
}

int RunProject(const std::vector<std::string>& args) { return Project(args); }

}  // namespace campos::server::cli
