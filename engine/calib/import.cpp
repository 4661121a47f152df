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

#include "engine/calib/import_text.hpp"

namespace campos::engine::calib {
namespace {

using import_internal::Trim;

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
