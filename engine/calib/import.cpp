#include "engine/calib/import.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <exception>
#include <initializer_list>
#include <map>
#include <optional>
#include <string_view>
#include <system_error>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/core/persistence.hpp>

namespace campos::engine::calib {
namespace {

// ---------------------------------------------------------------------------------------------
// A small XML attribute reader: enough for the PETS/Tsai files (one empty element per parameter
// group, attributes quoted with ' or "), tolerant of comments, declarations, any whitespace and
// any attribute order. Not a general XML parser: entities in values are not decoded (the values
// read here are numbers).

bool IsSpace(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\f'; }

bool IsNameChar(char c) {
  return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' ||
         c == '-' || c == '.' || c == ':';
}

std::string_view Trim(std::string_view s) {
  while (!s.empty() && IsSpace(s.front())) s.remove_prefix(1);
  while (!s.empty() && IsSpace(s.back())) s.remove_suffix(1);
  return s;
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

// ---------------------------------------------------------------------------------------------
// OpenCV FileStorage.

bool LooksLikeYamlWithoutHeader(const std::string& text) {
  const std::string_view t = Trim(text);
  return !t.empty() && t.front() != '<' && t.front() != '{' && t.front() != '%';
}

// True when an XML text ends inside a tag (after its '<', before its '>', quoted values and
// comments taken into account). OpenCV 4.6's XML reader dereferences a null pointer there (its
// tag parser does not check what skipping spaces at the end of the text returns: "<a b=" crashes
// the process; found by tests/fuzz/fuzz_calibration_import), so such a text never reaches it. A
// well-formed file closes every tag, so nothing readable is refused.
bool EndsInsideXmlTag(std::string_view text) {
  bool in_tag = false;
  char quote = 0;
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (quote != 0) {
      if (c == quote) quote = 0;
    } else if (in_tag) {
      if (c == '"' || c == '\'') {
        quote = c;
      } else if (c == '>') {
        in_tag = false;
      }
    } else if (text.substr(i, 4) == "<!--") {
      const size_t close = text.find("-->", i + 4);
      if (close == std::string_view::npos) return true;
      i = close + 2;
    } else if (c == '<') {
      in_tag = true;
    }
  }
  return in_tag;
}

// What in a YAML text OpenCV 4.6's reader cannot take safely, in words; empty when nothing. Found
// by fuzz_calibration_import:
//  - A line whose first character after spaces is ':' (a mapping entry without a key): looking
//    for the key's end, OpenCV steps back over the spaces and can read the byte before its buffer
//    (reported upstream as OpenCV issue 28619), then throws std::length_error.
//  - A second document: after the first one's root collection OpenCV reads on, and a document
//    whose first line starts with '-' but not "---" makes it loop forever ("a: 1\n...\n-x").
//    So the text must be what OpenCV writes: directives ('%'), at most one "---" line, then one
//    block mapping at column 0 (the first line a key at column 0; none starting "..." or
//    "---"), which ends only with the text.
// `text` has LF line ends (WithLfLineEnds).
std::string YamlShapeProblem(std::string_view text) {
  bool in_root = false;
  bool seen_start = false;
  size_t start = 0;
  while (start < text.size()) {
    size_t end = text.find('\n', start);
    if (end == std::string_view::npos) end = text.size();
    std::string_view line = text.substr(start, end - start);
    start = end + 1;
    const size_t first = line.find_first_not_of(' ');
    if (first == std::string_view::npos || line[first] == '#') continue;
    if (line[first] == ':') return "a YAML line starts with ':' (its key is missing)";
    const bool marker = first == 0 && (line.starts_with("---") || line.starts_with("..."));
    if (in_root) {
      if (marker) return "a YAML text holds one document (a line starts with '---' or '...')";
      continue;
    }
    if (first == 0 && line.front() == '%') continue;  // a directive
    if (marker && !seen_start && line.starts_with("---")) {
      const std::string_view rest = Trim(line.substr(3));
      if (!rest.empty() && rest.front() != '#') {
        return "the YAML's \"---\" line holds more (its mapping starts on the next line)";
      }
      seen_start = true;
      continue;
    }
    const char c = line[first];
    if (first != 0 || !(std::isalnum(static_cast<unsigned char>(c)) || c == '_')) {
      return "the YAML's root must be a mapping of keys at column 0, as OpenCV writes it";
    }
    in_root = true;
  }
  return "";
}

// The text with CR LF and lone CR line ends made LF. OpenCV's readers take a CR for the end of a
// line but split lines at LF only, so what follows a lone CR on its line was lost, and a tag left
// open there crashed OpenCV 4.6 ("<?xml a=\r>"; found by fuzz_calibration_import).
std::string WithLfLineEnds(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (size_t i = 0; i < text.size(); ++i) {
    if (text[i] != '\r') {
      out += text[i];
    } else if (i + 1 >= text.size() || text[i + 1] != '\n') {
      out += '\n';
    }
  }
  return out;
}

// Opens `text` for reading. cv::FileStorage throws on a malformed text; that becomes a Status.
Status OpenStorage(const std::string& text, const std::string& name, cv::FileStorage* fs) {
  // A UTF-8 byte order mark (some editors write one) would hide the format's first character.
  const std::string_view kBom = "\xEF\xBB\xBF";
  const std::string body = WithLfLineEnds(
      std::string_view(text).starts_with(kBom) ? std::string_view(text).substr(kBom.size()) : text);
  // OpenCV detects the format from the text's start: XML ('<'), JSON ('{'), YAML ("%YAML").
  const std::string source = LooksLikeYamlWithoutHeader(body) ? "%YAML:1.0\n" + body : body;
  // OpenCV reads a text in memory up to its first NUL byte, which is what the checks below must
  // see; and a text file holds none.
  if (source.find('\0') != std::string::npos) {
    return InvalidArgument(name +
                           ": not a readable OpenCV FileStorage text (XML or YAML): it holds a NUL "
                           "byte (is it a binary file?)");
  }
  const std::string_view start = Trim(source);
  if (start.starts_with('<') && EndsInsideXmlTag(source)) {
    return InvalidArgument(name +
                           ": not a readable OpenCV FileStorage text (XML or YAML): the XML ends "
                           "inside a tag or comment");
  }
  if (start.starts_with('%')) {
    if (std::string problem = YamlShapeProblem(source); !problem.empty()) {
      return InvalidArgument(name +
                             ": not a readable OpenCV FileStorage text (XML or YAML): " + problem);
    }
  }
  try {
    if (!fs->open(source, cv::FileStorage::READ | cv::FileStorage::MEMORY) || !fs->isOpened()) {
      return InvalidArgument(name + ": not a readable OpenCV FileStorage text (XML or YAML)");
    }
  } catch (const cv::Exception& e) {
    return InvalidArgument(name +
                           ": not a readable OpenCV FileStorage text (XML or YAML): " + e.msg);
  } catch (const std::exception& e) {
    // OpenCV's readers also let the standard library's exceptions out: OpenCV 4.6's YAML reader
    // throws std::length_error on a key it measures as negative (found by fuzz_calibration_import).
    return InvalidArgument(name +
                           ": not a readable OpenCV FileStorage text (XML or YAML): " + e.what());
  }
  return Status::Ok();
}

// The first top-level node among `keys` that exists (with its key), or an empty node.
cv::FileNode FindNode(const cv::FileStorage& fs, std::initializer_list<const char*> keys,
                      std::string* found_key) {
  for (const char* key : keys) {
    cv::FileNode node = fs[key];
    if (!node.empty() && !node.isNone()) {
      *found_key = key;
      return node;
    }
  }
  return cv::FileNode();
}

// The largest matrix ReadNumbers takes (the largest campos needs: 14 distortion coefficients).
constexpr int kMaxMatrixValues = 64;

// The numbers of a matrix node (!!opencv-matrix / type_id="opencv-matrix", row-major), a sequence
// of numbers, or a single number. *rows and *cols give the matrix's shape (a sequence: n x 1).
Result<std::vector<double>> ReadNumbers(const cv::FileNode& node, const std::string& what,
                                        int* rows, int* cols) {
  std::vector<double> values;
  if (node.isMap()) {
    // OpenCV allocates rows x cols elements before it reads the data: a matrix of 2^31 columns
    // asked for 48 GB (found by tests/fuzz/fuzz_calibration_import). campos reads at most 14
    // values, so the shape is checked first (and OpenCV then checks the data against it).
    const cv::FileNode rows_node = node["rows"];
    const cv::FileNode cols_node = node["cols"];
    const cv::FileNode data = node["data"];
    if (!rows_node.isInt() || !cols_node.isInt() ||
        !(data.isSeq() || data.isInt() || data.isReal())) {
      return InvalidArgument(what + " is not an opencv-matrix (rows, cols, dt, data)");
    }
    const int mat_rows = static_cast<int>(rows_node);
    const int mat_cols = static_cast<int>(cols_node);
    if (mat_rows < 1 || mat_cols < 1 || mat_rows > kMaxMatrixValues ||
        mat_cols > kMaxMatrixValues || mat_rows * mat_cols > kMaxMatrixValues) {
      return InvalidArgument(what + " is a " + std::to_string(mat_rows) + "x" +
                             std::to_string(mat_cols) + " matrix; campos reads matrices of 1 to " +
                             std::to_string(kMaxMatrixValues) + " values");
    }
    cv::Mat m;
    cv::read(node, m, cv::Mat());
    if (m.empty()) {
      return InvalidArgument(what +
                             " is neither an opencv-matrix (rows, cols, dt, data) nor a "
                             "sequence of numbers");
    }
    m = m.reshape(1);
    cv::Mat d;
    m.convertTo(d, CV_64F);
    *rows = d.rows;
    *cols = d.cols;
    for (int r = 0; r < d.rows; ++r) {
      for (int c = 0; c < d.cols; ++c) values.push_back(d.at<double>(r, c));
    }
  } else if (node.isSeq()) {
    for (const cv::FileNode& item : node) {
      if (!item.isReal() && !item.isInt()) {
        return InvalidArgument(what + " holds an element that is not a number");
      }
      values.push_back(static_cast<double>(item));
    }
    *rows = static_cast<int>(values.size());
    *cols = 1;
  } else if (node.isReal() || node.isInt()) {
    values.push_back(static_cast<double>(node));
    *rows = 1;
    *cols = 1;
  } else {
    return InvalidArgument(what + " is not a matrix or a sequence of numbers");
  }
  for (double v : values) {
    if (!std::isfinite(v)) return InvalidArgument(what + " holds a value that is not finite");
  }
  return values;
}

struct OpenCvIntrinsics {
  Intrinsics intrinsics;
  Distortion distortion;
  cv::Size image_size{0, 0};  // 0 x 0: not in the file
};

Result<OpenCvIntrinsics> ReadIntrinsicsOrThrow(const std::string& text, const std::string& name) {
  cv::FileStorage fs;
  Status opened = OpenStorage(text, name, &fs);
  if (!opened.ok()) return opened;
  OpenCvIntrinsics out;

  std::string key;
  cv::FileNode k_node = FindNode(fs, {"camera_matrix", "cameraMatrix", "K"}, &key);
  if (k_node.empty()) {
    return InvalidArgument(name + ": no camera_matrix node (also looked for cameraMatrix and K)");
  }
  int rows = 0;
  int cols = 0;
  auto k = ReadNumbers(k_node, name + ": " + key, &rows, &cols);
  if (!k.ok()) return k.status();
  if (k->size() != 9) {
    return InvalidArgument(name + ": " + key + " must be 3x3; it has " + std::to_string(k->size()) +
                           " values");
  }
  const std::vector<double>& m = *k;  // row-major
  const double scale = std::max(std::abs(m[0]), std::abs(m[4]));
  if (std::abs(m[3]) > 1e-12 * scale || std::abs(m[6]) > 1e-12 || std::abs(m[7]) > 1e-12 ||
      std::abs(m[8] - 1) > 1e-12) {
    return InvalidArgument(name + ": " + key +
                           " is not of the form [fx skew cx; 0 fy cy; 0 0 1] (pixels)");
  }
  out.intrinsics = {.fx = m[0], .fy = m[4], .cx = m[2], .cy = m[5], .skew = m[1]};

  cv::FileNode d_node =
      FindNode(fs, {"distortion_coefficients", "distCoeffs", "dist_coeffs", "D"}, &key);
  if (!d_node.empty()) {
    auto d = ReadNumbers(d_node, name + ": " + key, &rows, &cols);
    if (!d.ok()) return d.status();
    std::vector<double> c = *d;
    if (c.size() != 4 && c.size() != 5 && c.size() != 8 && c.size() != 12 && c.size() != 14) {
      return InvalidArgument(name + ": " + key + " has " + std::to_string(c.size()) +
                             " values; OpenCV's models have 4, 5, 8, 12 or 14");
    }
    for (size_t i = 5; i < c.size(); ++i) {
      if (c[i] != 0) {
        return InvalidArgument(
            name + ": " + key +
            " uses OpenCV's rational, thin-prism or tilted model (coefficient " +
            std::to_string(i + 1) + " of " + std::to_string(c.size()) +
            " is not zero); campos supports k1 k2 p1 p2 k3 only: recalibrate without "
            "CALIB_RATIONAL_MODEL, CALIB_THIN_PRISM_MODEL and CALIB_TILTED_MODEL");
      }
    }
    c.resize(5, 0.0);
    const bool any = c[0] != 0 || c[1] != 0 || c[2] != 0 || c[3] != 0 || c[4] != 0;
    out.distortion = {.model = any ? DistortionModel::kOpenCv : DistortionModel::kNone,
                      .k1 = c[0],
                      .k2 = c[1],
                      .p1 = c[2],
                      .p2 = c[3],
                      .k3 = c[4]};
  }

  cv::FileNode w = fs["image_width"];
  cv::FileNode h = fs["image_height"];
  if (!w.empty() || !h.empty()) {
    auto whole = [](const cv::FileNode& n) {
      if (n.empty() || !(n.isInt() || n.isReal())) return -1.0;
      const double v = static_cast<double>(n);
      return v >= 1 && v <= kMaxImageSidePx && v == std::floor(v) ? v : -1.0;
    };
    const double wv = whole(w);
    const double hv = whole(h);
    if (wv < 0 || hv < 0) {
      return InvalidArgument(name +
                             ": image_width and image_height must both be given as whole "
                             "numbers of pixels, 1 to " +
                             std::to_string(kMaxImageSidePx));
    }
    out.image_size = cv::Size(static_cast<int>(wv), static_cast<int>(hv));
  }
  return out;
}

struct Pose {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
};

Result<Pose> ReadExtrinsicsOrThrow(const std::string& text, const std::string& name,
                                   double unit_m) {
  Pose pose;
  if (Trim(text).empty()) return pose;
  cv::FileStorage fs;
  Status opened = OpenStorage(text, name, &fs);
  if (!opened.ok()) return opened;
  Eigen::Vector3d v[2];
  const char* keys[2] = {"rvec", "tvec"};
  for (int i = 0; i < 2; ++i) {
    cv::FileNode node = fs[keys[i]];
    if (node.empty() || node.isNone()) {
      return InvalidArgument(name + ": no " + std::string(keys[i]) + " node");
    }
    int rows = 0;
    int cols = 0;
    auto values = ReadNumbers(node, name + ": " + keys[i], &rows, &cols);
    if (!values.ok()) return values.status();
    if (values->size() != 3) {
      return InvalidArgument(name + ": " + keys[i] + " must have 3 values; it has " +
                             std::to_string(values->size()));
    }
    v[i] = Eigen::Vector3d((*values)[0], (*values)[1], (*values)[2]);
  }
  pose.rotation = RotationFromRodrigues(v[0]);
  pose.translation = v[1] * unit_m;
  return pose;
}

// The readers above with cv::Exception (thrown by FileStorage on a malformed node), and any other
// exception OpenCV lets out, turned into a Status naming the text.
Result<OpenCvIntrinsics> ReadIntrinsics(const std::string& text, const std::string& name) {
  try {
    return ReadIntrinsicsOrThrow(text, name);
  } catch (const cv::Exception& e) {
    return InvalidArgument(name + ": OpenCV could not read the intrinsics: " + e.msg);
  } catch (const std::exception& e) {
    return InvalidArgument(name + ": OpenCV could not read the intrinsics: " + e.what());
  }
}

Result<Pose> ReadExtrinsics(const std::string& text, const std::string& name, double unit_m) {
  try {
    return ReadExtrinsicsOrThrow(text, name, unit_m);
  } catch (const cv::Exception& e) {
    return InvalidArgument(name + ": OpenCV could not read the extrinsics: " + e.msg);
  } catch (const std::exception& e) {
    return InvalidArgument(name + ": OpenCV could not read the extrinsics: " + e.what());
  }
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

bool OpenCvImportOptions::IsValid(std::string* error) const {
  if (!std::isfinite(translation_unit_m) || !(translation_unit_m > 0)) {
    *error = "translation_unit_m must be a positive number of metres (0.01 for centimetres)";
    return false;
  }
  if (image_size.width < 0 || image_size.height < 0 || image_size.width > kMaxImageSidePx ||
      image_size.height > kMaxImageSidePx || (image_size.width == 0) != (image_size.height == 0)) {
    *error = "image_size must be 0 x 0 (take it from the intrinsics) or 1 to " +
             std::to_string(kMaxImageSidePx) + " pixels each way";
    return false;
  }
  return true;
}

Result<Calibration> ImportOpenCv(const std::string& intrinsics_text,
                                 const std::string& extrinsics_text,
                                 const OpenCvImportOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidArgument(why);
  const std::string& iname = options.intrinsics_name;
  const std::string& ename = options.extrinsics_name;
  auto in = ReadIntrinsics(intrinsics_text, iname);
  if (!in.ok()) return in.status();
  auto pose = ReadExtrinsics(extrinsics_text, ename, options.translation_unit_m);
  if (!pose.ok()) return pose.status();
  Calibration c;
  c.camera.image_size = options.image_size.width > 0 ? options.image_size : in->image_size;
  if (c.camera.image_size.width <= 0) {
    return InvalidArgument(iname +
                           ": no image_width and image_height; give the image size "
                           "(pixels) with the import");
  }
  c.camera.intrinsics = in->intrinsics;
  c.camera.distortion = in->distortion;
  c.camera.rotation = pose->rotation;
  c.camera.translation = pose->translation;
  c.ground_z_m = 0;
  c.source = "opencv " + iname;
  if (!Trim(extrinsics_text).empty()) c.source += " + " + ename;
  if (!c.IsValid(&why)) return InvalidArgument(iname + ": " + why);
  return c;
}

}  // namespace campos::engine::calib
