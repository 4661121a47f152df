// libFuzzer target: the calibration importers (engine/calib/import.hpp) and the calibration JSON
// reader (api/calibration_json.hpp).
//
// Input layout: byte 0 chooses the reader (byte % 3) and, for OpenCV, its options (byte / 3:
// bits 0-1 the translation unit 1, 0.01, 0.001 or 1000 m; bit 2 an image size of 640x480 given
// with the import); the rest is the text:
//   0  PETS/Tsai XML: ParseTsaiXml, then ImportTsaiXml
//   1  OpenCV FileStorage (XML or YAML): the intrinsics text up to the first NUL byte, the
//      extrinsics text after it (none: no extrinsics), to ImportOpenCv
//   2  campos's calibration JSON: nlohmann::json::parse without exceptions, then
//      ParseCalibration
//
// Invariants (a broken one prints what happened, then traps):
//   - ImportTsaiXml succeeds exactly when ParseTsaiXml and CalibrationFromTsai do;
//   - every calibration an importer or the reader returns is valid (Calibration::IsValid), and
//     campos's JSON of it reads back (CalibrationToJson, dump, parse, ParseCalibration) to the
//     same JSON: what `campos calibration import` writes, campos reads.
#include <cstddef>
#include <cstdint>
#include <string>

#include <nlohmann/json.hpp>

#include "api/calibration_json.hpp"
#include "engine/calib/import.hpp"
#include "tests/fuzz/fuzz_check.hpp"

namespace {

using campos::engine::calib::Calibration;
using nlohmann::json;

[[noreturn]] void Fail(const std::string& what, const std::string& input) {
  campos::fuzz::Fail("fuzz_calibration_import", what, input);
}

// A calibration campos made: valid, and its JSON reads back to the same JSON.
void CheckCalibration(const Calibration& c, const std::string& input) {
  std::string why;
  if (!c.IsValid(&why)) Fail("an invalid calibration was returned: " + why, input);
  const std::string written = campos::api::CalibrationToJson(c).dump();
  json parsed = json::parse(written, nullptr, false);
  if (parsed.is_discarded()) Fail("CalibrationToJson wrote invalid JSON: " + written, input);
  std::vector<campos::api::FieldError> errors;
  auto read = campos::api::ParseCalibration(parsed, &errors);
  if (!read) {
    std::string all;
    for (const auto& e : errors) all += " " + e.field + ": " + e.detail + ";";
    Fail("campos cannot read the calibration JSON it wrote:" + all + "\n  JSON: " + written, input);
  }
  const std::string rewritten = campos::api::CalibrationToJson(*read).dump();
  if (rewritten != written) {
    Fail("the calibration JSON changed on reading:\n  " + written + "\n  " + rewritten, input);
  }
}

void Tsai(const std::string& text) {
  auto parsed = campos::engine::calib::ParseTsaiXml(text, "fuzz.xml");
  auto imported = campos::engine::calib::ImportTsaiXml(text, "fuzz.xml");
  bool expected = false;
  if (parsed.ok()) expected = campos::engine::calib::CalibrationFromTsai(*parsed, "fuzz.xml").ok();
  if (imported.ok() != expected) Fail("ImportTsaiXml disagrees with its two steps", text);
  if (imported.ok()) CheckCalibration(*imported, text);
}

void OpenCv(const std::string& text, unsigned options) {
  const std::size_t nul = text.find('\0');
  const std::string intrinsics = text.substr(0, nul);
  const std::string extrinsics = nul == std::string::npos ? "" : text.substr(nul + 1);
  campos::engine::calib::OpenCvImportOptions o;
  constexpr double kUnits[] = {1, 0.01, 0.001, 1000};
  o.translation_unit_m = kUnits[options & 3];
  if (options & 4) o.image_size = {640, 480};
  auto imported = campos::engine::calib::ImportOpenCv(intrinsics, extrinsics, o);
  if (imported.ok()) CheckCalibration(*imported, text);
}

void Json(const std::string& text) {
  json body = json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (body.is_discarded()) return;
  std::vector<campos::api::FieldError> errors;
  auto c = campos::api::ParseCalibration(body, &errors);
  if (c) {
    if (!errors.empty()) Fail("ParseCalibration succeeded with errors", text);
    CheckCalibration(*c, text);
  } else if (errors.empty()) {
    Fail("ParseCalibration failed without saying why", text);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const std::string text(reinterpret_cast<const char*>(data) + 1, size - 1);
  switch (data[0] % 3) {
    case 0:
      Tsai(text);
      break;
    case 1:
      OpenCv(text, data[0] / 3u);
      break;
    default:
      Json(text);
      break;
  }
  return 0;
}
