#include "engine/detect/vibe.hpp"

#include <algorithm>
#include <array>
#include <cstring>
#include <vector>

#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

namespace campos::engine::detect {
namespace {

constexpr std::size_t kTableSize = 1 << 16;  // entries of each random table (a power of two)
constexpr int kChunk = 64;                   // pixels a row is cut into for the early exit
constexpr int kBackgroundSamples = 6;        // samples averaged into BackgroundRegion

// 8-neighbourhood for propagation, and 3x3 (with the centre) for initialisation.
constexpr std::array<std::array<int, 2>, 9> kOffsets = {
    {{-1, -1}, {0, -1}, {1, -1}, {-1, 0}, {1, 0}, {-1, 1}, {0, 1}, {1, 1}, {0, 0}}};

// xorshift32: the only generator, used to fill the tables and pick a start per frame.
std::uint32_t NextRandom(std::uint32_t* state) {
  std::uint32_t x = *state;
  x ^= x << 13;
  x ^= x >> 17;
  x ^= x << 5;
  return *state = x;
}

class Vibe final : public BackgroundModel {
 public:
  explicit Vibe(const VibeOptions& options)
      : options_(options),
        channels_(options.colour ? 3 : 1),
        rng_(options.seed ? options.seed : 1) {
    gaps_.resize(kTableSize);
    update_sample_.resize(kTableSize);
    neighbour_.resize(kTableSize);
    init_offset_.resize(kTableSize);
    int phi = options.subsampling;
    for (std::size_t i = 0; i < kTableSize; ++i) {
      // Gaps uniform in [1, 2 phi - 1]: mean phi, so each pixel updates with probability 1/phi.
      gaps_[i] = static_cast<std::uint16_t>(1 + NextRandom(&rng_) %
                                                    static_cast<std::uint32_t>(2 * phi - 1));
      update_sample_[i] = static_cast<std::uint8_t>(NextRandom(&rng_) %
                                                    static_cast<std::uint32_t>(options.samples));
      neighbour_[i] = static_cast<std::uint8_t>(NextRandom(&rng_) % 8);
      init_offset_[i] = static_cast<std::uint8_t>(NextRandom(&rng_) % 9);
    }
  }

  Status Apply(const cv::Mat& frame, cv::Mat* foreground) override {
    if (frame.empty()) return InvalidArgument("empty frame");
    if (frame.depth() != CV_8U || (frame.channels() != 1 && frame.channels() != 3)) {
      return InvalidArgument("frames must be 8-bit grey or BGR");
    }
    if (initialised_ &&
        (frame.cols != width_ || frame.rows != height_ || frame.type() != frame_type_)) {
      return InvalidArgument("frame size or type changed from " + std::to_string(width_) + "x" +
                             std::to_string(height_) + "; Reset() the model first");
    }
    if (!initialised_) {
      // The first frame decides: colour when it has colour and the options allow.
      channels_ = options_.colour && frame.channels() == 3 ? 3 : 1;
      radius_ = channels_ == 3 ? options_.colour_radius : options_.radius;
    }
    Prepare(frame);
    foreground->create(frame.rows, frame.cols, CV_8UC1);
    if (!initialised_) {
      frame_type_ = frame.type();
      Initialise();
      foreground->setTo(0);
      return Status::Ok();
    }
    if (options_.threads > 1) {
      cv::parallel_for_(
          cv::Range(0, height_),
          [this, foreground](const cv::Range& rows) {
            SegmentRows(rows.start, rows.end, foreground);
          },
          options_.threads);
    } else {
      SegmentRows(0, height_, foreground);
    }
    Update(*foreground);
    return Status::Ok();
  }

