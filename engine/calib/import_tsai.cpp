// Import of the Tsai calibration files of PETS 2009 (and other datasets of that format): one XML
// element per parameter group (<Geometry>, <Intrinsic>, <Extrinsic>), read by a small attribute
// reader. The OpenCV FileStorage import is in import.cpp.

#include <charconv>
#include <cmath>
#include <map>
#include <optional>
#include <string_view>
#include <system_error>

#include "engine/calib/import.hpp"
#include "engine/calib/import_text.hpp"

namespace campos::engine::calib {
namespace {

using import_internal::IsSpace;
using import_internal::Trim;

// ---------------------------------------------------------------------------------------------
// A small XML attribute reader: enough for the PETS/Tsai files (one empty element per parameter
// group, attributes quoted with ' or "), tolerant of comments, declarations, any whitespace and
// any attribute order. Not a general XML parser: entities in values are not decoded (the values
// read here are numbers).

bool IsNameChar(char c) {
  return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' ||
         c == '-' || c == '.' || c == ':';
}

// The text with every <!-- ... --> replaced by one space. Fails on an unterminated comment.
Result<std::string> StripComments(const std::string& text, const std::string& name) {
  std::string out;
  out.reserve(text.size());
  size_t pos = 0;
  while (pos < text.size()) {
    const size_t open = text.find("<!--", pos);
    if (open == std::string::npos) {
      out.append(text, pos, std::string::npos);
      break;
    }
    const size_t close = text.find("-->", open + 4);
    if (close == std::string::npos) {
      return InvalidArgument(name + ": an XML comment (<!--) is never closed");
    }
    out.append(text, pos, open - pos);
    out.push_back(' ');
    pos = close + 3;
  }
  return out;
}

using Attributes = std::map<std::string, std::string, std::less<>>;

// The attributes of the one element <element ...> in `text`. Fails when there is none, more than
// one, or its attributes are malformed.
Result<Attributes> ElementAttributes(const std::string& text, const std::string& element,
                                     const std::string& name) {
  const std::string open = "<" + element;
  size_t found = std::string::npos;
  for (size_t pos = text.find(open); pos != std::string::npos; pos = text.find(open, pos + 1)) {
    const size_t after = pos + open.size();
    if (after < text.size() && IsNameChar(text[after])) continue;  // <GeometryX>, not ours
    if (found != std::string::npos) {
      return InvalidArgument(name + ": more than one <" + element + "> element");
    }
    found = pos;
  }
  if (found == std::string::npos) {
    return InvalidArgument(name + ": no <" + element +
                           "> element (is this a PETS/Tsai "
                           "calibration XML file?)");
  }
  Attributes attributes;
  size_t i = found + open.size();
  auto malformed = [&](const std::string& why) {
    return InvalidArgument(name + ": malformed <" + element + "> element: " + why);
  };
  while (true) {
    while (i < text.size() && IsSpace(text[i])) ++i;
    if (i >= text.size()) return malformed("it is never closed with '>'");
    if (text[i] == '>' || text[i] == '/') break;
    const size_t name_begin = i;
    while (i < text.size() && IsNameChar(text[i])) ++i;
    if (i == name_begin) {
      return malformed(std::string("unexpected character '") + text[i] + "'");
    }
    std::string attribute = text.substr(name_begin, i - name_begin);
    while (i < text.size() && IsSpace(text[i])) ++i;
    if (i >= text.size() || text[i] != '=') {
      return malformed("attribute '" + attribute + "' has no '=' and value");
    }
    ++i;
    while (i < text.size() && IsSpace(text[i])) ++i;
    if (i >= text.size() || (text[i] != '"' && text[i] != '\'')) {
      return malformed("the value of attribute '" + attribute + "' is not quoted");
    }
    const char quote = text[i++];
    const size_t value_end = text.find(quote, i);
    if (value_end == std::string::npos) {
      return malformed("the value of attribute '" + attribute + "' is never closed");
    }
    std::string value = text.substr(i, value_end - i);
    i = value_end + 1;
    if (!attributes.emplace(attribute, std::move(value)).second) {
      return malformed("attribute '" + attribute + "' is given twice");
    }
  }
  return attributes;
}

// A finite number in decimal or scientific notation, the whole (trimmed) string.
std::optional<double> ParseNumber(std::string_view s) {
  s = Trim(s);
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);  // from_chars does not take '+'
  if (s.empty()) return std::nullopt;
  double v = 0;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || end != s.data() + s.size() || !std::isfinite(v)) return std::nullopt;
  return v;
}

// Reads attribute `key` of `element` into *out. Absent: an error when required, else *out keeps
// its value and *present (if given) is false.
Status ReadAttribute(const Attributes& attributes, const std::string& element,
                     const std::string& key, const std::string& name, bool required, double* out,
                     bool* present = nullptr) {
  auto it = attributes.find(key);
  if (present != nullptr) *present = it != attributes.end();
  if (it == attributes.end()) {
    if (!required) return Status::Ok();
    return InvalidArgument(name + ": <" + element + "> has no attribute '" + key + "'");
  }
  auto v = ParseNumber(it->second);
  if (!v) {
    return InvalidArgument(name + ": attribute '" + key + "' of <" + element +
                           "> is not a number: '" + it->second + "'");
  }
  *out = *v;
  return Status::Ok();
}

Result<int> ReadPixelCount(const Attributes& attributes, const std::string& key,
                           const std::string& name) {
  double v = 0;
  Status s = ReadAttribute(attributes, "Geometry", key, name, true, &v);
  if (!s.ok()) return s;
  if (!(v >= 1 && v <= kMaxImageSidePx) || v != std::floor(v)) {
    return InvalidArgument(name + ": attribute '" + key +
                           "' of <Geometry> must be a whole number of pixels, 1 to " +
                           std::to_string(kMaxImageSidePx));
  }
  return static_cast<int>(v);
}

}  // namespace

