#include "engine/detect/cnn_detector.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <numeric>
#include <optional>
#include <sstream>

#include <opencv2/dnn.hpp>
#include <opencv2/imgproc.hpp>

#include "engine/object_class.hpp"
#include "engine/sha256.hpp"

namespace campos::engine::detect {
namespace {

constexpr int kDefaultLongSide = 416;
constexpr int kMaxInputSide = 4096;
// NanoDet's normalisation of the BGR planes: (x - mean) / std, channel by channel.
constexpr std::array<float, 3> kMean = {103.53f, 116.28f, 123.675f};
constexpr std::array<float, 3> kStd = {57.375f, 57.12f, 58.395f};
// The size a model that takes any size is tried at when loaded: a 768x576 camera's.
const cv::Size kTrialInput(416, 320);

std::string ShapeText(const std::vector<int>& shape) {
  std::ostringstream out;
  out << '[';
  for (std::size_t i = 0; i < shape.size(); ++i) out << (i ? ", " : "") << shape[i];
  out << ']';
  return out.str();
}

std::string SizeText(cv::Size size) {
  return std::to_string(size.width) + "x" + std::to_string(size.height);
}

int Cells(cv::Size input, int stride) { return (input.width / stride) * (input.height / stride); }

// The COCO labels FromCocoLabel keeps, with their classes.
struct KeptLabel {
  int label;
  ObjectClass cls;
};
const std::vector<KeptLabel>& KeptLabels() {
  static const std::vector<KeptLabel> kept = [] {
    std::vector<KeptLabel> labels;
    for (int label = 0; label < kNanoDetClasses; ++label) {
      if (auto cls = FromCocoLabel(label)) labels.push_back({label, *cls});
    }
    return labels;
  }();
  return kept;
}

// The expectation of the softmax over `bins` values: sum_j j e^(b_j - m) / sum_j e^(b_j - m),
// with m the largest (so no exponential overflows).
float SoftmaxExpectation(const float* bins) {
  const float m = *std::max_element(bins, bins + kNanoDetBins);
  float sum = 0, weighted = 0;
  for (int j = 0; j < kNanoDetBins; ++j) {
    const float e = std::exp(bins[j] - m);
    sum += e;
    weighted += static_cast<float>(j) * e;
  }
  return weighted / sum;
}

float Iou(const cv::Rect2f& a, const cv::Rect2f& b) {
  const float inter = (a & b).area();
  const float uni = a.area() + b.area() - inter;
  return uni > 0 ? inter / uni : 0.0f;
}

// --- A minimal protobuf reader: enough of the wire format to find an ONNX model's input. ---

struct Field {
  std::uint64_t number = 0;
  int wire = 0;              // 0 varint, 1 64-bit, 2 length-delimited, 5 32-bit
  std::uint64_t varint = 0;  // wire 0
  std::string_view payload;  // wire 2
};

class ProtoReader {
 public:
  explicit ProtoReader(std::string_view bytes) : rest_(bytes) {}

  // The next field into `field`; false at the end of the message or when it is malformed
  // (then failed()).
  bool Next(Field* field) {
    if (rest_.empty() || failed_) return false;
    std::uint64_t tag;
    if (!Varint(&tag)) return Fail();
    field->number = tag >> 3;
    field->wire = static_cast<int>(tag & 7);
    if (field->number == 0) return Fail();
    switch (field->wire) {
      case 0:
        return Varint(&field->varint) || Fail();
      case 1:
        return Skip(8) || Fail();
      case 2: {
        std::uint64_t length;
        if (!Varint(&length) || length > rest_.size()) return Fail();
        field->payload = rest_.substr(0, length);
        rest_.remove_prefix(length);
        return true;
      }
      case 5:
        return Skip(4) || Fail();
      default:  // 3 and 4 (groups) are not in ONNX; 6 and 7 do not exist
        return Fail();
    }
  }
  bool failed() const { return failed_; }

 private:
  bool Varint(std::uint64_t* value) {
    *value = 0;
    for (int shift = 0; shift < 64 && !rest_.empty(); shift += 7) {
      const auto byte = static_cast<std::uint8_t>(rest_.front());
      rest_.remove_prefix(1);
      *value |= std::uint64_t{byte & 0x7fu} << shift;
      if ((byte & 0x80) == 0) return true;
    }
    return false;
  }
  bool Skip(std::size_t n) {
    if (n > rest_.size()) return false;
    rest_.remove_prefix(n);
    return true;
  }
  bool Fail() {
    failed_ = true;
    return false;
  }