  void BackgroundRegion(const cv::Rect& region, cv::Mat* background) const override {
    if (!initialised_) {
      background->release();
      return;
    }
    background->create(height_, width_, channels_ == 1 ? CV_8UC1 : CV_8UC3);
    const cv::Rect r = region & cv::Rect(0, 0, width_, height_);
    // The mean of the first samples: one sample carries the sensor's noise, which unsettles the
    // chromaticity the colour shadow test compares.
    const int averaged = std::min(options_.samples, kBackgroundSamples);
    std::vector<int> sum(static_cast<std::size_t>(r.width));
    for (int y = r.y; y < r.y + r.height; ++y) {
      std::uint8_t* out =
          background->ptr<std::uint8_t>(y) + static_cast<std::ptrdiff_t>(r.x) * channels_;
      for (int c = 0; c < channels_; ++c) {
        std::fill(sum.begin(), sum.end(), averaged / 2);
        for (int k = 0; k < averaged; ++k) {
          const std::uint8_t* in = Plane(k, c) + static_cast<std::ptrdiff_t>(y) * width_ + r.x;
          for (int x = 0; x < r.width; ++x) sum[static_cast<std::size_t>(x)] += in[x];
        }
        for (int x = 0; x < r.width; ++x) {
          out[x * channels_ + c] =
              static_cast<std::uint8_t>(sum[static_cast<std::size_t>(x)] / averaged);
        }
      }
    }
  }

  void Reset() override {
    initialised_ = false;
    channels_ = options_.colour ? 3 : 1;
  }

  std::string Name() const override { return channels_ == 3 ? "vibe-colour" : "vibe-grey"; }
  int Channels() const override { return channels_; }

 private:
  const std::uint8_t* Plane(int k, int c) const {
    return samples_.data() + (static_cast<std::size_t>(k) * channels_ + c) * pixels_;
  }
  std::uint8_t* Plane(int k, int c) {
    return samples_.data() + (static_cast<std::size_t>(k) * channels_ + c) * pixels_;
  }

  // The frame as the model's channels, one contiguous plane per channel.
  void Prepare(const cv::Mat& frame) {
    if (channels_ == 1) {
      if (frame.channels() == 3) {
        cv::cvtColor(frame, input_[0], cv::COLOR_BGR2GRAY);
      } else if (frame.isContinuous()) {
        input_[0] = frame;
      } else {
        frame.copyTo(input_[0]);
      }
    } else {
      cv::split(frame, input_.data());
    }
  }

  // Each sample of each pixel: the value of a random pixel of its 3x3 neighbourhood (ViBe's
  // initialisation from one frame; the model is usable from the second frame on).
  void Initialise() {
    width_ = input_[0].cols;
    height_ = input_[0].rows;
    pixels_ = static_cast<std::size_t>(width_) * height_;
    samples_.assign(pixels_ * channels_ * options_.samples, 0);
    std::size_t t = NextRandom(&rng_) & (kTableSize - 1);
    for (int y = 0; y < height_; ++y) {
      for (int x = 0; x < width_; ++x) {
        std::size_t i = static_cast<std::size_t>(y) * width_ + x;
        for (int k = 0; k < options_.samples; ++k) {
          const auto& o = kOffsets[init_offset_[t]];
          t = (t + 1) & (kTableSize - 1);
          int nx = std::clamp(x + o[0], 0, width_ - 1);
          int ny = std::clamp(y + o[1], 0, height_ - 1);
          for (int c = 0; c < channels_; ++c) Plane(k, c)[i] = input_[c].at<std::uint8_t>(ny, nx);
        }
      }
    }
    initialised_ = true;
    frames_ = 0;
  }

  void SegmentRows(int y0, int y1, cv::Mat* foreground) const {
    if (channels_ == 1) {
      SegmentGrey(y0, y1, foreground);
    } else {
      SegmentColour(y0, y1, foreground);
    }
  }

