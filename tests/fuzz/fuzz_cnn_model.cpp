// libFuzzer target: what the CNN detector reads from a model file before OpenCV does
// (engine/detect/cnn_detector.hpp), and the decoding of whatever a net outputs.
//
// Input layout: byte 0, then the rest.
//   byte 0 bit 0   0: the rest is an ONNX model's bytes, read by ReadOnnxInput (the hand-written
//                     protobuf reader that finds the model's input before any net is built);
//                  1: the rest fills NanoDet's six output tensors, cyclically, as float32 (NaN,
//                     infinities and huge logits included), decoded by DecodeNanoDet
//   byte 0 bits 1-2   (decoding) the input size: 64x64, 96x64, 32x32 or 128x96 (small: the
//                     suppression is quadratic in the boxes kept)
//   byte 0 bits 3-4   (decoding) min_score 0.1, 0.5, 1 or 1e-6; bit 5: nms_iou 0.5 (clear) or 1
//   byte 0 bit 6      (decoding) the frame twice the input's size (clear: the input's)
//
// Invariants (a broken one prints what happened, then traps):
//  - ReadOnnxInput: an error says "not an ONNX model: ..." or "the model has N inputs ..."; an
//    input it reads has a name that occurs in the bytes, and dimensions -1 or positive;
//  - DecodeNanoDet: every detection's box lies in the frame with a positive size and finite
//    coordinates, its score is at least min_score and at most the largest finite score given,
//    its class is one campos keeps (not unknown), its points are the box's centre, bottom centre
//    and top centre, scores are sorted highest first, and no two boxes of one class overlap by
//    more than nms_iou.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>
#include <string_view>
#include <vector>

#include <opencv2/core.hpp>

#include "engine/detect/cnn_detector.hpp"
#include "tests/fuzz/fuzz_check.hpp"

namespace {

using campos::engine::ObjectClass;
using campos::engine::detect::CnnOptions;
using campos::engine::detect::Detection;

// The input being checked (Fail prints it).
std::string current_input;

[[noreturn]] void Fail(const std::string& what) {
  campos::fuzz::Fail("fuzz_cnn_model", what, current_input);
}

void CheckOnnxInput(std::string_view bytes) {
  auto input = campos::engine::detect::ReadOnnxInput(bytes);
  if (!input.ok()) {
    const std::string m = input.status().message();  // status() is a copy
    if (m.rfind("not an ONNX model: ", 0) != 0 && m.rfind("the model has ", 0) != 0) {
      Fail("an unexpected refusal: " + m);
    }
    return;
  }
  if (!input->name.empty() && bytes.find(input->name) == std::string_view::npos) {
    Fail("the input's name is not in the bytes: " + input->name);
  }
  for (std::int64_t d : input->dims) {
    if (d != -1 && d <= 0) Fail("a dimension " + std::to_string(d));
  }
}

float Iou(const cv::Rect2f& a, const cv::Rect2f& b) {
  const float inter = (a & b).area();
  const float uni = a.area() + b.area() - inter;
  return uni > 0 ? inter / uni : 0.0f;
}

void CheckDecoding(std::uint8_t flags, std::string_view rest) {
  const cv::Size sizes[] = {{64, 64}, {96, 64}, {32, 32}, {128, 96}};
  const float min_scores[] = {0.1f, 0.5f, 1.0f, 1e-6f};
  const cv::Size input = sizes[(flags >> 1) & 3];
  CnnOptions options;
  options.min_score = min_scores[(flags >> 3) & 3];
  options.nms_iou = (flags & 0x20) ? 1.0f : 0.5f;
  const cv::Size frame = (flags & 0x40) ? cv::Size(input.width * 2, input.height * 2) : input;

  std::vector<cv::Mat> outputs;
  std::size_t at = 0;
  float largest_score = -INFINITY;
  for (int kind = 0; kind < 2; ++kind) {
    for (int stride : campos::engine::detect::kNanoDetStrides) {
      const int channels = kind == 0 ? campos::engine::detect::kNanoDetClasses
                                     : campos::engine::detect::kNanoDetBoxValues;
      const int dims[] = {1, (input.width / stride) * (input.height / stride), channels};
      cv::Mat m(3, dims, CV_32F, cv::Scalar(0));
      float* p = m.ptr<float>();
      const std::size_t n = m.total();
      for (std::size_t i = 0; i < n && rest.size() >= 4; ++i) {
        std::memcpy(&p[i], rest.data() + at % (rest.size() - 3), 4);
        at += 4;
        if (kind == 0 && std::isfinite(p[i])) largest_score = std::max(largest_score, p[i]);
      }
      if (kind == 0 && rest.size() < 4) largest_score = std::max(largest_score, 0.0f);
      outputs.push_back(m);
    }
  }
  const auto found = campos::engine::detect::DecodeNanoDet(outputs, input, frame, options);
  const cv::Rect2f bounds(0, 0, static_cast<float>(frame.width), static_cast<float>(frame.height));
  for (std::size_t i = 0; i < found.size(); ++i) {
    const Detection& d = found[i];
    const cv::Rect2f& b = d.box_px;
    if (!std::isfinite(b.x) || !std::isfinite(b.y) || !std::isfinite(b.width) ||
        !std::isfinite(b.height) || b.width <= 0 || b.height <= 0) {
      Fail("a box that is not finite and positive");
    }
    if (b.x < -1e-3f || b.y < -1e-3f || b.br().x > bounds.width * 1.0001f ||
        b.br().y > bounds.height * 1.0001f) {
      Fail("a box outside the frame");
    }
    if (!(d.score >= options.min_score) || d.score > largest_score) Fail("a score out of range");
    if (d.cls == ObjectClass::kUnknown) Fail("a detection of class unknown");
    const float mid = b.x + b.width / 2;
    if (d.centroid_px != cv::Point2f(mid, b.y + b.height / 2) ||
        d.foot_px != cv::Point2f(mid, b.y + b.height) || d.head_px != cv::Point2f(mid, b.y)) {
      Fail("the points are not the box's");
    }
    if (i > 0 && found[i - 1].score < d.score) Fail("not sorted by score");
    for (std::size_t j = 0; j < i; ++j) {
      if (found[j].cls == d.cls && Iou(found[j].box_px, b) > options.nms_iou * 1.0001f) {
        Fail("two boxes of one class overlap beyond nms_iou");
      }
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  current_input.assign(reinterpret_cast<const char*>(data), size);
  const std::uint8_t flags = data[0];
  const std::string_view rest(reinterpret_cast<const char*>(data + 1), size - 1);
  if ((flags & 1) == 0) {
    CheckOnnxInput(rest);
  } else {
    CheckDecoding(flags, rest);
  }
  return 0;
}
