#include "engine/detect/detector.hpp"

#include <opencv2/imgproc.hpp>

namespace campos::engine::detect {

Result<ShadowTest> ParseShadowTest(const std::string& name) {
  const std::string error =
      "shadow test must be none, band, colour, texture, both (band+colour) or tests joined by "
      "'+', not '" +
      name + "'";
  if (name == "none") return ShadowTest::kNone;
  ShadowTest set = ShadowTest::kNone;
  std::size_t start = 0;
  while (true) {
    const std::size_t plus = name.find('+', start);
    const std::string part = name.substr(start, plus - start);
    if (part == "band") {
      set = set | ShadowTest::kBand;
    } else if (part == "colour" || part == "color") {
      set = set | ShadowTest::kColour;
    } else if (part == "texture") {
      set = set | ShadowTest::kTexture;
    } else if (part == "both") {
      set = set | ShadowTest::kBoth;
    } else {
      return InvalidArgument(error);
    }
    if (plus == std::string::npos) break;
    start = plus + 1;
  }
  return set;
}

std::string ShadowTestName(ShadowTest test) {
  if (test == ShadowTest::kNone) return "none";
  if (test == ShadowTest::kBoth) return "both";
  std::string name;
  for (auto [flag, part] :
       {std::pair{ShadowTest::kBand, "band"}, std::pair{ShadowTest::kColour, "colour"},
        std::pair{ShadowTest::kTexture, "texture"}}) {
    if (!Has(test, flag)) continue;
    if (!name.empty()) name += '+';
    name += part;
  }
  return name;
}

Result<std::unique_ptr<BackgroundModel>> CreateBackgroundModel(const std::string& name,
                                                               const VibeOptions& vibe,
                                                               const Mog2Options& mog2) {
  if (name == "ours" || name == "vibe") return CreateVibe(vibe);
  if (name == "mog2") return CreateMog2(mog2);
  return InvalidArgument("model must be ours or mog2, not '" + name + "'");
}

Result<std::unique_ptr<Detector>> CreateDetector(const std::string& model_name,
                                                 const std::string& shadow_name,
                                                 const VibeOptions& vibe, const Mog2Options& mog2) {
  auto shadow = ParseShadowTest(shadow_name);
  if (!shadow.ok()) return shadow.status();
  auto model = CreateBackgroundModel(model_name, vibe, mog2);
  if (!model.ok()) return model.status();
  DetectorOptions options;
  options.shadow = *shadow;
  return Detector::Create(std::move(*model), options);
}

bool DetectorOptions::IsValid(std::string* error) const {
  if (static_cast<unsigned>(shadow) > 7) {
    *error = "unknown shadow test flags";
    return false;
  }
  return band.IsValid(error) && colour.IsValid(error) && texture.IsValid(error) &&
         blobs.IsValid(error);
}

Result<std::unique_ptr<Detector>> Detector::Create(std::unique_ptr<BackgroundModel> model,
                                                   const DetectorOptions& options) {
  if (!model) return InvalidArgument("detector: no background model");
  std::string error;
  if (!options.IsValid(&error)) return InvalidArgument("detector: " + error);
  return std::unique_ptr<Detector>(new Detector(std::move(model), options));
}

void Detector::Reset() {
  model_->Reset();
  previous_grey_.release();
  ground_mean_.Reset();
  stats_ = DetectorStats{};
}

void Detector::ClearShadowPixels(const cv::Mat& frame, Blob* blob, std::vector<Blob>* kept) {
  int cleared = 0;
  if (RunsColourTest() && !background_.empty()) {
    cleared += RemoveColourShadow(frame, background_, blob->roi, options_.colour, &blob->mask);
  }
  if (RunsTextureTest() && !ground_mean_.empty()) {
    cleared +=
        RemoveTextureShadow(grey_, background_grey_, blob->roi, options_.texture, &blob->mask);
  }
  if (cleared == 0) {
    kept->push_back(std::move(*blob));
    return;
  }
  stats_.shadow_pixels += cleared;
  // What is left may fall apart into the target and specks: extract again.
  cv::Mat cleaned;
  cv::medianBlur(blob->mask, cleaned, 3);
  for (Blob& part : FindBlobs(cleaned)) {
    part.roi += blob->roi.tl();
    double part_min = MinArea(options_.blobs, mask_.size(), part.roi.y + part.roi.height - 1);
    if (cv::countNonZero(part.mask) >= part_min) kept->push_back(std::move(part));
  }
}

Result<std::vector<Detection>> Detector::Process(const cv::Mat& frame) {
  if (frame.empty()) return InvalidArgument("empty frame");
  if (frame.depth() != CV_8U || (frame.channels() != 3 && frame.channels() != 1)) {
    return InvalidArgument("frames must be 8-bit BGR or grey");
  }
  if (!previous_grey_.empty() && frame.size() != previous_grey_.size()) {
    return InvalidArgument("frame size changed; Reset() the detector first");
  }
  if (frame.channels() == 3) {
    cv::cvtColor(frame, grey_, cv::COLOR_BGR2GRAY);
  } else {
    frame.copyTo(grey_);
  }
  // A grey model takes the grey frame we already have.
  const cv::Mat& model_input = model_->Channels() == 1 ? grey_ : frame;
  if (Status s = model_->Apply(model_input, &raw_); !s.ok()) return s;
  ++stats_.frames;
  const bool colour = RunsColourTest();
  const bool texture = RunsTextureTest();
  if (texture) ground_mean_.Update(grey_, raw_);

  if (options_.blobs.median_px > 0) {
    cv::medianBlur(raw_, mask_, options_.blobs.median_px);
  } else {
    raw_.copyTo(mask_);
  }
  if (options_.blobs.close_px > 0) VerticalClose(options_.blobs.close_px, &mask_, &closing_);
  if (!options_.blobs.ignore_regions.empty()) {
    if (ignore_.size() != mask_.size()) {
      ignore_ = cv::Mat(mask_.size(), CV_8UC1, cv::Scalar(255));
      cv::fillPoly(ignore_, options_.blobs.ignore_regions, cv::Scalar(0));
    }
    cv::bitwise_and(mask_, ignore_, mask_);
  }

  const bool band = Has(options_.shadow, ShadowTest::kBand);
  std::vector<Blob> kept;
  std::vector<Blob> found = FindBlobs(mask_);
  stats_.blobs_found += static_cast<long>(found.size());
  // Whole blobs first: the size filter (the box's area bounds the blob's, the cheap test first),
  // then the band test.
  std::vector<Blob> standing;
  for (Blob& blob : found) {
    double min_area = MinArea(options_.blobs, mask_.size(), blob.roi.y + blob.roi.height - 1);
    if (blob.roi.area() < min_area || cv::countNonZero(blob.mask) < min_area) {
      ++stats_.removed_small;
      continue;
    }
    if (band && !previous_grey_.empty() &&
        BandMovingShare(blob.mask, blob.roi, grey_, previous_grey_, options_.band) <
            options_.band.min_moving_share) {
      ++stats_.removed_shadow;
      continue;
    }
    standing.push_back(std::move(blob));
  }
  if (!(colour || texture) || standing.empty()) {
    kept = std::move(standing);
  } else {
    // The background over each standing blob only, grown by the texture test's half window.
    const int half = options_.texture.window_px / 2;
    for (Blob& blob : standing) {
      const cv::Rect grown = cv::Rect(blob.roi.x - half, blob.roi.y - half,
                                      blob.roi.width + 2 * half, blob.roi.height + 2 * half) &
                             cv::Rect(0, 0, mask_.cols, mask_.rows);
      if (colour) model_->BackgroundRegion(grown, &background_);
      if (texture) ground_mean_.Region(grown, &background_grey_);
      ClearShadowPixels(frame, &blob, &kept);
    }
  }
  kept = MergeFragments(std::move(kept), options_.blobs);

  kept_.create(mask_.size(), CV_8UC1);
  kept_.setTo(0);
  std::vector<Detection> detections;
  detections.reserve(kept.size());
  for (const Blob& blob : kept) {
    cv::Mat dst = kept_(blob.roi);
    cv::bitwise_or(dst, blob.mask, dst);
    detections.push_back(Describe(blob));
  }
  stats_.detections += static_cast<long>(detections.size());
  std::swap(previous_grey_, grey_);
  return detections;
}

}  // namespace campos::engine::detect
