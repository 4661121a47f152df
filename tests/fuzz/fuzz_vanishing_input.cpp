// libFuzzer target: the solve inputs of the calibration resource, parsed and solved as the API
// does (api/calibration_resource.cpp) but without it: the vanishing lines (api/vanishing_json.hpp
// then engine/calib/vanishing.hpp) and the control points with known segments
// (api/correspondence_json.hpp then engine/calib/points_solver.hpp and quality.hpp).
//
// Input layout: byte 0, then a JSON text.
//   byte 0 bit 0      0: vanishing lines, the text is the "lines" object of a solve
//                        ({"x": [...], "y": [...], "z": [...], "origin_px": ..., "reference":
//                        ...});
//                     1: control points, the text is {"correspondences": [...], "segments": [...]}
//                        (segments optional), as in a solve body
//   byte 0 bits 1-2   the image size: 1280x720, 720x1280, 32x24 or 1x100000 (the API takes any
//                     width and height from 1 to 100000)
//   byte 0 bit 3      points: RANSAC on (vanishing: refinement off)
//   byte 0 bit 4      points: known intrinsics (SolvePose; bit 5 adds OpenCV distortion)
//                     vanishing: principal point mode image centre (bit 5: orthocentre)
//   byte 0 bit 6      the solvers' default iteration limits (the API's); clear: 100 RANSAC
//                     draws and 20 Levenberg-Marquardt iterations (vanishing: 10), which reach
//                     the same code at a tenth of the cost (a DLT with RANSAC took 9 s under the
//                     sanitizers with the defaults)
//
// The work per input is bounded by the input's length (-max_len): the API caps the number of
// lines and points only through its 1 MiB body limit. The solvers' own loops are bounded by their
// options (iterations, RANSAC draws).
//
// Invariants (a broken one prints what happened, then traps): a parser that fails says why; a
// solver that succeeds returns a valid calibration (Calibration::IsValid), one quality entry per
// point and segment, RANSAC rejections that are indices of the points, and reports that the
// API's JSON writers turn into valid JSON.
#include <cstddef>
#include <cstdint>
#include <string>

#include <nlohmann/json.hpp>

#include "api/calibration_json.hpp"
#include "api/correspondence_json.hpp"
#include "api/vanishing_json.hpp"
#include "engine/calib/points_solver.hpp"
#include "engine/calib/quality.hpp"
#include "engine/calib/vanishing.hpp"
#include "tests/fuzz/fuzz_check.hpp"

namespace {

using campos::api::FieldError;
using campos::engine::calib::Calibration;
using nlohmann::json;

[[noreturn]] void Fail(const std::string& what, const std::string& input) {
  campos::fuzz::Fail("fuzz_vanishing_input", what, input);
}

void CheckJson(const nlohmann::ordered_json& j, const char* what, const std::string& input) {
  const std::string text = j.dump(-1, ' ', false, json::error_handler_t::replace);
  if (!json::accept(text)) Fail(std::string(what) + " is not valid JSON: " + text, input);
}

void CheckSolved(const Calibration& c, const campos::engine::calib::SolverSummary& summary,
                 const campos::engine::calib::QualityReport& quality, const std::string& input) {
  std::string why;
  if (!c.IsValid(&why)) Fail("the solver returned an invalid calibration: " + why, input);
  CheckJson(campos::api::CalibrationToJson(c), "the calibration", input);
  CheckJson(campos::api::SummaryToJson(summary), "the summary", input);
  CheckJson(campos::api::QualityToJson(quality), "the quality report", input);
}

void Vanishing(const json& body, cv::Size size, unsigned flags, const std::string& input) {
  std::vector<FieldError> errors;
  auto in = campos::api::ParseVanishingLines(body, size, &errors);
  if (!in) {
    if (errors.empty()) Fail("ParseVanishingLines failed without saying why", input);
    return;
  }
  campos::engine::calib::VanishingOptions options;
  options.refine = (flags & 8) == 0;
  if ((flags & 64) == 0) options.max_iterations = 10;
  if (flags & 16) {
    options.principal_point = (flags & 32)
                                  ? campos::engine::calib::PrincipalPointMode::kOrthocentre
                                  : campos::engine::calib::PrincipalPointMode::kImageCentre;
  }
  auto solved = campos::engine::calib::SolveFromVanishingPoints(*in, options);
  if (!solved.ok()) return;
  CheckSolved(solved->calibration, solved->summary, solved->quality, input);
  CheckJson(campos::api::VanishingReportToJson(*solved), "the vanishing report", input);
  const std::size_t sets = in->z_segments.empty() ? 2 : 3;
  if (solved->vanishing_points.size() != sets) Fail("a vanishing point per set expected", input);
}

void Points(const json& body, cv::Size size, unsigned flags, const std::string& input) {
  if (!body.is_object() || !body.contains("correspondences")) return;
  std::vector<FieldError> errors;
  auto points =
      campos::api::ParseCorrespondences(body["correspondences"], "/correspondences", &errors);
  std::vector<campos::engine::calib::KnownSegment> segments;
  if (body.contains("segments")) {
    auto s = campos::api::ParseKnownSegments(body["segments"], "/segments", &errors);
    if (s) segments = std::move(*s);
  }
  if (!points || !errors.empty()) {
    if (errors.empty()) Fail("a parser failed without saying why", input);
    return;
  }
  campos::engine::calib::PointsOptions options;
  options.ransac = (flags & 8) != 0;
  if ((flags & 64) == 0) {
    options.ransac_iterations = 100;
    options.max_iterations = 20;
  }
  options.segments = segments;
  campos::engine::calib::CameraModel intrinsics;
  intrinsics.image_size = size;
  intrinsics.intrinsics = {1000, 1000, (size.width - 1) / 2.0, (size.height - 1) / 2.0, 0};
  if (flags & 32) {
    intrinsics.distortion = {.model = campos::engine::calib::DistortionModel::kOpenCv,
                             .k1 = -0.2,
                             .k2 = 0.05,
                             .p1 = 0.001,
                             .p2 = -0.001,
                             .k3 = 0};
  }
  auto solved = campos::engine::calib::SolvePoints(size, *points,
                                                   (flags & 16) ? &intrinsics : nullptr, options);
  if (!solved.ok()) return;
  CheckSolved(solved->calibration, solved->summary, solved->quality, input);
  if (solved->quality.points.size() != points->size()) {
    Fail("the quality report does not have one entry per point", input);
  }
  for (int i : solved->summary.rejected) {
    if (i < 0 || static_cast<std::size_t>(i) >= points->size()) {
      Fail("RANSAC rejected a point that does not exist: " + std::to_string(i), input);
    }
  }
  // As the API does with check points and segments.
  auto measured = campos::engine::calib::Assess(solved->calibration, *points, segments);
  if (measured.segments.size() != segments.size()) {
    Fail("the quality report does not have one entry per segment", input);
  }
  CheckJson(campos::api::QualityToJson(measured), "the segments' quality report", input);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const unsigned flags = data[0];
  const std::string text(reinterpret_cast<const char*>(data) + 1, size - 1);
  json body = json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (body.is_discarded()) return 0;
  constexpr int kSizes[4][2] = {{1280, 720}, {720, 1280}, {32, 24}, {1, 100000}};
  const cv::Size image(kSizes[(flags >> 1) & 3][0], kSizes[(flags >> 1) & 3][1]);
  if (flags & 1) {
    Points(body, image, flags, text);
  } else {
    Vanishing(body, image, flags, text);
  }
  return 0;
}
