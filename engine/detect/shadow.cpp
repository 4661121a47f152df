#include "engine/detect/shadow.hpp"

#include <algorithm>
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

bool TextureShadowOptions::IsValid(std::string* error) const {
  if (!(min_brightness > 0 && min_brightness < max_brightness && max_brightness <= 1)) {
    *error = "texture brightness bounds must satisfy 0 < min_brightness < max_brightness <= 1";
    return false;
  }
  if (window_px < 3 || window_px > 31 || window_px % 2 == 0) {
    *error = "texture window_px must be odd, from 3 to 31";
    return false;
  }
  if (!(min_ncc >= -1 && min_ncc <= 1)) {
    *error = "min_ncc must be from -1 to 1";
    return false;
  }
  if (!(min_texture >= 0 && min_texture <= 128)) {
    *error = "min_texture must be from 0 to 128 grey levels";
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
  // Without divisions: min <= ip / bq <= max is min bq <= ip <= max bq, and
  // sum |p/ip - q/bq| <= c is sum |p bq - q ip| <= c ip bq.
  int cleared = 0;
  for (int y = 0; y < roi.height; ++y) {
    std::uint8_t* m = blob->ptr<std::uint8_t>(y);
    const std::uint8_t* in = frame.ptr<std::uint8_t>(roi.y + y) + roi.x * 3;
    const std::uint8_t* bg = background.ptr<std::uint8_t>(roi.y + y) + roi.x * 3;
    for (int x = 0; x < roi.width; ++x) {
      if (m[x] == 0) continue;
      const std::uint8_t* p = in + x * 3;
      const std::uint8_t* q = bg + x * 3;
      const int ip = p[0] + p[1] + p[2];
      const int bq = q[0] + q[1] + q[2];
      if (bq < 9) continue;  // a black background says nothing
      if (ip < options.min_brightness * bq || ip > options.max_brightness * bq) continue;
      int chroma = 0;
      for (int c = 0; c < 3; ++c) chroma += std::abs(p[c] * bq - q[c] * ip);
      if (chroma > options.max_chroma * ip * bq) continue;
      m[x] = 0;
      ++cleared;
    }
  }
  return cleared;
}

void GroundMean::Update(const cv::Mat& grey, const cv::Mat& foreground) {
  if (mean_.size() != grey.size()) {
    grey.convertTo(mean_, CV_16S, kOne);
    frames_ = 1;
    return;
  }
  // Weight 2^-shift: 1/2, 1/2, 1/4, 1/4, 1/4, 1/4, 1/8 ... over the first frames (about their
  // mean), every row. Then one row in four a frame, in turn, at weight 1/8: the time constant of
  // 1/32 a frame at a quarter of the cost. Signed 16-bit lanes: the SSE2 baseline vectorises
  // shifts, not 32-bit products.
  constexpr int kRowStride = 4;
  int shift = 0;
  while ((2 << shift) <= frames_ + 1 && shift < 3) ++shift;
  const bool started = frames_ >= 8 * kRowStride;
  const int first_row = started ? frames_ % kRowStride : 0;
  const int stride = started ? kRowStride : 1;
  ++frames_;
  for (int y = first_row; y < grey.rows; y += stride) {
    const std::uint8_t* g = grey.ptr<std::uint8_t>(y);
    const std::uint8_t* f = foreground.ptr<std::uint8_t>(y);
    std::int16_t* m = mean_.ptr<std::int16_t>(y);
    for (int x = 0; x < grey.cols; ++x) {
      const auto target = static_cast<std::int16_t>(g[x] << 7);
      const auto step = static_cast<std::int16_t>((target - m[x]) >> shift);
      m[x] = static_cast<std::int16_t>(m[x] + (f[x] == 0 ? step : 0));
    }
  }
}

void GroundMean::Region(const cv::Rect& region, cv::Mat* out) const {
  out->create(mean_.size(), CV_8UC1);
  const cv::Rect r = region & cv::Rect(0, 0, mean_.cols, mean_.rows);
  cv::Mat dst = (*out)(r);
  mean_(r).convertTo(dst, CV_8U, 1.0 / kOne);
}

void GroundMean::Reset() {
  mean_.release();
  frames_ = 0;
}

int RemoveTextureShadow(const cv::Mat& grey, const cv::Mat& background_grey, const cv::Rect& roi,
                        const TextureShadowOptions& options, cv::Mat* blob) {
  // Window sums over the blob's pixels only: a window at the blob's edge would otherwise mix the
  // unshadowed ground outside with the shadowed inside, and the step between them is no texture
  // the background has. The blob's box is grown by half a window with zeros (outside the blob).
  const int half = options.window_px / 2;
  const cv::Rect grown(roi.x - half, roi.y - half, roi.width + 2 * half, roi.height + 2 * half);
  const cv::Rect clipped = grown & cv::Rect(0, 0, grey.cols, grey.rows);
  const cv::Rect inside(clipped.x - grown.x, clipped.y - grown.y, clipped.width, clipped.height);
  cv::Mat m = cv::Mat::zeros(grown.size(), CV_32F);
  cv::Mat i = cv::Mat::zeros(grown.size(), CV_32F);
  cv::Mat b = cv::Mat::zeros(grown.size(), CV_32F);
  blob->convertTo(m(cv::Rect(half, half, roi.width, roi.height)), CV_32F, 1.0 / 255);
  grey(clipped).convertTo(i(inside), CV_32F);
  background_grey(clipped).convertTo(b(inside), CV_32F);
  i = i.mul(m);
  b = b.mul(m);
  const cv::Size window(options.window_px, options.window_px);
  auto sum = [&](const cv::Mat& x) {
    cv::Mat out;
    cv::boxFilter(x, out, CV_32F, window, cv::Point(-1, -1), false, cv::BORDER_CONSTANT);
    return out;
  };
  const cv::Mat n = sum(m);
  const cv::Mat si = sum(i);
  const cv::Mat sb = sum(b);
  const cv::Mat sii = sum(i.mul(i));
  const cv::Mat sbb = sum(b.mul(b));
  const cv::Mat sib = sum(i.mul(b));
  const double min_var_b = options.min_texture * options.min_texture;
  // Fewer blob pixels than half a window: too few to judge.
  const float min_count = 0.5f * static_cast<float>(options.window_px * options.window_px);
  int cleared = 0;
  for (int y = 0; y < roi.height; ++y) {
    std::uint8_t* mask = blob->ptr<std::uint8_t>(y);
    const int gy = y + half;
    const float* pn = n.ptr<float>(gy) + half;
    const float* pi = si.ptr<float>(gy) + half;
    const float* pb = sb.ptr<float>(gy) + half;
    const float* pii = sii.ptr<float>(gy) + half;
    const float* pbb = sbb.ptr<float>(gy) + half;
    const float* pib = sib.ptr<float>(gy) + half;
    for (int x = 0; x < roi.width; ++x) {
      if (mask[x] == 0 || pn[x] < min_count) continue;
      const double count = pn[x];
      const double mean_i = pi[x] / count;
      const double mean_b = pb[x] / count;
      if (mean_b < 3.0) continue;  // a black background says nothing
      const double ratio = mean_i / mean_b;
      if (ratio < options.min_brightness || ratio > options.max_brightness) continue;
      const double var_b = pbb[x] / count - mean_b * mean_b;
      if (var_b < min_var_b) continue;
      const double var_i = pii[x] / count - mean_i * mean_i;
      if (var_i <= 0) continue;
      const double ncc = (pib[x] / count - mean_i * mean_b) / std::sqrt(var_i * var_b);
      if (ncc < options.min_ncc) continue;
      mask[x] = 0;
      ++cleared;
    }
  }
  return cleared;
}

}  // namespace campos::engine::detect