  std::string_view rest_;
  bool failed_ = false;
};

// ONNX's field numbers (onnx.proto).
constexpr std::uint64_t kModelGraph = 7;
constexpr std::uint64_t kGraphInitializer = 5;
constexpr std::uint64_t kGraphInput = 11;
constexpr std::uint64_t kTensorName = 8;
constexpr std::uint64_t kValueInfoName = 1;
constexpr std::uint64_t kValueInfoType = 2;
constexpr std::uint64_t kTypeTensor = 1;
constexpr std::uint64_t kTensorTypeShape = 2;
constexpr std::uint64_t kShapeDim = 1;
constexpr std::uint64_t kDimValue = 1;

// The first length-delimited field `number` of `message`; nothing when absent or malformed.
std::optional<std::string_view> SubMessage(std::string_view message, std::uint64_t number) {
  ProtoReader reader(message);
  Field f;
  while (reader.Next(&f)) {
    if (f.number == number && f.wire == 2) return f.payload;
  }
  return std::nullopt;
}

// A ValueInfoProto's name and tensor dimensions (-1: symbolic or unset); false when malformed.
bool ReadValueInfo(std::string_view message, OnnxInput* out) {
  ProtoReader reader(message);
  Field f;
  std::optional<std::string_view> type;
  while (reader.Next(&f)) {
    if (f.number == kValueInfoName && f.wire == 2) out->name = std::string(f.payload);
    if (f.number == kValueInfoType && f.wire == 2) type = f.payload;
  }
  if (reader.failed()) return false;
  if (!type) return true;
  auto tensor = SubMessage(*type, kTypeTensor);
  if (!tensor) return true;
  auto shape = SubMessage(*tensor, kTensorTypeShape);
  if (!shape) return true;
  ProtoReader dims(*shape);
  while (dims.Next(&f)) {
    if (f.number != kShapeDim || f.wire != 2) continue;
    std::int64_t value = -1;
    ProtoReader dim(f.payload);
    Field d;
    while (dim.Next(&d)) {
      if (d.number == kDimValue && d.wire == 0 && d.varint > 0 &&
          d.varint < static_cast<std::uint64_t>(std::numeric_limits<int>::max())) {
        value = static_cast<std::int64_t>(d.varint);
      }
    }
    if (dim.failed()) return false;
    out->dims.push_back(value);
  }
  return !dims.failed();
}

// The next model's serial, process-wide: the thread caches' keys.
std::atomic<std::uint64_t> next_serial{1};

}  // namespace

bool CnnOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& message) {
    if (error) *error = message;
    return false;
  };
  const bool from_frame = input_width == 0 && input_height == 0;
  if (!from_frame) {
    if (input_width <= 0 || input_height <= 0 || input_width % 32 || input_height % 32 ||
        input_width > kMaxInputSide || input_height > kMaxInputSide) {
      return fail(
          "input_width and input_height must both be 0 (from the frame) or both positive "
          "multiples of 32 up to " +
          std::to_string(kMaxInputSide) + ", not " + std::to_string(input_width) + "x" +
          std::to_string(input_height));
    }
  }
  if (!(min_score > 0 && min_score <= 1)) return fail("min_score must be in (0, 1]");
  if (!(nms_iou > 0 && nms_iou <= 1)) return fail("nms_iou must be in (0, 1]");
  return true;
}

cv::Size CnnInputSize(cv::Size frame, const CnnOptions& options) {
  if (options.input_width > 0 && options.input_height > 0) {
    return {options.input_width, options.input_height};
  }
  const int long_side = std::max(frame.width, frame.height);
  const int short_side = std::min(frame.width, frame.height);
  if (long_side <= 0) return {kDefaultLongSide, kDefaultLongSide};
  const double scaled = static_cast<double>(kDefaultLongSide) * short_side / long_side;
  const int rounded = std::max(32, static_cast<int>(std::lround(scaled / 32)) * 32);
  return frame.width >= frame.height ? cv::Size(kDefaultLongSide, rounded)
                                     : cv::Size(rounded, kDefaultLongSide);
}

