// Tiny ONNX models for the CNN detector's tests, serialised here by hand in protobuf's wire
// format (no ONNX or protobuf library at build time): NanoDet's output shapes from a graph small
// enough to compute by hand, and variants with wrong outputs for the refusals.
//
// The graph: input "input" [1, 3, H, W] float (H and W fixed, or symbolic when `dynamic`); for
// each output k: AveragePool (kernel and stride s) -> 1x1 Conv 3 -> C with weights[k], bias[k]
// -> Reshape [1, C, -1] -> Transpose [0, 2, 1] -> [1, N, C], then Sigmoid when `sigmoid`. So
// output k at cell (x, y) is f(bias_c + sum_p w_cp * mean of plane p over the cell's s x s pixels).
// Header-only; plain functions, thread-compatible.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>
#include <vector>

#include <opencv2/core.hpp>

namespace campos::testing {

struct OnnxOutputSpec {
  int stride = 8;
  int channels = 80;
  bool sigmoid = true;
  std::vector<float> weights;  // channels x 3, row-major (filled by BuildOnnxFixture)
  std::vector<float> bias;     // channels
};

struct OnnxFixture {
  int width = 64;
  int height = 64;
  bool dynamic = false;  // H and W symbolic ("height", "width") in the input's declared shape
  std::vector<OnnxOutputSpec> outputs;
};

// NanoDet's six outputs, listed out of NanoDet's order (boxes first, coarse strides first), so
// that a test shows the detector finds them by shape, not by position or name.
inline std::vector<OnnxOutputSpec> NanoDetShapedOutputs() {
  std::vector<OnnxOutputSpec> v;
  for (int stride : {32, 16, 8}) v.push_back({stride, 44, false, {}, {}});
  for (int stride : {32, 16, 8}) v.push_back({stride, 80, true, {}, {}});
  return v;
}

namespace onnx_wire {

inline void Varint(std::string* out, std::uint64_t v) {
  while (v >= 0x80) {
    out->push_back(static_cast<char>((v & 0x7f) | 0x80));
    v >>= 7;
  }
  out->push_back(static_cast<char>(v));
}
inline void Key(std::string* out, int field, int wire) {
  Varint(out, (static_cast<std::uint64_t>(field) << 3) | static_cast<std::uint64_t>(wire));
}
inline void Int(std::string* out, int field, std::int64_t v) {
  Key(out, field, 0);
  Varint(out, static_cast<std::uint64_t>(v));
}
inline void Len(std::string* out, int field, std::string_view bytes) {
  Key(out, field, 2);
  Varint(out, bytes.size());
  out->append(bytes);
}

// TensorProto: dims (1), data_type (2: 1 float, 7 int64), name (8), raw_data (9, little-endian).
inline std::string FloatTensor(const std::string& name, const std::vector<std::int64_t>& dims,
                               const std::vector<float>& values) {
  std::string t;
  for (auto d : dims) Int(&t, 1, d);
  Int(&t, 2, 1);
  Len(&t, 8, name);
  std::string raw(values.size() * sizeof(float), '\0');
  std::memcpy(raw.data(), values.data(), raw.size());
  Len(&t, 9, raw);
  return t;
}
inline std::string Int64Tensor(const std::string& name, const std::vector<std::int64_t>& values) {
  std::string t;
  Int(&t, 1, static_cast<std::int64_t>(values.size()));
  Int(&t, 2, 7);
  Len(&t, 8, name);
  std::string raw(values.size() * sizeof(std::int64_t), '\0');
  std::memcpy(raw.data(), values.data(), raw.size());
  Len(&t, 9, raw);
  return t;
}
// AttributeProto with ints: name (1), ints (8), type (20: 7 INTS).
inline std::string IntsAttribute(const std::string& name, const std::vector<std::int64_t>& ints) {
  std::string a;
  Len(&a, 1, name);
  for (auto i : ints) Int(&a, 8, i);
  Int(&a, 20, 7);
  return a;
}
// NodeProto: input (1), output (2), name (3), op_type (4), attribute (5).
inline std::string Node(const std::string& op, const std::vector<std::string>& inputs,
                        const std::string& output, const std::vector<std::string>& attributes) {
  std::string n;
  for (const auto& i : inputs) Len(&n, 1, i);
  Len(&n, 2, output);
  Len(&n, 3, output + "_node");
  Len(&n, 4, op);
  for (const auto& a : attributes) Len(&n, 5, a);
  return n;
}
// ValueInfoProto {name (1), type (2): TypeProto {tensor_type (1): {elem_type (1), shape (2):
// {dim (1): {dim_value (1) | dim_param (2)}}}}}; a negative dim is written as dim_param.
inline std::string ValueInfo(const std::string& name, const std::vector<std::int64_t>* dims,
                             const std::vector<std::string>& params = {}) {
  std::string tensor;
  Int(&tensor, 1, 1);  // float
  if (dims) {
    std::string shape;
    std::size_t param = 0;
    for (auto d : *dims) {
      std::string dim;
      if (d >= 0) {
        Int(&dim, 1, d);
      } else {
        Len(&dim, 2, param < params.size() ? params[param++] : "dim");
      }
      Len(&shape, 1, dim);
    }
    Len(&tensor, 2, shape);
  }
  std::string type;
  Len(&type, 1, tensor);
  std::string v;
  Len(&v, 1, name);
  Len(&v, 2, type);
  return v;
}

}  // namespace onnx_wire

// Fills each output's weights and bias (a fixed linear congruential sequence in [-1, 1) for the
// weights, [-1.5, 0.5) for the biases) and returns the model's bytes.
inline std::string BuildOnnxFixture(OnnxFixture* fixture) {
  using namespace onnx_wire;
  std::uint32_t state = 12345;
  auto next = [&] {
    state = state * 1664525u + 1013904223u;
    return static_cast<float>(state >> 8) / static_cast<float>(1u << 24);  // [0, 1)
  };
  std::string graph;
  std::vector<std::string> pooled_strides;
  for (std::size_t k = 0; k < fixture->outputs.size(); ++k) {
    auto& out = fixture->outputs[k];
    out.weights.resize(static_cast<std::size_t>(out.channels) * 3);
    out.bias.resize(static_cast<std::size_t>(out.channels));
    for (auto& w : out.weights) w = 2 * next() - 1;
    for (auto& b : out.bias) b = 2 * next() - 1.5f;
    const std::string s = std::to_string(out.stride);
    const std::string id = std::to_string(k);
    const std::string pooled = "pool" + s;
    bool have_pool = false;
    for (const auto& p : pooled_strides) have_pool = have_pool || p == pooled;
    if (!have_pool) {
      Len(&graph, 1,
          Node("AveragePool", {"input"}, pooled,
               {IntsAttribute("kernel_shape", {out.stride, out.stride}),
                IntsAttribute("strides", {out.stride, out.stride})}));
      pooled_strides.push_back(pooled);
    }
    Len(&graph, 1,
        Node("Conv", {pooled, "w" + id, "b" + id}, "conv" + id,
             {IntsAttribute("kernel_shape", {1, 1})}));
    Len(&graph, 1, Node("Reshape", {"conv" + id, "shape" + id}, "flat" + id, {}));
    const std::string transposed = out.sigmoid ? "cells" + id : "out" + id;
    Len(&graph, 1,
        Node("Transpose", {"flat" + id}, transposed, {IntsAttribute("perm", {0, 2, 1})}));
    if (out.sigmoid) Len(&graph, 1, Node("Sigmoid", {transposed}, "out" + id, {}));
  }
  Len(&graph, 2, "fixture");
  for (std::size_t k = 0; k < fixture->outputs.size(); ++k) {
    const auto& out = fixture->outputs[k];
    const std::string id = std::to_string(k);
    Len(&graph, 5, FloatTensor("w" + id, {out.channels, 3, 1, 1}, out.weights));
    Len(&graph, 5, FloatTensor("b" + id, {out.channels}, out.bias));
    Len(&graph, 5, Int64Tensor("shape" + id, {1, out.channels, -1}));
  }
  const std::vector<std::int64_t> input_dims = {1, 3, fixture->dynamic ? -1 : fixture->height,
                                                fixture->dynamic ? -1 : fixture->width};
  Len(&graph, 11, ValueInfo("input", &input_dims, {"height", "width"}));
  // OpenCV's importer wants a shape on every graph output: [1, cells, C], the cells symbolic.
  for (std::size_t k = 0; k < fixture->outputs.size(); ++k) {
    const std::vector<std::int64_t> dims = {1, -1, fixture->outputs[k].channels};
    Len(&graph, 12, ValueInfo("out" + std::to_string(k), &dims, {"cells"}));
  }
  std::string model;
  Int(&model, 1, 7);  // ir_version
  Len(&model, 2, "campos-tests");
  Len(&model, 7, graph);
  std::string opset;
  Len(&opset, 1, "");
  Int(&opset, 2, 11);
  Len(&model, 8, opset);
  return model;
}

// What the fixture's net computes for a [1, 3, H, W] float blob (NanoDet's normalised input):
// output k as a [1, N, C] float Mat.
inline std::vector<cv::Mat> FixtureForward(const OnnxFixture& fixture, const cv::Mat& blob) {
  const int h = blob.size[2], w = blob.size[3];
  std::vector<cv::Mat> outputs;
  for (const auto& out : fixture.outputs) {
    const int s = out.stride, gw = w / s, gh = h / s;
    const int dims[] = {1, gw * gh, out.channels};
    cv::Mat m(3, dims, CV_32F);
    for (int y = 0; y < gh; ++y) {
      for (int x = 0; x < gw; ++x) {
        double mean[3] = {0, 0, 0};
        for (int p = 0; p < 3; ++p) {
          const cv::Mat plane(h, w, CV_32F, const_cast<float*>(blob.ptr<float>(0, p)));
          mean[p] = cv::mean(plane(cv::Rect(x * s, y * s, s, s)))[0];
        }
        float* row = m.ptr<float>(0, y * gw + x);
        for (int c = 0; c < out.channels; ++c) {
          double v = out.bias[static_cast<std::size_t>(c)];
          for (int p = 0; p < 3; ++p)
            v += out.weights[static_cast<std::size_t>(c * 3 + p)] * mean[p];
          row[c] = static_cast<float>(out.sigmoid ? 1 / (1 + std::exp(-v)) : v);
        }
      }
    }
    outputs.push_back(m);
  }
  return outputs;
}

}  // namespace campos::testing
