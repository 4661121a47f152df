// The detection stage of one camera: frames in, Detections out.
//   background model -> foreground mask -> median filter, ignore regions -> blobs
//   -> size filter by row -> shadow test (band, colour, both or none) -> fragment merging
//   -> Detection {box, centroid, foot, head, area, score}
// Owns its background model. Not thread-safe: one Detector per camera, fed in frame order.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "engine/detect/background_model.hpp"
#include "engine/detect/blobs.hpp"
#include "engine/detect/detection.hpp"
#include "engine/detect/mog2.hpp"
#include "engine/detect/shadow.hpp"
#include "engine/detect/vibe.hpp"
#include "engine/status.hpp"

namespace campos::engine::detect {

// The shadow tests to run, as a set of flags: the band test judges whole blobs; the colour and
// texture tests then clear shadow pixels. kBoth is band and colour (the paper's test and the
// usual one), the default. On a grey model, which has no chromaticity, the texture test stands
// in for the colour test.
enum class ShadowTest : unsigned { kNone = 0, kBand = 1, kColour = 2, kTexture = 4, kBoth = 3 };

constexpr ShadowTest operator|(ShadowTest a, ShadowTest b) {
  return static_cast<ShadowTest>(static_cast<unsigned>(a) | static_cast<unsigned>(b));
}
constexpr bool Has(ShadowTest set, ShadowTest test) {
  return (static_cast<unsigned>(set) & static_cast<unsigned>(test)) != 0;
}

// The tests that run on a model of `channels` (1 or 3): a grey model has no chromaticity for the
// colour test, and the texture test takes its place.
constexpr ShadowTest EffectiveShadowTest(ShadowTest requested, int channels) {
  if (channels == 3 || !Has(requested, ShadowTest::kColour)) return requested;
  return static_cast<ShadowTest>(
      (static_cast<unsigned>(requested) & ~static_cast<unsigned>(ShadowTest::kColour)) |
      static_cast<unsigned>(ShadowTest::kTexture));
}

// "none", or names joined by '+' from "band", "colour" (or "color") and "texture"; "both" is
// band+colour. For example "band+texture".
Result<ShadowTest> ParseShadowTest(const std::string& name);
// The name ParseShadowTest reads back: "none", "both", or the flags joined by '+'.
std::string ShadowTestName(ShadowTest test);

// A background model by name, as the command line and the camera options give it:
// "ours" (or "vibe"): the sample-based model with `vibe`; "mog2": OpenCV's with `mog2`.
Result<std::unique_ptr<BackgroundModel>> CreateBackgroundModel(const std::string& name,
                                                               const VibeOptions& vibe,
                                                               const Mog2Options& mog2);

struct DetectorOptions {
  ShadowTest shadow = ShadowTest::kBoth;
  BandShadowOptions band;
  ColourShadowOptions colour;
  TextureShadowOptions texture;
  BlobOptions blobs;

  bool IsValid(std::string* error) const;
};

class Detector;

// A detector from the names the command line and camera options use: model "ours" or "mog2",
// shadow test as ParseShadowTest reads it; other options at their defaults.
Result<std::unique_ptr<Detector>> CreateDetector(const std::string& model,
                                                 const std::string& shadow, const VibeOptions& vibe,
                                                 const Mog2Options& mog2);

struct DetectorStats {
  long frames = 0;
  long blobs_found = 0;     // before any filter
  long removed_small = 0;   // under the row's minimum area
  long removed_shadow = 0;  // whole blobs the band test called shadow
  long shadow_pixels = 0;   // pixels the colour and texture tests cleared
  long detections = 0;
};

class Detector {
 public:
  static Result<std::unique_ptr<Detector>> Create(std::unique_ptr<BackgroundModel> model,
                                                  const DetectorOptions& options);

  // `frame`: BGR or grey, the same size every time. The first frame yields no detections.
  Result<std::vector<Detection>> Process(const cv::Mat& frame);

  // The mask of the last frame after filtering (255: kept foreground), for display and tests.
  const cv::Mat& foreground() const { return kept_; }
  const DetectorStats& stats() const { return stats_; }
  const BackgroundModel& model() const { return *model_; }
  void Reset();

 private:
  Detector(std::unique_ptr<BackgroundModel> model, const DetectorOptions& options)
      : model_(std::move(model)), options_(options) {}

  // Which pixel tests run on this model (EffectiveShadowTest).
  bool RunsColourTest() const {
    return Has(EffectiveShadowTest(options_.shadow, model_->Channels()), ShadowTest::kColour);
  }
  bool RunsTextureTest() const {
    return Has(EffectiveShadowTest(options_.shadow, model_->Channels()), ShadowTest::kTexture);
  }

  // The colour and texture tests on one blob (the background already fetched over it); what is
  // left of it, possibly in parts, goes to `kept`.
  void ClearShadowPixels(const cv::Mat& frame, Blob* blob, std::vector<Blob>* kept);

  std::unique_ptr<BackgroundModel> model_;
  DetectorOptions options_;
  DetectorStats stats_;
  cv::Mat grey_;
  cv::Mat previous_grey_;
  cv::Mat raw_;
  cv::Mat mask_;
  cv::Mat closing_;  // VerticalClose's scratch
  cv::Mat kept_;
  cv::Mat ignore_;  // 255 where detection is allowed; empty when there are no ignore regions
  cv::Mat background_;
  cv::Mat background_grey_;
  GroundMean ground_mean_;  // the texture test's background
};

}  // namespace campos::engine::detect