Result<NanoDetLayout> MatchNanoDetOutputs(const std::vector<std::vector<int>>& shapes,
                                          cv::Size input) {
  const std::string prefix = "the model's outputs are not NanoDet's: ";
  const std::string expected =
      "NanoDet has 6: for each stride 8, 16, 32 class scores [1, N, " +
      std::to_string(kNanoDetClasses) + "] and box distributions [1, N, " +
      std::to_string(kNanoDetBoxValues) + "], N = " + std::to_string(Cells(input, 8)) + ", " +
      std::to_string(Cells(input, 16)) + ", " + std::to_string(Cells(input, 32)) + " cells for a " +
      SizeText(input) + " input";
  auto refuse = [&](const std::string& why) {
    return InvalidArgument(prefix + why + "; " + expected);
  };
  if (shapes.empty()) return refuse("the net has no outputs");
  NanoDetLayout layout;
  layout.scores.fill(-1);
  layout.boxes.fill(-1);
  for (std::size_t i = 0; i < shapes.size(); ++i) {
    const std::vector<int>& shape = shapes[i];
    const std::string which = "output " + std::to_string(i) + " " + ShapeText(shape);
    const bool rank_ok = shape.size() == 2 || (shape.size() == 3 && shape[0] == 1);
    if (!rank_ok) return refuse(which + " is not [1, N, C]");
    const int rows = shape[shape.size() - 2];
    const int last = shape.back();
    std::array<int, 3>* slot = nullptr;
    if (last == kNanoDetClasses) slot = &layout.scores;
    if (last == kNanoDetBoxValues) slot = &layout.boxes;
    if (!slot) {
      return refuse(which + ": its last dimension is neither " + std::to_string(kNanoDetClasses) +
                    " (class scores) nor " + std::to_string(kNanoDetBoxValues) + " (4 sides x " +
                    std::to_string(kNanoDetBins) + " bins)");
    }
    int k = -1;
    for (int s = 0; s < 3; ++s) {
      if (rows == Cells(input, kNanoDetStrides[s])) k = s;
    }
    if (k < 0) return refuse(which + ": its " + std::to_string(rows) + " cells match no stride");
    const char* kind = slot == &layout.scores ? "class scores" : "box distributions";
    if ((*slot)[k] >= 0) {
      return refuse("outputs " + std::to_string((*slot)[k]) + " and " + std::to_string(i) +
                    " are both the " + kind + " of stride " + std::to_string(kNanoDetStrides[k]));
    }
    (*slot)[k] = static_cast<int>(i);
  }
  std::string missing;
  for (int k = 0; k < 3; ++k) {
    const std::string n = std::to_string(Cells(input, kNanoDetStrides[k]));
    const std::string stride = "stride " + std::to_string(kNanoDetStrides[k]);
    if (layout.scores[k] < 0) {
      missing += (missing.empty() ? "" : ", ") + stride + " lacks its class scores [1, " + n +
                 ", " + std::to_string(kNanoDetClasses) + "]";
    }
    if (layout.boxes[k] < 0) {
      missing += (missing.empty() ? "" : ", ") + stride + " lacks its box distributions [1, " + n +
                 ", " + std::to_string(kNanoDetBoxValues) + "]";
    }
  }
  if (!missing.empty()) return refuse(missing);
  // Each output filled a distinct (kind, stride) slot and all six are filled: six outputs.
  return layout;
}