Result<TsaiParameters> ParseTsaiXml(const std::string& xml_text, const std::string& name) {
  auto text = StripComments(xml_text, name);
  if (!text.ok()) return text.status();
  auto geometry = ElementAttributes(*text, "Geometry", name);
  if (!geometry.ok()) return geometry.status();
  auto intrinsic = ElementAttributes(*text, "Intrinsic", name);
  if (!intrinsic.ok()) return intrinsic.status();
  auto extrinsic = ElementAttributes(*text, "Extrinsic", name);
  if (!extrinsic.ok()) return extrinsic.status();

  TsaiParameters p;
  auto width = ReadPixelCount(*geometry, "width", name);
  if (!width.ok()) return width.status();
  auto height = ReadPixelCount(*geometry, "height", name);
  if (!height.ok()) return height.status();
  p.width = *width;
  p.height = *height;

  bool have_ncx = false;
  bool have_nfx = false;
  bool have_dx = false;
  bool have_dpx = false;
  struct Field {
    const Attributes* attributes;
    const char* element;
    const char* key;
    double* out;
    bool required;
    bool* present;
  };
  const Field fields[] = {
      {&*geometry, "Geometry", "ncx", &p.ncx, false, &have_ncx},
      {&*geometry, "Geometry", "nfx", &p.nfx, false, &have_nfx},
      {&*geometry, "Geometry", "dx", &p.dx, false, &have_dx},
      {&*geometry, "Geometry", "dy", &p.dy, false, nullptr},
      {&*geometry, "Geometry", "dpx", &p.dpx, false, &have_dpx},
      {&*geometry, "Geometry", "dpy", &p.dpy, true, nullptr},
      {&*intrinsic, "Intrinsic", "focal", &p.focal, true, nullptr},
      {&*intrinsic, "Intrinsic", "kappa1", &p.kappa1, true, nullptr},
      {&*intrinsic, "Intrinsic", "cx", &p.cx, true, nullptr},
      {&*intrinsic, "Intrinsic", "cy", &p.cy, true, nullptr},
      {&*intrinsic, "Intrinsic", "sx", &p.sx, true, nullptr},
      {&*extrinsic, "Extrinsic", "tx", &p.tx, true, nullptr},
      {&*extrinsic, "Extrinsic", "ty", &p.ty, true, nullptr},
      {&*extrinsic, "Extrinsic", "tz", &p.tz, true, nullptr},
      {&*extrinsic, "Extrinsic", "rx", &p.rx, true, nullptr},
      {&*extrinsic, "Extrinsic", "ry", &p.ry, true, nullptr},
      {&*extrinsic, "Extrinsic", "rz", &p.rz, true, nullptr},
  };
  for (const Field& f : fields) {
    Status s = ReadAttribute(*f.attributes, f.element, f.key, name, f.required, f.out, f.present);
    if (!s.ok()) return s;
  }
  if (!have_dpx) {
    if (!(have_dx && have_ncx && have_nfx) || p.nfx == 0) {
      return InvalidArgument(name +
                             ": <Geometry> has no attribute 'dpx' (nor dx, ncx and nfx to "
                             "derive it from: dpx = dx ncx / nfx)");
    }
    p.dpx = p.dx * p.ncx / p.nfx;
  }
  return p;
}

Result<Calibration> CalibrationFromTsai(const TsaiParameters& tsai, const std::string& name) {
  if (!(tsai.focal > 0) || !(tsai.dpx > 0) || !(tsai.dpy > 0) || !(tsai.sx > 0)) {
    return InvalidArgument(name + ": Tsai's focal, dpx, dpy and sx must be positive (focal " +
                           std::to_string(tsai.focal) + " mm, dpx " + std::to_string(tsai.dpx) +
                           " mm, dpy " + std::to_string(tsai.dpy) + " mm, sx " +
                           std::to_string(tsai.sx) + ")");
  }
  Calibration c;
  CameraModel& cam = c.camera;
  cam.image_size = cv::Size(tsai.width, tsai.height);
  // u = sx x_d[mm] / dpx + cx with x_d[mm] = focal x_d[normalised]: fx = sx focal / dpx.
  cam.intrinsics = {.fx = tsai.sx * tsai.focal / tsai.dpx,
                    .fy = tsai.focal / tsai.dpy,
                    .cx = tsai.cx,
                    .cy = tsai.cy,
                    .skew = 0};
  // x_u[mm] = x_d[mm] (1 + kappa1 r_d[mm]^2); divided by focal: the same in normalised
  // coordinates with k1 = kappa1 focal^2.
  const double k1 = tsai.kappa1 * tsai.focal * tsai.focal;
  cam.distortion = {.model = k1 == 0 ? DistortionModel::kNone : DistortionModel::kTsai, .k1 = k1};
  cam.rotation = RotationZ(tsai.rz) * RotationY(tsai.ry) * RotationX(tsai.rx);
  cam.translation = Eigen::Vector3d(tsai.tx, tsai.ty, tsai.tz) / 1000.0;  // mm -> m
  c.ground_z_m = 0;
  c.source = "tsai " + name;
  std::string why;
  if (!c.IsValid(&why)) return InvalidArgument(name + ": " + why);
  return c;
}

Result<Calibration> ImportTsaiXml(const std::string& xml_text, const std::string& name) {
  auto p = ParseTsaiXml(xml_text, name);
  if (!p.ok()) return p.status();
  return CalibrationFromTsai(*p, name);
}

}  // namespace campos::engine::calib
