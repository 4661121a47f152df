// Synthetic frames with known truth for the detection tests: a fixed textured background with
// sensor noise, and optional parts: a moving square, a soft-edged dark shadow, a swaying texture.
#pragma once

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace campos::testing {

struct SceneOptions {
  cv::Size size{192, 144};
  double noise_sigma = 3.0;  // sensor noise, grey levels
  unsigned seed = 7;
  int texture_cell = 8;        // px: the ground's blotches are this size (smaller: finer texture)
  double texture_spread = 20;  // grey levels each side of the ground's mean colour
};

class SyntheticScene {
 public:
  explicit SyntheticScene(const SceneOptions& options = {})
      : options_(options), rng_(options.seed) {
    background_.create(options.size, CV_8UC3);
    cv::RNG texture(options.seed + 1);
    // A mid-grey ground with low-contrast blotches: texture without extreme values.
    cv::Mat small(options.size.height / options.texture_cell,
                  options.size.width / options.texture_cell, CV_8UC3);
    const cv::Scalar mean(110, 120, 130);
    const cv::Scalar spread = cv::Scalar::all(options.texture_spread);
    texture.fill(small, cv::RNG::UNIFORM, mean - spread, mean + spread);
    cv::resize(small, background_, options.size, 0, 0, cv::INTER_LINEAR);
  }

  const cv::Mat& background() const { return background_; }

  // The next frame: the background, then `paint` draws on it, then noise.
  template <typename Paint>
  cv::Mat Frame(Paint&& paint) {
    cv::Mat frame = background_.clone();
    paint(frame);
    cv::Mat noise(frame.size(), CV_16SC3);
    rng_.fill(noise, cv::RNG::NORMAL, cv::Scalar::all(0), cv::Scalar::all(options_.noise_sigma));
    cv::Mat out;
    frame.convertTo(out, CV_16SC3);
    out += noise;
    out.convertTo(frame, CV_8UC3);
    return frame;
  }
  cv::Mat Frame() {
    return Frame([](cv::Mat&) {});
  }

  // A sharp-edged target of a colour far from the ground.
  static void Square(cv::Mat& frame, cv::Rect box, cv::Scalar colour = cv::Scalar(30, 200, 240)) {
    cv::rectangle(frame, box, colour, cv::FILLED);
  }

  // A cast shadow: the ground darkened to `darkness` in `box`, with edges ramped over `soft` px.
  static void Shadow(cv::Mat& frame, cv::Rect box, double darkness = 0.55, int soft = 12) {
    cv::Mat gain(frame.size(), CV_32FC1, cv::Scalar(0));
    cv::rectangle(gain, box, cv::Scalar(1.0), cv::FILLED);
    int k = 2 * soft + 1;
    cv::blur(gain, gain, cv::Size(k, k));
    cv::Mat factor = 1.0 - (1.0 - darkness) * gain;
    cv::Mat f3;
    cv::merge(std::vector<cv::Mat>{factor, factor, factor}, f3);
    cv::Mat img;
    frame.convertTo(img, CV_32FC3);
    img = img.mul(f3);
    img.convertTo(frame, CV_8UC3);
  }

  // Leaves in the wind: a high-contrast texture in `box`, shifted by `shift` px.
  void Sway(cv::Mat& frame, cv::Rect box, int shift) const {
    cv::Mat leaves(box.height, box.width + 8, CV_8UC3);
    cv::RNG r(options_.seed + 99);
    cv::Mat small(leaves.rows / 3 + 1, leaves.cols / 3 + 1, CV_8UC3);
    r.fill(small, cv::RNG::UNIFORM, cv::Scalar(20, 60, 20), cv::Scalar(80, 160, 80));
    cv::resize(small, leaves, leaves.size(), 0, 0, cv::INTER_LINEAR);
    leaves(cv::Rect(4 + shift, 0, box.width, box.height)).copyTo(frame(box));
  }

 private:
  SceneOptions options_;
  cv::RNG rng_;
  cv::Mat background_;
};

}  // namespace campos::testing