std::vector<Detection> DecodeNanoDet(const std::vector<cv::Mat>& outputs, cv::Size input,
                                     cv::Size frame, const CnnOptions& options) {
  std::vector<std::vector<int>> shapes;
  for (const cv::Mat& m : outputs) {
    if (m.type() != CV_32F || !m.isContinuous()) return {};
    shapes.emplace_back(m.size.p, m.size.p + m.dims);
  }
  auto layout = MatchNanoDetOutputs(shapes, input);
  if (!layout.ok() || frame.width <= 0 || frame.height <= 0) return {};

  struct Candidate {
    cv::Rect2f box;  // input pixels
    float score;
    ObjectClass cls;
  };
  std::vector<Candidate> candidates;
  const auto& kept = KeptLabels();
  const auto width = static_cast<float>(input.width);
  const auto height = static_cast<float>(input.height);
  for (int k = 0; k < 3; ++k) {
    const int stride = kNanoDetStrides[k];
    const int columns = input.width / stride;
    const int cells = Cells(input, stride);
    const float* scores = outputs[layout->scores[k]].ptr<float>();
    const float* boxes = outputs[layout->boxes[k]].ptr<float>();
    for (int i = 0; i < cells; ++i) {
      const float* cell_scores = scores + static_cast<std::size_t>(i) * kNanoDetClasses;
      float best = options.min_score;
      const KeptLabel* best_label = nullptr;
      for (const KeptLabel& label : kept) {
        const float v = cell_scores[label.label];
        if (!std::isfinite(v)) continue;  // not a score: a broken net's output
        if (v > best || (!best_label && v >= best)) {
          best = v;
          best_label = &label;
        }
      }
      if (!best_label) continue;
      const float* bins = boxes + static_cast<std::size_t>(i) * kNanoDetBoxValues;
      const auto s = static_cast<float>(stride);
      const float cx = (static_cast<float>(i % columns) + 0.5f) * s;
      const float cy = (static_cast<float>(i / columns) + 0.5f) * s;
      const float left = cx - SoftmaxExpectation(bins) * s;
      const float top = cy - SoftmaxExpectation(bins + kNanoDetBins) * s;
      const float right = cx + SoftmaxExpectation(bins + 2 * kNanoDetBins) * s;
      const float bottom = cy + SoftmaxExpectation(bins + 3 * kNanoDetBins) * s;
      if (!std::isfinite(left) || !std::isfinite(top) || !std::isfinite(right) ||
          !std::isfinite(bottom)) {
        continue;
      }
      const float l = std::clamp(left, 0.0f, width), r = std::clamp(right, 0.0f, width);
      const float t = std::clamp(top, 0.0f, height), b = std::clamp(bottom, 0.0f, height);
      if (r <= l || b <= t) continue;
      candidates.push_back({cv::Rect2f(l, t, r - l, b - t), best, best_label->cls});
    }
  }

  // Highest score first; stable, so that equal scores keep cell order (stride 8 first).
  std::vector<std::size_t> order(candidates.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return candidates[a].score > candidates[b].score;
  });
  std::vector<char> suppressed(candidates.size(), 0);
  const float fx = static_cast<float>(frame.width) / width;
  const float fy = static_cast<float>(frame.height) / height;
  std::vector<Detection> detections;
  for (std::size_t n = 0; n < order.size(); ++n) {
    if (suppressed[order[n]]) continue;
    const Candidate& c = candidates[order[n]];
    for (std::size_t m = n + 1; m < order.size(); ++m) {
      const Candidate& other = candidates[order[m]];
      if (!suppressed[order[m]] && other.cls == c.cls && Iou(c.box, other.box) > options.nms_iou) {
        suppressed[order[m]] = 1;
      }
    }
    // IoU is unchanged by scaling the axes, so suppressing in input pixels is suppressing in
    // the frame's.
    Detection d;
    d.box_px = cv::Rect2f(c.box.x * fx, c.box.y * fy, c.box.width * fx, c.box.height * fy);
    const float mid = d.box_px.x + d.box_px.width / 2;
    d.centroid_px = {mid, d.box_px.y + d.box_px.height / 2};
    d.foot_px = {mid, d.box_px.y + d.box_px.height};
    d.head_px = {mid, d.box_px.y};
    d.area_px = d.box_px.area();
    d.score = c.score;
    d.cls = c.cls;
    detections.push_back(d);
  }
  return detections;
}

Result<OnnxInput> ReadOnnxInput(std::string_view onnx_bytes) {
  const std::string not_onnx = "not an ONNX model: ";
  ProtoReader model(onnx_bytes);
  Field f;
  std::optional<std::string_view> graph;
  while (model.Next(&f)) {
    if (f.number == kModelGraph && f.wire == 2) graph = f.payload;
  }
  if (model.failed()) return InvalidArgument(not_onnx + "the bytes are not a protobuf message");
  if (!graph) return InvalidArgument(not_onnx + "it has no graph");
  std::vector<std::string> initializers;
  std::vector<std::string_view> inputs;
  ProtoReader reader(*graph);
  while (reader.Next(&f)) {
    if (f.wire != 2) continue;
    if (f.number == kGraphInitializer) {
      ProtoReader tensor(f.payload);
      Field t;
      while (tensor.Next(&t)) {
        if (t.number == kTensorName && t.wire == 2) initializers.emplace_back(t.payload);
      }
      if (tensor.failed()) return InvalidArgument(not_onnx + "an initializer is malformed");
    }
    if (f.number == kGraphInput) inputs.push_back(f.payload);
  }
  if (reader.failed()) return InvalidArgument(not_onnx + "its graph is malformed");
  // Older IR versions list the initializers among the inputs too: the image is the other one.
  std::vector<OnnxInput> images;
  for (std::string_view message : inputs) {
    OnnxInput input;
    if (!ReadValueInfo(message, &input)) return InvalidArgument(not_onnx + "an input is malformed");
    if (std::find(initializers.begin(), initializers.end(), input.name) == initializers.end()) {
      images.push_back(std::move(input));
    }
  }
  if (images.size() != 1) {
    return InvalidArgument("the model has " + std::to_string(images.size()) +
                           " inputs; a detector has one, the image [1, 3, H, W]");
  }
  return std::move(images.front());
}