  // Grey: byte arithmetic throughout (distances and counts fit in 8 bits), 16 pixels a vector op.
  void SegmentGrey(int y0, int y1, cv::Mat* foreground) const {
    alignas(64) std::uint8_t count[kChunk];
    const int n = options_.samples;
    const auto need = static_cast<std::uint8_t>(options_.min_matches);
    const auto radius = static_cast<std::uint8_t>(std::min(radius_, 255));
    for (int y = y0; y < y1; ++y) {
      std::uint8_t* out = foreground->ptr<std::uint8_t>(y);
      const std::uint8_t* in_row = input_[0].ptr<std::uint8_t>(y);
      const std::size_t row = static_cast<std::size_t>(y) * width_;
      for (int x0 = 0; x0 < width_; x0 += kChunk) {
        const int len = std::min(kChunk, width_ - x0);
        const std::uint8_t* __restrict in = in_row + x0;
        std::fill(count, count + len, 0);
        for (int k = 0; k < n; ++k) {
          const std::uint8_t* __restrict s = Plane(k, 0) + row + x0;
          std::uint8_t least = 0xff;
          for (int x = 0; x < len; ++x) {
            std::uint8_t a = in[x];
            std::uint8_t b = s[x];
            std::uint8_t d = static_cast<std::uint8_t>(a > b ? a - b : b - a);
            count[x] = static_cast<std::uint8_t>(count[x] + (d < radius ? 1 : 0));
            least = std::min(least, count[x]);
          }
          if (least >= need) break;  // every pixel of the chunk is background already
        }
        for (int x = 0; x < len; ++x) out[x0 + x] = count[x] >= need ? 0 : 255;
      }
    }
  }

  // Colour: the L1 distance over the three planes in saturating byte arithmetic (the colour radius
  // is at most 255, so a saturated sum still compares right), one pass per sample over the three
  // planes, 16 pixels a vector op as in grey.
  void SegmentColour(int y0, int y1, cv::Mat* foreground) const {
    alignas(64) std::uint8_t count[kChunk];
    const int n = options_.samples;
    const auto need = static_cast<std::uint8_t>(options_.min_matches);
    const auto radius = static_cast<std::uint8_t>(radius_);
    auto absdiff = [](std::uint8_t a, std::uint8_t b) {
      return static_cast<std::uint8_t>(a > b ? a - b : b - a);
    };
    auto add_saturated = [](std::uint8_t a, std::uint8_t b) {
      return static_cast<std::uint8_t>(a + std::min<std::uint8_t>(b, 255 - a));
    };
    for (int y = y0; y < y1; ++y) {
      std::uint8_t* out = foreground->ptr<std::uint8_t>(y);
      const std::size_t row = static_cast<std::size_t>(y) * width_;
      for (int x0 = 0; x0 < width_; x0 += kChunk) {
        const int len = std::min(kChunk, width_ - x0);
        const std::uint8_t* __restrict in0 = input_[0].ptr<std::uint8_t>(y) + x0;
        const std::uint8_t* __restrict in1 = input_[1].ptr<std::uint8_t>(y) + x0;
        const std::uint8_t* __restrict in2 = input_[2].ptr<std::uint8_t>(y) + x0;
        std::fill(count, count + len, 0);
        for (int k = 0; k < n; ++k) {
          const std::uint8_t* __restrict s0 = Plane(k, 0) + row + x0;
          const std::uint8_t* __restrict s1 = Plane(k, 1) + row + x0;
          const std::uint8_t* __restrict s2 = Plane(k, 2) + row + x0;
          std::uint8_t least = 0xff;
          for (int x = 0; x < len; ++x) {
            std::uint8_t d = absdiff(in0[x], s0[x]);
            d = add_saturated(d, absdiff(in1[x], s1[x]));
            d = add_saturated(d, absdiff(in2[x], s2[x]));
            count[x] = static_cast<std::uint8_t>(count[x] + (d < radius ? 1 : 0));
            least = std::min(least, count[x]);
          }
          if (least >= need) break;
        }
        for (int x = 0; x < len; ++x) out[x0 + x] = count[x] >= need ? 0 : 255;
      }
    }
  }

  // The gap to the next updated pixel. During the warm-up the gaps shrink towards 1 (every
  // background pixel updates, and propagates, at each frame), growing linearly to the table's
  // mean phi: a model started from a frame with targets in it loses their ghosts within the
  // warm-up instead of over hundreds of frames (MOG2's 1/n start-up learning rate does the same).
  std::size_t Gap(std::size_t t) const {
    std::size_t g = gaps_[t];
    if (frames_ >= options_.warmup_frames) return g;
    return 1 + (g - 1) * static_cast<std::size_t>(frames_) /
                   static_cast<std::size_t>(options_.warmup_frames);
  }

