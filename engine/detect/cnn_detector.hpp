// A CNN person and vehicle detector: an ONNX NanoDet (or any ONNX detector with NanoDet's six
// outputs) run through OpenCV's dnn module.
//   frame (BGR or grey) -> resize to the net's input (multiples of 32) -> BGR planes normalised
//   (x - mean) / std -> net -> per stride 8, 16, 32: class scores and box distributions
//   -> DecodeNanoDet: best kept class per cell, box from the distributions, NMS per class
//   -> Detection {box, centre, foot, head, area, score = the class's score, cls}
// The engine reads no files: the model comes as bytes (server/live/model_file reads the file).
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include <opencv2/core.hpp>

#include "engine/detect/detection.hpp"
#include "engine/status.hpp"

namespace campos::engine::detect {

struct CnnOptions {
  // The net's input in pixels, both multiples of 32, or both 0 (the default): from the frame,
  // the longer side 416 and the other the frame's aspect times 416 rounded to a multiple of 32
  // (768x576 -> 416x320). A model made for one fixed input size ignores these and takes its own.
  int input_width = 0;
  int input_height = 0;
  // Boxes whose class score is below this are dropped. Low by default: the tracker's second
  // association stage uses the low-score boxes too. (0, 1].
  float min_score = 0.1f;
  // Non-maximum suppression within a class: of two boxes overlapping by more than this IoU the
  // lower-scoring one goes. (0, 1].
  float nms_iou = 0.5f;

  bool IsValid(std::string* error) const;
};

// The input size a model that takes any size is given for a frame of `frame` pixels (not empty).
cv::Size CnnInputSize(cv::Size frame, const CnnOptions& options);

// The strides of NanoDet's three heads, finest first.
inline constexpr std::array<int, 3> kNanoDetStrides = {8, 16, 32};
inline constexpr int kNanoDetClasses = 80;  // COCO's labels, 0 person ... 79 toothbrush
inline constexpr int kNanoDetBins = 11;     // per side: distances 0..10 strides
inline constexpr int kNanoDetBoxValues = 4 * kNanoDetBins;  // left, top, right, bottom

// Which of a net's outputs is which: outputs[scores[k]] holds the class scores and
// outputs[boxes[k]] the box distributions of stride kNanoDetStrides[k].
struct NanoDetLayout {
  std::array<int, 3> scores{};
  std::array<int, 3> boxes{};
};

// Identifies NanoDet's six outputs by their shapes (not their names, so that another ONNX
// detector with the same outputs works) for an input of `input` pixels: for each stride s with
// N = (H/s)(W/s) cells, class scores [1, N, 80] and box distributions [1, N, 44] (a leading 1 may
// be missing). Anything else is an error "the model's outputs are not NanoDet's: ..." that says
// what is wrong.
Result<NanoDetLayout> MatchNanoDetOutputs(const std::vector<std::vector<int>>& shapes,
                                          cv::Size input);

// Decodes the six output tensors of a net run on an `input`-sized image of a `frame`-sized
// picture (in any order: identified as MatchNanoDetOutputs does; tensors that do not match give
// no detections). Cell i of stride s is at column x = i mod (W/s), row y = i div (W/s), centred
// at ((x + 0.5) s, (y + 0.5) s). Its class is the best-scoring of the classes FromCocoLabel keeps
// (one box a cell: a cyclist is a person or a bicycle, not two targets); cells below
// options.min_score are dropped. Each side's distance from the centre is s times the expectation
// of the softmax over its 11 bins. Boxes are clipped to the input, scaled to the frame's pixels
// (the frame was resized to the input, its aspect not kept), then suppressed per class at
// options.nms_iou. Sorted by score, highest first; deterministic (ties keep cell order). Scores
// and boxes that are not finite (a broken net's) are skipped.
std::vector<Detection> DecodeNanoDet(const std::vector<cv::Mat>& outputs, cv::Size input,
                                     cv::Size frame, const CnnOptions& options);

// The input an ONNX model declares: its one graph input that is not an initializer.
struct OnnxInput {
  std::string name;
  // The declared dimensions; -1 where a dimension is symbolic or unset.
  std::vector<std::int64_t> dims;
};

// Reads the declared input of an ONNX model (a protobuf ModelProto) without building a net. An
// error when the bytes are not a ModelProto with a graph that has exactly one such input.
Result<OnnxInput> ReadOnnxInput(std::string_view onnx_bytes);

// A loaded CNN detector model: its ONNX bytes, checked once, and how to run them. Immutable and
// shareable across threads (std::shared_ptr<const CnnModel>): cameras share one model.
//
// Threads: a cv::dnn::Net may not be used by two threads at once, so each thread that calls
// Detect builds its own net from the bytes the first time (about the cost of one load) and keeps
// it in a thread-local cache keyed by the model's serial and the input size; the entries of a
// model go when a later call on that thread finds the model destroyed, and all of a thread's go
// with the thread. So there is one net per worker thread (and input size), not one per camera:
// the camera scheduler's workers are the parallelism. The net computes with OpenCV's own
// parallel_for_, which follows cv::setNumThreads; that is process-wide, so the engine does not
// call it: the server sets it (1 when its workers already keep the cores busy).
class CnnModel {
 public:
  // Checks `onnx_bytes` and makes a model of them:
  //  - when `expected_sha256` is not empty (64 hex digits), that it is the bytes' SHA-256
  //    (mismatch: kDataLoss naming both checksums);
  //  - that they are ONNX that OpenCV reads (kInvalidArgument "not an ONNX model ...");
  //  - that its input is [1, 3, H, W] with H, W multiples of 32 when they are fixed;
  //  - that its outputs are NanoDet's (MatchNanoDetOutputs), by one inference on a blank input
  //    at its fixed size, or at 416x320 when it takes any size.
  // The net of that trial stays in the calling thread's cache.
  static Result<std::shared_ptr<const CnnModel>> FromBytes(std::string onnx_bytes,
                                                           std::string_view expected_sha256);