// One thread's net for one model and input size.
struct CnnModel::ThreadNet {
  cv::dnn::Net net;
  std::vector<std::string> output_names;
};

struct CnnModel::Key {};

CnnModel::CnnModel(Key, std::string bytes, std::string sha256, cv::Size fixed)
    : bytes_(std::move(bytes)),
      sha256_(std::move(sha256)),
      fixed_input_(fixed),
      serial_(next_serial.fetch_add(1)),
      alive_(std::make_shared<const int>(0)) {}

Result<std::shared_ptr<const CnnModel>> CnnModel::FromBytes(std::string onnx_bytes,
                                                            std::string_view expected_sha256) {
  std::string sha256 = Sha256Hex(onnx_bytes);
  if (!expected_sha256.empty()) {
    auto expected = NormaliseSha256Hex(expected_sha256);
    if (!expected) {
      return InvalidArgument("the expected checksum \"" + std::string(expected_sha256) +
                             "\" is not a SHA-256 (64 hexadecimal digits)");
    }
    if (*expected != sha256) {
      return DataLoss("the model's checksum does not match: its SHA-256 is " + sha256 +
                      ", expected " + *expected + " (a corrupt or different file)");
    }
  }
  auto input = ReadOnnxInput(onnx_bytes);
  if (!input.ok()) return input.status();
  const std::vector<std::int64_t>& dims = input->dims;
  const std::string input_text = [&] {
    std::vector<int> shape(dims.begin(), dims.end());
    return "its input \"" + input->name + "\" is " + ShapeText(shape) + " (-1: free)";
  }();
  if (dims.size() != 4 || (dims[0] != 1 && dims[0] != -1) || (dims[1] != 3 && dims[1] != -1)) {
    return InvalidArgument("the model does not take a BGR image [1, 3, H, W]: " + input_text);
  }
  cv::Size fixed;
  if (dims[2] > 0 && dims[3] > 0) {
    fixed = cv::Size(static_cast<int>(dims[3]), static_cast<int>(dims[2]));
    if (fixed.width % 32 || fixed.height % 32) {
      return InvalidArgument("the model's input is " + SizeText(fixed) + ", not multiples of 32 (" +
                             input_text + ")");
    }
  } else if (dims[2] > 0 || dims[3] > 0) {
    return InvalidArgument("the model fixes one side of its input and not the other: " +
                           input_text);
  }
  auto model =
      std::make_shared<const CnnModel>(Key{}, std::move(onnx_bytes), std::move(sha256), fixed);
  // The trial: it builds this thread's net (OpenCV's own parse) and shows the outputs' shapes.
  const cv::Size trial = fixed.empty() ? kTrialInput : fixed;
  auto net = model->NetFor(trial);
  if (!net.ok()) return net.status();
  const cv::Mat blank(4, std::array<int, 4>{1, 3, trial.height, trial.width}.data(), CV_32F,
                      cv::Scalar(0));
  std::vector<cv::Mat> outputs;
  if (Status s = Forward(**net, blank, &outputs); !s.ok()) {
    return InvalidArgument("the model does not run on a blank " + SizeText(trial) +
                           " image: " + s.message());
  }
  std::vector<std::vector<int>> shapes;
  for (const cv::Mat& m : outputs) shapes.emplace_back(m.size.p, m.size.p + m.dims);
  auto layout = MatchNanoDetOutputs(shapes, trial);
  if (!layout.ok()) return layout.status();
  for (const cv::Mat& m : outputs) {
    if (m.type() != CV_32F) {
      return InvalidArgument("the model's outputs are not NanoDet's: they are not 32-bit floats");
    }
  }
  return std::shared_ptr<const CnnModel>(std::move(model));
}

cv::Size CnnModel::InputSize(cv::Size frame, const CnnOptions& options) const {
  return fixed_input_.empty() ? CnnInputSize(frame, options) : fixed_input_;
}

