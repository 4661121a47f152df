#include "server/cli/calibration_files.hpp"

#include <unistd.h>

#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "api/calibration_json.hpp"
#include "server/cli/config.hpp"  // ReadTextFile

namespace campos::server::cli {

using engine::Result;
using engine::Status;
using engine::calib::Calibration;
using engine::calib::Correspondence;
using nlohmann::json;

Result<double> ParseNumber(const std::string& text, const std::string& what) {
  double v = 0;
  auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (ec != std::errc() || end != text.data() + text.size() || !std::isfinite(v)) {
    return engine::InvalidArgument(what + " needs a number, not '" + text + "'");
  }
  return v;
}

Result<cv::Size> ParseSize(const std::string& text, const std::string& what) {
  int w = 0;
  int h = 0;
  char x = 0;
  char rest = 0;
  if (std::sscanf(text.c_str(), "%d%c%d%c", &w, &x, &h, &rest) != 3 || x != 'x' || w < 1 || h < 1 ||
      w > 100000 || h > 100000) {
    return engine::InvalidArgument(what + " needs WIDTHxHEIGHT, such as 1280x720; not '" + text +
                                   "'");
  }
  return cv::Size(w, h);
}

// Writes the whole text or nothing: a temporary file beside the target, then a rename.
Status WriteFileAtomically(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp." + std::to_string(::getpid());
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) return engine::Unavailable("cannot write " + path + " (cannot create " + tmp + ")");
    out << text;
    out.flush();
    if (!out) {
      std::remove(tmp.c_str());
      return engine::ResourceExhausted("cannot write " + path + " (disk full?)");
    }
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    std::remove(tmp.c_str());
    return engine::Unavailable("cannot write " + path);
  }
  return Status::Ok();
}

Result<Calibration> ReadCalibration(const std::string& path) {
  auto text = ReadTextFile(path);
  if (!text.ok()) return text.status();
  json j = json::parse(text.value(), nullptr, false);
  if (j.is_discarded()) return engine::InvalidArgument(path + " is not valid JSON");
  std::vector<api::FieldError> errors;
  auto c = api::ParseCalibration(j, &errors);
  if (!c) {
    std::string what = path + " is not a campos calibration:";
    for (const auto& e : errors)
      what += " " + (e.field.empty() ? "" : e.field + ": ") + e.detail + ";";
    return engine::InvalidArgument(what);
  }
  return *c;
}

namespace {

// A CSV row: its fields (trimmed), its numbers (the first `numbers` fields), its line number.
struct CsvRow {
  std::vector<std::string> fields;
  double numbers[5] = {0, 0, 0, 0, 0};
  std::string where;  // "FILE line N", for messages
  int line = 0;
};

// Reads rows of `min_fields` to `max_fields` comma-separated fields whose first `numbers` (<= 5)
// are numbers. Blank lines, '#' comments and a first row whose first field is not a number (a
// header) are skipped; any other malformed row fails, naming the line and what it expects.
Result<std::vector<CsvRow>> ReadCsv(const std::string& path, std::size_t min_fields,
                                    std::size_t max_fields, int numbers,
                                    const std::string& expected) {
  auto text = ReadTextFile(path);
  if (!text.ok()) return text.status();
  std::vector<CsvRow> rows;
  std::istringstream in(text.value());
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.find_first_not_of(" \t") == std::string::npos || line[0] == '#') continue;
    CsvRow row;
    row.line = number;
    row.where = path + " line " + std::to_string(number);
    std::stringstream fields(line);
    std::string field;
    while (std::getline(fields, field, ',')) {
      field.erase(0, field.find_first_not_of(" \t"));
      field.erase(field.find_last_not_of(" \t") + 1);
      row.fields.push_back(field);
    }
    if (number == 1 && !row.fields.empty() && !ParseNumber(row.fields[0], "").ok()) continue;
    if (row.fields.size() < min_fields || row.fields.size() > max_fields) {
      return engine::InvalidArgument(row.where + ": expected " + expected);
    }
    for (int k = 0; k < numbers; ++k) {
      auto n = ParseNumber(row.fields[static_cast<std::size_t>(k)], "");
      if (!n.ok()) {
        return engine::InvalidArgument(row.where + ": field " + std::to_string(k + 1) +
                                       " is not a number");
      }
      row.numbers[k] = n.value();
    }
    rows.push_back(std::move(row));
  }
  return rows;
}

}  // namespace

// Rows "u,v,x,y,z[,name]" (pixels, metres).
Result<std::vector<Correspondence>> ReadCorrespondences(const std::string& path) {
  auto rows = ReadCsv(path, 5, 6, 5, "u,v,x,y,z[,name] (pixels, metres)");
  if (!rows.ok()) return rows.status();
  std::vector<Correspondence> out;
  for (const CsvRow& r : rows.value()) {
    const double* v = r.numbers;
    out.push_back({{v[0], v[1]},
                   {v[2], v[3], v[4]},
                   r.fields.size() == 6 ? r.fields[5] : "line " + std::to_string(r.line)});
  }
  return out;
}

// Rows "u1,v1,u2,v2,length_m[,ground|vertical[,name]]": known lengths for the quality report
// (both ends on the ground, or a vertical one from its foot (u1, v1) up to (u2, v2)).
Result<std::vector<engine::calib::KnownSegment>> ReadSegments(const std::string& path) {
  auto rows = ReadCsv(path, 5, 7, 5, "u1,v1,u2,v2,length_m[,ground|vertical[,name]]");
  if (!rows.ok()) return rows.status();
  std::vector<engine::calib::KnownSegment> out;
  for (const CsvRow& r : rows.value()) {
    const double* v = r.numbers;
    if (!(v[4] > 0)) return engine::InvalidArgument(r.where + ": the length must be positive");
    const std::string kind = r.fields.size() >= 6 ? r.fields[5] : "ground";
    if (kind != "ground" && kind != "vertical") {
      return engine::InvalidArgument(r.where + ": the 6th field is 'ground' or 'vertical'");
    }
    engine::calib::KnownSegment s;
    s.a_px = {v[0], v[1]};
    s.b_px = {v[2], v[3]};
    s.length_m = v[4];
    s.vertical = kind == "vertical";
    s.name = r.fields.size() == 7 ? r.fields[6] : "line " + std::to_string(r.line);
    out.push_back(s);
  }
  return out;
}

Result<Eigen::Matrix3d> ReadHomography(const std::string& path) {
  auto text = ReadTextFile(path);
  if (!text.ok()) return text.status();
  std::string t = text.value();
  for (char& c : t) {
    if (c == ',' || c == ';' || c == '[' || c == ']') c = ' ';
  }
  std::istringstream in(t);
  std::vector<double> v;
  std::string token;
  while (in >> token) {
    if (token[0] == '#') {
      std::getline(in, token);
      continue;
    }
    auto n = ParseNumber(token, path);
    if (!n.ok()) return engine::InvalidArgument(path + ": '" + token + "' is not a number");
    v.push_back(n.value());
  }
  if (v.size() != 9) {
    return engine::InvalidArgument(path + ": a homography is 9 numbers (3 rows of 3); found " +
                                   std::to_string(v.size()));
  }
  Eigen::Matrix3d h;
  h << v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7], v[8];
  return h;
}

}  // namespace campos::server::cli
