#include "engine/detect/detector.hpp"

#include <opencv2/imgproc.hpp>

namespace campos::engine::detect {

Result<ShadowTest> ParseShadowTest(const std::string& name) {
  if (name == "none") return ShadowTest::kNone;
  if (name == "band") return ShadowTest::kBand;
  if (name == "colour" || name == "color") return ShadowTest::kColour;
  if (name == "both") return ShadowTest::kBoth;
  return InvalidArgument("shadow test must be none, band, colour or both, not '" + name + "'");
}

const char* ShadowTestName(ShadowTest test) {
  switch (test) {
    case ShadowTest::kNone:
      return "none";
    case ShadowTest::kBand:
      return "band";
    case ShadowTest::kColour:
      return "colour";
    case ShadowTest::kBoth:
      return "both";
  }
  return "none";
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
  return band.IsValid(error) && colour.IsValid(error) && blobs.IsValid(error);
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
  stats_ = DetectorStats{};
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

  if (options_.blobs.median_px > 0) {
    cv::medianBlur(raw_, mask_, options_.blobs.median_px);
  } else {
    raw_.copyTo(mask_);
  }
  if (options_.blobs.close_px > 0) {
    cv::morphologyEx(
        mask_, mask_, cv::MORPH_CLOSE,
        cv::getStructuringElement(cv::MORPH_RECT, cv::Size(1, options_.blobs.close_px)));
  }
  if (!options_.blobs.ignore_regions.empty()) {
    if (ignore_.size() != mask_.size()) {
      ignore_ = cv::Mat(mask_.size(), CV_8UC1, cv::Scalar(255));
      cv::fillPoly(ignore_, options_.blobs.ignore_regions, cv::Scalar(0));
    }
    cv::bitwise_and(mask_, ignore_, mask_);
  }

  const bool band = options_.shadow == ShadowTest::kBand || options_.shadow == ShadowTest::kBoth;
  const bool colour =
      options_.shadow == ShadowTest::kColour || options_.shadow == ShadowTest::kBoth;
  std::vector<Blob> found = FindBlobs(mask_);
  stats_.blobs_found += static_cast<long>(found.size());
  std::vector<Blob> kept;
  bool have_background = false;
  for (Blob& blob : found) {
    // The cheap test first: the box's area bounds the blob's.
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
    if (colour) {
      if (!have_background) {
        model_->BackgroundImage(&background_);
        have_background = !background_.empty();
      }
      const cv::Mat& image = background_.channels() == 3 ? frame : grey_;
      if (have_background && image.channels() == background_.channels()) {
        int cleared = RemoveColourShadow(image, background_, blob.roi, options_.colour, &blob.mask);
        stats_.shadow_pixels += cleared;
        if (cleared > 0) {
          // What is left may fall apart into the target and specks: extract again.
          cv::Mat cleaned;
          cv::medianBlur(blob.mask, cleaned, 3);
          for (Blob& part : FindBlobs(cleaned)) {
            part.roi += blob.roi.tl();
            double part_min =
                MinArea(options_.blobs, mask_.size(), part.roi.y + part.roi.height - 1);
            if (cv::countNonZero(part.mask) >= part_min) kept.push_back(std::move(part));
          }
          continue;
        }
      }
    }
    kept.push_back(std::move(blob));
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
