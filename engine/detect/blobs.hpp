// From a foreground mask to blobs and Detections: extraction, the row-dependent size filter, the
// merging of fragments of one body, and the measures of a blob (box, foot, head).
#pragma once

#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "engine/detect/detection.hpp"

namespace campos::engine::detect {

// One connected region: its box in the frame and its mask over that box (CV_8UC1, 255 inside).
struct Blob {
  cv::Rect roi;
  cv::Mat mask;
};

struct BlobOptions {
  // Median filter aperture on the mask before extraction (odd, 3 or 5; 0: none). It removes
  // isolated pixels and fills pinholes at a fraction of the cost of opening and closing.
  int median_px = 3;
  // Height of a vertical closing after the median filter (0: none): joins the parts of one body
  // that a low-contrast band of clothing separates. 5 lifted F1@0.5 on PETS frames 1-450 (grey
  // 0.713 -> 0.729, colour unchanged), on the held-out frames (grey 0.822 -> 0.843, colour 0.827
  // -> 0.831) and on the simulator (grey by 0.03-0.11, colour by 0-0.016); 7-11 gained less.
  int close_px = 5;
  // Smallest blob area, as a fraction of the image's area, for a blob whose foot is on the top
  // row and on the bottom row; linear in between (far targets are small). Fractions, so that the
  // same settings serve any image size.
  double min_area_top = 0.0002;
  double min_area_bottom = 0.0015;
  // Fragments of one body split by a thin occluder (a pole, a railing) are merged when their boxes
  // are at most merge_gap_px apart and overlap by half along the other axis, and the merged box
  // stays person-like: side by side parts only when each is slimmer than a whole person
  // (height >= 3 x width: two halves of one body, not two people walking abreast) and the merged
  // height/width >= min_merged_aspect; stacked parts only when it is <= max_merged_aspect.
  int merge_gap_px = 6;
  double min_merged_aspect = 1.5;
  double max_merged_aspect = 5.0;
  // Regions where nothing is detected (swaying trees, screens), polygons in pixels.
  std::vector<std::vector<cv::Point>> ignore_regions;

  bool IsValid(std::string* error) const;
};

// A morphological closing of a CV_8UC1 mask by a vertical line of `height` pixels (a dilation,
// then an erosion; outside the image counts as neither), in place; `scratch` is reused between
// calls. As cv::morphologyEx(MORPH_CLOSE) with a 1 x height kernel, at a fraction of its cost:
// row maxima and minima over contiguous bytes, which the compiler vectorises.
void VerticalClose(int height, cv::Mat* mask, cv::Mat* scratch);

// The external contours of `mask`, each filled (holes closed) into its own blob.
std::vector<Blob> FindBlobs(const cv::Mat& mask);

// The smallest area in pixels of a blob whose lowest row is `row`, in an image of `size`.
double MinArea(const BlobOptions& options, cv::Size size, int row);

// Merges fragments as BlobOptions describes, until no pair qualifies.
std::vector<Blob> MergeFragments(std::vector<Blob> blobs, const BlobOptions& options);

// The measures of a non-empty blob.
Detection Describe(const Blob& blob);

}  // namespace campos::engine::detect
