// Shadow tests, applied to each blob of the foreground mask.
//
// The band test is the paper's (section 3.1): a real moving object shows strong frame-to-frame
// change along its border, a cast shadow's soft border does not. With D the blob's mask,
//   band = Dilate(D) - Erode(D)                                   (the paper's equation 1)
//   N1 = |band|,  N2 = |band AND (|I_t - I_{t-1}| > diff_threshold)|
// and the blob is a target when N2 / N1 >= min_moving_share, a shadow otherwise. The text lost
// the fraction's layout ("N1 N2 > T"); N2/N1 (the moving share of the border) is the reading
// under which a larger value means "more like a target", and the one our measurements on PETS
// support (README, detection benchmark).
//
// The colour test is the usual per-pixel one (after Horprasert et al. 1999 and Cucchiara et al.
// 2003): a shadow darkens the background without changing its chromaticity, so a foreground pixel
// I over background B is shadow when
//   min_brightness <= |I| / |B| <= max_brightness   and   |I/|I| - B/|B|| <= max_chroma
// (|.| the L1 norm over B, G, R; in grey only the brightness ratio applies).
#pragma once

#include <string>

#include <opencv2/core.hpp>

namespace campos::engine::detect {

struct BandShadowOptions {
  int band_px = 2;          // Dilate and Erode by a (2 band_px + 1) square
  int diff_threshold = 10;  // grey levels of |I_t - I_{t-1}| that count as change
  // N2 / N1 at or above this: a target. Chosen on PETS S2L1 (0.10-0.20 score within 0.006).
  double min_moving_share = 0.10;

  bool IsValid(std::string* error) const;
};

struct ColourShadowOptions {
  double min_brightness = 0.35;
  double max_brightness = 0.92;
  double max_chroma = 0.06;  // L1 distance between normalised colours (sum 1)

  bool IsValid(std::string* error) const;
};

// N2 / N1 for one blob. `blob` is CV_8UC1 over `roi` of the frame (255 inside the blob);
// `grey` and `previous_grey` are whole frames. Pixels of the band outside the frame are skipped.
double BandMovingShare(const cv::Mat& blob, const cv::Rect& roi, const cv::Mat& grey,
                       const cv::Mat& previous_grey, const BandShadowOptions& options);

// Clears the shadow pixels of `blob` (CV_8UC1 over `roi`). `frame` and `background` are whole
// images with the same channels (1 or 3). Returns how many pixels it cleared.
int RemoveColourShadow(const cv::Mat& frame, const cv::Mat& background, const cv::Rect& roi,
                       const ColourShadowOptions& options, cv::Mat* blob);

}  // namespace campos::engine::detect