Result<CnnModel::ThreadNet*> CnnModel::NetFor(cv::Size input) const {
  struct Entry {
    std::uint64_t serial;
    cv::Size input;
    std::weak_ptr<const int> alive;
    std::unique_ptr<ThreadNet> net;
  };
  thread_local std::vector<Entry> cache;
  for (Entry& e : cache) {
    if (e.serial == serial_ && e.input == input) return e.net.get();
  }
  // A miss: drop the nets of models that are gone before building one.
  std::erase_if(cache, [](const Entry& e) { return e.alive.expired(); });
  auto net = std::make_unique<ThreadNet>();
  try {
    net->net = cv::dnn::readNetFromONNX(bytes_.data(), bytes_.size());
    if (net->net.empty()) return InvalidArgument("not an ONNX model OpenCV can read (no layers)");
    net->net.setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
    net->net.setPreferableTarget(cv::dnn::DNN_TARGET_CPU);
    net->output_names = net->net.getUnconnectedOutLayersNames();
  } catch (const cv::Exception& e) {
    return InvalidArgument(std::string("not an ONNX model OpenCV can read: ") + e.what());
  } catch (const std::exception& e) {
    return ResourceExhausted(std::string("cannot build the model's net: ") + e.what());
  }
  cache.push_back({serial_, input, alive_, std::move(net)});
  return cache.back().net.get();
}

Status CnnModel::Forward(ThreadNet& net, const cv::Mat& blob, std::vector<cv::Mat>* outputs) {
  try {
    net.net.setInput(blob);
    net.net.forward(*outputs, net.output_names);
  } catch (const cv::Exception& e) {
    return Internal(std::string("the net failed: ") + e.what());
  } catch (const std::exception& e) {
    return ResourceExhausted(std::string("the net failed: ") + e.what());
  }
  return Status::Ok();
}

Result<std::vector<Detection>> CnnModel::Detect(const cv::Mat& bgr_or_grey,
                                                const CnnOptions& options) const {
  std::string error;
  if (!options.IsValid(&error)) return InvalidArgument("CNN options: " + error);
  if (bgr_or_grey.empty()) return InvalidArgument("the frame is empty");
  if (bgr_or_grey.depth() != CV_8U ||
      (bgr_or_grey.channels() != 1 && bgr_or_grey.channels() != 3 && bgr_or_grey.channels() != 4)) {
    return InvalidArgument("the frame must be 8-bit BGR, BGRA or grey");
  }
  const cv::Size input = InputSize(bgr_or_grey.size(), options);
  auto net = NetFor(input);
  if (!net.ok()) return net.status();

  // The frame resized to the input (its aspect not kept: DecodeNanoDet scales each axis back),
  // then the NCHW blob: plane c is (x_c - mean_c) / std_c.
  cv::Mat resized;
  if (bgr_or_grey.size() == input) {
    resized = bgr_or_grey;
  } else {
    cv::resize(bgr_or_grey, resized, input, 0, 0, cv::INTER_LINEAR);
  }
  cv::Mat bgr;
  if (resized.channels() == 1) {
    cv::cvtColor(resized, bgr, cv::COLOR_GRAY2BGR);
  } else if (resized.channels() == 4) {
    cv::cvtColor(resized, bgr, cv::COLOR_BGRA2BGR);
  } else {
    bgr = resized;
  }
  cv::Mat blob(4, std::array<int, 4>{1, 3, input.height, input.width}.data(), CV_32F);
  std::array<cv::Mat, 3> planes;
  cv::split(bgr, planes.data());
  for (int c = 0; c < 3; ++c) {
    cv::Mat plane(input.height, input.width, CV_32F, blob.ptr<float>(0, c));
    planes[c].convertTo(plane, CV_32F, 1.0 / kStd[c], -kMean[c] / kStd[c]);
  }

  std::vector<cv::Mat> outputs;
  if (Status s = Forward(**net, blob, &outputs); !s.ok()) return s;
  std::vector<std::vector<int>> shapes;
  for (const cv::Mat& m : outputs) shapes.emplace_back(m.size.p, m.size.p + m.dims);
  auto layout = MatchNanoDetOutputs(shapes, input);
  if (!layout.ok()) return layout.status();
  return DecodeNanoDet(outputs, input, bgr_or_grey.size(), options);
}

}  // namespace campos::engine::detect
