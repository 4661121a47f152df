// Shadow tests, applied to each blob of the foreground mask.
//
// The band test is the paper's (section 3.1): a real moving object shows strong frame-to-frame
// change along its border, a cast shadow's soft border does not. With D the blob's mask,
//   band = Dilate(D) - Erode(D)                                   (the paper's equation 1)
//   N1 = |band|,  N2 = |band AND (|I_t - I_{t-1}| > diff_threshold)|
// and the blob is a target when N2 / N1 >= min_moving_share, a shadow otherwise. The text lost
// the fraction's layout ("N1 N2 > T"); N2/N1 (the moving share of the border) is the reading
// under which a larger value means "more like a target", and the one our measurements on PETS
// support (docs/benchmarks.md, detection).
//
// The colour test is the usual per-pixel one (after Horprasert et al. 1999 and Cucchiara et al.
// 2003): a shadow darkens the background without changing its chromaticity, so a foreground pixel
// I over background B is shadow when
//   min_brightness <= |I| / |B| <= max_brightness   and   |I/|I| - B/|B|| <= max_chroma
// (|.| the L1 norm over B, G, R; on BGR images only: in grey it would be a brightness ratio alone,
// which cuts dark clothing, and the texture test serves instead).
//
// The texture test works on grey images, where the colour test has only the brightness ratio and
// so cannot tell a dark shirt from a shadow. A cast shadow darkens the ground but keeps its
// texture (the approach Sanin, Sanderson and Lovell 2012 found the most reliable in their survey;
// the window NCC is that of Jacques, Jung and Musse 2005): a foreground pixel is shadow when
//   min_brightness <= mean(I) / mean(B) <= max_brightness   over a window around it, and
//   NCC(I, B) >= min_ncc                                      over that window,
// NCC being the zero-mean normalised cross-correlation. A background too flat to compare (its
// standard deviation in the window under min_texture grey levels) says nothing, and such a pixel
// is kept: on a flat floor the test removes nothing rather than the people.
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

struct TextureShadowOptions {
  double min_brightness = 0.25;
  double max_brightness = 0.95;
  int window_px = 7;         // odd, 3 to 31
  double min_ncc = 0.5;      // chosen on PETS 1-450 (0.4-0.7 within 0.013) and the simulator (docs)
  double min_texture = 2.0;  // grey levels (standard deviation of the background in the window)

  bool IsValid(std::string* error) const;
};

// The texture test's background: a running mean of the grey frames, updated only where the
// background model saw background (a passing target does not blur into it), weight about 1/(n+1)
// over the first frames, then a time constant of 32 frames (a quarter of the rows a frame at
// 1/8), in 8.7 fixed point. The models' own estimates do not serve:
// the sample-based model's samples are mixed between neighbouring pixels by its initialisation and
// propagation, which blurs a fine ground texture (paving, tiles) away.
class GroundMean {
 public:
  // `grey` CV_8UC1, `foreground` CV_8UC1 of its size (non-zero: not updated). The first frame,
  // or one of another size, starts again.
  void Update(const cv::Mat& grey, const cv::Mat& foreground);
  // The mean over `region` (clipped to the image) written into `*out`, CV_8UC1 of the image's
  // size, allocated when it is not.
  void Region(const cv::Rect& region, cv::Mat* out) const;
  void Reset();
  bool empty() const { return mean_.empty(); }

 private:
  static constexpr int kOne = 128;  // fixed point: grey level x 128, in CV_16S
  cv::Mat mean_;
  int frames_ = 0;
};

// N2 / N1 for one blob. `blob` is CV_8UC1 over `roi` of the frame (255 inside the blob);
// `grey` and `previous_grey` are whole frames. Pixels of the band outside the frame are skipped.
double BandMovingShare(const cv::Mat& blob, const cv::Rect& roi, const cv::Mat& grey,
                       const cv::Mat& previous_grey, const BandShadowOptions& options);

// Clears the shadow pixels of `blob` (CV_8UC1 over `roi`). `frame` and `background` are whole
// BGR images. Returns how many pixels it cleared.
int RemoveColourShadow(const cv::Mat& frame, const cv::Mat& background, const cv::Rect& roi,
                       const ColourShadowOptions& options, cv::Mat* blob);

// Clears the shadow pixels of `blob` (CV_8UC1 over `roi`) by the texture test. `grey` and
// `background_grey` are whole CV_8UC1 images. Returns how many pixels it cleared.
int RemoveTextureShadow(const cv::Mat& grey, const cv::Mat& background_grey, const cv::Rect& roi,
                        const TextureShadowOptions& options, cv::Mat* blob);

}  // namespace campos::engine::detect
