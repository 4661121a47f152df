#include "engine/detect/blobs.hpp"

#include <algorithm>
#include <cstring>

#include <opencv2/imgproc.hpp>

namespace campos::engine::detect {
namespace {

// Length of the overlap of [a0, a1) and [b0, b1), negative for a gap.
int Overlap(int a0, int a1, int b0, int b1) { return std::min(a1, b1) - std::max(a0, b0); }

bool ShouldMerge(const Blob& a, const Blob& b, const BlobOptions& o) {
  const cv::Rect& r = a.roi;
  const cv::Rect& s = b.roi;
  int ox = Overlap(r.x, r.x + r.width, s.x, s.x + s.width);
  int oy = Overlap(r.y, r.y + r.height, s.y, s.y + s.height);
  cv::Rect u = r | s;
  double aspect = static_cast<double>(u.height) / u.width;
  // Side by side (a vertical occluder): a small horizontal gap, half of the shorter height shared.
  // Each part must be slimmer than a whole person (h/w >= 3): halves of one body, not two people.
  const bool slim = r.height >= 3 * r.width && s.height >= 3 * s.width;
  if (slim && ox >= -o.merge_gap_px && oy >= 0.5 * std::min(r.height, s.height) &&
      ox < 0.5 * std::min(r.width, s.width) && aspect >= o.min_merged_aspect) {
    return true;
  }
  // Stacked (a horizontal occluder): a small vertical gap, half of the narrower width shared.
  if (oy >= -o.merge_gap_px && ox >= 0.5 * std::min(r.width, s.width) &&
      oy < 0.5 * std::min(r.height, s.height) && aspect <= o.max_merged_aspect) {
    return true;
  }
  return false;
}

Blob Union(const Blob& a, const Blob& b) {
  Blob u;
  u.roi = a.roi | b.roi;
  u.mask = cv::Mat::zeros(u.roi.size(), CV_8UC1);
  for (const Blob* part : {&a, &b}) {
    cv::Mat dst = u.mask(cv::Rect(part->roi.tl() - u.roi.tl(), part->roi.size()));
    cv::bitwise_or(dst, part->mask, dst);
  }
  return u;
}

// Mean column of the mask pixels in rows [y0, y1) of the blob.
float MeanColumn(const cv::Mat& mask, int y0, int y1) {
  double sum = 0;
  int n = 0;
  for (int y = std::max(0, y0); y < std::min(mask.rows, y1); ++y) {
    const std::uint8_t* m = mask.ptr<std::uint8_t>(y);
    for (int x = 0; x < mask.cols; ++x) {
      if (m[x]) {
        sum += x;
        ++n;
      }
    }
  }
  return n ? static_cast<float>(sum / n) : 0.5f * static_cast<float>(mask.cols - 1);
}

}  // namespace

bool BlobOptions::IsValid(std::string* error) const {
  if (!(median_px == 0 || median_px == 3 || median_px == 5)) {
    *error = "median_px must be 0, 3 or 5";
    return false;
  }
  if (!(min_area_top >= 0 && min_area_bottom >= 0 && min_area_top < 0.5 && min_area_bottom < 0.5)) {
    *error = "min_area_top and min_area_bottom must be fractions of the image from 0 to 0.5";
    return false;
  }
  if (merge_gap_px < 0 || merge_gap_px > 100) {
    *error = "merge_gap_px must be from 0 to 100";
    return false;
  }
  if (!(min_merged_aspect > 0 && max_merged_aspect >= min_merged_aspect)) {
    *error = "need 0 < min_merged_aspect <= max_merged_aspect";
    return false;
  }
  for (const auto& polygon : ignore_regions) {
    if (polygon.size() < 3) {
      *error = "an ignore region needs at least 3 points";
      return false;
    }
  }
  return true;
}

namespace {

// Each row of `dst` the combination by `pick` (max or min) of the rows of `src` from y - above to
// y + below that lie in the image.
template <typename Pick>
void CombineRows(const cv::Mat& src, int above, int below, Pick pick, cv::Mat* dst) {
  const int rows = src.rows;
  const int cols = src.cols;
  for (int y = 0; y < rows; ++y) {
    std::uint8_t* __restrict out = dst->ptr<std::uint8_t>(y);
    std::memcpy(out, src.ptr<std::uint8_t>(y), static_cast<std::size_t>(cols));
    for (int k = std::max(0, y - above); k <= std::min(rows - 1, y + below); ++k) {
      const std::uint8_t* __restrict in = src.ptr<std::uint8_t>(k);
      for (int x = 0; x < cols; ++x) out[x] = pick(out[x], in[x]);
    }
  }
}

}  // namespace

void VerticalClose(int height, cv::Mat* mask, cv::Mat* scratch) {
  // The line's rows relative to its anchor, OpenCV's (height / 2), in both passes.
  const int above = height / 2;
  const int below = height - 1 - above;
  scratch->create(mask->size(), CV_8UC1);
  auto max = [](std::uint8_t a, std::uint8_t b) { return std::max(a, b); };
  auto min = [](std::uint8_t a, std::uint8_t b) { return std::min(a, b); };
  CombineRows(*mask, above, below, max, scratch);  // dilation
  CombineRows(*scratch, above, below, min, mask);  // erosion
}

std::vector<Blob> FindBlobs(const cv::Mat& mask) {
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(mask, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_SIMPLE);
  std::vector<Blob> blobs;
  blobs.reserve(contours.size());
  for (int i = 0; i < static_cast<int>(contours.size()); ++i) {
    Blob b;
    b.roi = cv::boundingRect(contours[i]);
    b.mask = cv::Mat::zeros(b.roi.size(), CV_8UC1);
    cv::drawContours(b.mask, contours, i, cv::Scalar(255), cv::FILLED, cv::LINE_8, cv::noArray(), 0,
                     -b.roi.tl());
    blobs.push_back(std::move(b));
  }
  return blobs;
}

double MinArea(const BlobOptions& options, cv::Size size, int row) {
  double t =
      size.height > 1 ? std::clamp(static_cast<double>(row) / (size.height - 1), 0.0, 1.0) : 1.0;
  double fraction = options.min_area_top + (options.min_area_bottom - options.min_area_top) * t;
  return fraction * size.area();
}

std::vector<Blob> MergeFragments(std::vector<Blob> blobs, const BlobOptions& options) {
  bool merged = true;
  while (merged) {
    merged = false;
    for (std::size_t i = 0; i < blobs.size() && !merged; ++i) {
      for (std::size_t j = i + 1; j < blobs.size() && !merged; ++j) {
        if (!ShouldMerge(blobs[i], blobs[j], options)) continue;
        blobs[i] = Union(blobs[i], blobs[j]);
        blobs.erase(blobs.begin() + static_cast<std::ptrdiff_t>(j));
        merged = true;
      }
    }
  }
  return blobs;
}

Detection Describe(const Blob& blob) {
  Detection d;
  const cv::Mat& m = blob.mask;
  int top = -1;
  int bottom = -1;
  for (int y = 0; y < m.rows; ++y) {
    if (cv::countNonZero(m.row(y)) == 0) continue;
    if (top < 0) top = y;
    bottom = y;
  }
  if (top < 0) top = bottom = 0;
  cv::Moments mo = cv::moments(m, /*binaryImage=*/true);
  d.area_px = static_cast<float>(mo.m00);
  d.box_px = cv::Rect2f(static_cast<float>(blob.roi.x), static_cast<float>(blob.roi.y + top),
                        static_cast<float>(blob.roi.width), static_cast<float>(bottom - top + 1));
  d.centroid_px =
      mo.m00 > 0 ? cv::Point2f(static_cast<float>(blob.roi.x + mo.m10 / mo.m00),
                               static_cast<float>(blob.roi.y + mo.m01 / mo.m00))
                 : cv::Point2f(d.box_px.x + d.box_px.width / 2, d.box_px.y + d.box_px.height / 2);
  // The lowest and highest 3% of the rows (at least one) give the foot's and head's column.
  int band = std::max(1, (bottom - top + 1) * 3 / 100);
  d.foot_px =
      cv::Point2f(blob.roi.x + MeanColumn(m, bottom - band + 1, bottom + 1),
                  static_cast<float>(blob.roi.y + bottom + 1));  // the lowest row's lower edge
  d.head_px = cv::Point2f(blob.roi.x + MeanColumn(m, top, top + band),
                          static_cast<float>(blob.roi.y + top));
  float box_area = d.box_px.width * d.box_px.height;
  d.score = box_area > 0 ? std::min(1.0f, d.area_px / box_area) : 0.0f;
  return d;
}

}  // namespace campos::engine::detect
