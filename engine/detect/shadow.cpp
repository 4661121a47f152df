#include "engine/detect/shadow.hpp"

#include <cmath>

#include <opencv2/imgproc.hpp>

namespace campos::engine::detect {

bool BandShadowOptions::IsValid(std::string* error) const {
  if (band_px < 1 || band_px > 20) {
    *error = "band_px must be from 1 to 20";
    return false;
  }
  if (diff_threshold < 1 || diff_threshold > 255) {
    *error = "diff_threshold must be from 1 to 255";
    return false;
  }
  if (!(min_moving_share >= 0 && min_moving_share <= 1)) {
    *error = "min_moving_share must be from 0 to 1";
    return false;
  }
  return true;
}

bool ColourShadowOptions::IsValid(std::string* error) const {
  if (!(min_brightness > 0 && min_brightness < max_brightness && max_brightness <= 1)) {
    *error = "brightness bounds must satisfy 0 < min_brightness < max_brightness <= 1";
    return false;
  }
  if (!(max_chroma >= 0 && max_chroma <= 2)) {
    *error = "max_chroma must be from 0 to 2";
    return false;
  }
  return true;
}

double BandMovingShare(const cv::Mat& blob, const cv::Rect& roi, const cv::Mat& grey,
                       const cv::Mat& previous_grey, const BandShadowOptions& options) {
  const int b = options.band_px;
  // Work on the blob's box grown by the band, clipped to the frame.
  cv::Rect grown(roi.x - b, roi.y - b, roi.width + 2 * b, roi.height + 2 * b);
  cv::Rect clipped = grown & cv::Rect(0, 0, grey.cols, grey.rows);
  cv::Mat d = cv::Mat::zeros(grown.size(), CV_8UC1);
  blob.copyTo(d(cv::Rect(b, b, roi.width, roi.height)));
  cv::Mat kernel = cv::getStructuringElement(cv::MORPH_RECT, cv::Size(2 * b + 1, 2 * b + 1));
  cv::Mat dilated;
  cv::Mat eroded;
  cv::dilate(d, dilated, kernel);
  cv::erode(d, eroded, kernel, cv::Point(-1, -1), 1, cv::BORDER_CONSTANT, cv::Scalar(0));
  cv::Mat band = dilated - eroded;
  cv::Rect inside(clipped.x - grown.x, clipped.y - grown.y, clipped.width, clipped.height);
  cv::Mat band_in = band(inside);
  cv::Mat diff;
  cv::absdiff(grey(clipped), previous_grey(clipped), diff);
  int n1 = 0;
  int n2 = 0;
  const auto t = static_cast<std::uint8_t>(options.diff_threshold);
  for (int y = 0; y < band_in.rows; ++y) {
    const std::uint8_t* m = band_in.ptr<std::uint8_t>(y);
    const std::uint8_t* f = diff.ptr<std::uint8_t>(y);
    for (int x = 0; x < band_in.cols; ++x) {
      if (m[x] == 0) continue;
      ++n1;
      n2 += f[x] > t ? 1 : 0;
    }
  }
  return n1 == 0 ? 0.0 : static_cast<double>(n2) / n1;
}

int RemoveColourShadow(const cv::Mat& frame, const cv::Mat& background, const cv::Rect& roi,
                       const ColourShadowOptions& options, cv::Mat* blob) {
  int cleared = 0;
  const int channels = frame.channels();
  for (int y = 0; y < roi.height; ++y) {
    std::uint8_t* m = blob->ptr<std::uint8_t>(y);
    const std::uint8_t* in = frame.ptr<std::uint8_t>(roi.y + y) + roi.x * channels;
    const std::uint8_t* bg = background.ptr<std::uint8_t>(roi.y + y) + roi.x * channels;
    for (int x = 0; x < roi.width; ++x) {
      if (m[x] == 0) continue;
      const std::uint8_t* p = in + x * channels;
      const std::uint8_t* q = bg + x * channels;
      double ip = 0;
      double bq = 0;
      for (int c = 0; c < channels; ++c) {
        ip += p[c];
        bq += q[c];
      }
      if (bq < 3.0 * channels) continue;  // a black background says nothing
      double ratio = ip / bq;
      if (ratio < options.min_brightness || ratio > options.max_brightness) continue;
      if (channels == 3 && ip > 0) {
        double chroma = 0;
        for (int c = 0; c < 3; ++c) chroma += std::abs(p[c] / ip - q[c] / bq);
        if (chroma > options.max_chroma) continue;
      }
      m[x] = 0;
      ++cleared;
    }
  }
  return cleared;
}

}  // namespace campos::engine::detect