  // The detections of one frame (8-bit BGR, BGRA or grey, not empty), as DecodeNanoDet makes
  // them. Thread-safe: each thread runs its own net. The same frame and options give the same
  // detections.
  Result<std::vector<Detection>> Detect(const cv::Mat& bgr_or_grey,
                                        const CnnOptions& options) const;

  // The size the net is given for a `frame`-sized picture: the model's fixed size, or
  // CnnInputSize.
  cv::Size InputSize(cv::Size frame, const CnnOptions& options) const;

  const std::string& sha256() const { return sha256_; }  // lower-case hex of the bytes
  // True when the model is made for one input size (InputSize gives it); false when it takes any
  // multiples of 32.
  bool fixed_input() const { return !fixed_input_.empty(); }
  std::size_t size_bytes() const { return bytes_.size(); }

  CnnModel(const CnnModel&) = delete;
  CnnModel& operator=(const CnnModel&) = delete;

 private:
  struct Key;  // a private constructor's pass: only FromBytes makes models
  struct ThreadNet;

 public:
  CnnModel(Key, std::string bytes, std::string sha256, cv::Size fixed);

 private:
  // The calling thread's net for this model at `input`, built on first use; an error when the
  // bytes cannot be made into a net (they could at load, so only on resource exhaustion).
  Result<ThreadNet*> NetFor(cv::Size input) const;
  // Runs `net` on `blob` and returns its outputs in the net's output order.
  static Status Forward(ThreadNet& net, const cv::Mat& blob, std::vector<cv::Mat>* outputs);

  const std::string bytes_;
  const std::string sha256_;
  const cv::Size fixed_input_;
  const std::uint64_t serial_;  // unique per model in this process: the thread caches' key
  // Expires with the model: a thread's cache drops the nets of models that are gone.
  const std::shared_ptr<const int> alive_;
};

}  // namespace campos::engine::detect