  // Conservative random update of background pixels, and propagation into a neighbour.
  void Update(const cv::Mat& foreground) {
    ++frames_;
    const std::uint8_t* fg = foreground.ptr<std::uint8_t>(0);
    std::size_t t = NextRandom(&rng_) & (kTableSize - 1);
    for (std::size_t i = Gap(t) - 1u; i < pixels_; i += Gap(t)) {
      t = (t + 1) & (kTableSize - 1);
      if (fg[i] != 0) continue;
      int k = update_sample_[t];
      for (int c = 0; c < channels_; ++c) Plane(k, c)[i] = input_[c].data[i];
    }
    if (options_.absorb_subsampling > 0) {
      // Foreground pixels, far more rarely: every absorb/phi-th position of the same gap table.
      const std::size_t stride =
          static_cast<std::size_t>(std::max(1, options_.absorb_subsampling / options_.subsampling));
      t = NextRandom(&rng_) & (kTableSize - 1);
      std::size_t i = (gaps_[t] - 1u) * stride;
      for (; i < pixels_; i += gaps_[t] * stride) {
        t = (t + 1) & (kTableSize - 1);
        if (fg[i] == 0) continue;
        int k = update_sample_[t];
        for (int c = 0; c < channels_; ++c) Plane(k, c)[i] = input_[c].data[i];
      }
    }
    if (!options_.propagate) return;
    t = NextRandom(&rng_) & (kTableSize - 1);
    for (std::size_t i = Gap(t) - 1u; i < pixels_; i += Gap(t)) {
      t = (t + 1) & (kTableSize - 1);
      if (fg[i] != 0) continue;
      int x = static_cast<int>(i % static_cast<std::size_t>(width_));
      int y = static_cast<int>(i / static_cast<std::size_t>(width_));
      const auto& o = kOffsets[neighbour_[t]];
      int nx = x + o[0];
      int ny = y + o[1];
      if (nx < 0 || ny < 0 || nx >= width_ || ny >= height_) continue;
      std::size_t j = static_cast<std::size_t>(ny) * width_ + nx;
      int k = update_sample_[(t + 7) & (kTableSize - 1)];
      for (int c = 0; c < channels_; ++c) Plane(k, c)[j] = input_[c].data[i];
    }
  }

  VibeOptions options_;
  int channels_;
  int radius_ = 0;
  std::uint32_t rng_;
  std::vector<std::uint16_t> gaps_;
  std::vector<std::uint8_t> update_sample_;
  std::vector<std::uint8_t> neighbour_;
  std::vector<std::uint8_t> init_offset_;
  std::array<cv::Mat, 3> input_;  // the frame as continuous planes
  std::vector<std::uint8_t> samples_;
  int width_ = 0;
  int height_ = 0;
  int frame_type_ = -1;  // the type of the first frame; later ones must match
  std::size_t pixels_ = 0;
  bool initialised_ = false;
  int frames_ = 0;  // frames segmented since the initialisation
};

}  // namespace

bool VibeOptions::IsValid(std::string* error) const {
  auto fail = [error](const char* why) {
    *error = why;
    return false;
  };
  if (samples < 2 || samples > 64) return fail("samples must be from 2 to 64");
  if (radius < 1 || radius > 255) return fail("radius must be from 1 to 255");
  if (min_matches < 1 || min_matches > samples)
    return fail("min_matches must be from 1 to samples");
  if (subsampling < 1 || subsampling > 256) return fail("subsampling must be from 1 to 256");
  if (colour_radius < 3 || colour_radius > 255) {
    return fail("colour_radius must be from 3 to 255");
  }
  if (threads < 1 || threads > 64) return fail("threads must be from 1 to 64");
  if (warmup_frames < 0 || warmup_frames > 100000)
    return fail("warmup_frames must be from 0 to 100000");
  if (absorb_subsampling != 0 &&
      (absorb_subsampling < subsampling || absorb_subsampling > 1 << 20)) {
    return fail("absorb_subsampling must be 0 or from subsampling to 2^20");
  }
  return true;
}

Result<std::unique_ptr<BackgroundModel>> CreateVibe(const VibeOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) return InvalidArgument("vibe: " + error);
  return std::unique_ptr<BackgroundModel>(new Vibe(options));
}

}  // namespace campos::engine::detect
