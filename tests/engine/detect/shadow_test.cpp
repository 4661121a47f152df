// The per-pixel texture shadow test on hand-made images with known answers: a darkened copy of
// a textured background is shadow, another texture or a flat patch is not, and a flat background
// says nothing.
#include "engine/detect/shadow.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace campos::engine::detect {
namespace {

using ::testing::HasSubstr;

constexpr int kSize = 60;
const cv::Rect kBlob(15, 15, 30, 30);

cv::Mat Texture(unsigned seed, double low = 60, double high = 200) {
  cv::Mat t(kSize, kSize, CV_8UC1);
  cv::RNG(seed).fill(t, cv::RNG::UNIFORM, low, high);
  return t;
}

cv::Mat Noise(unsigned seed, double sigma) {
  cv::Mat n(kSize, kSize, CV_32F);
  cv::RNG(seed).fill(n, cv::RNG::NORMAL, 0, sigma);
  return n;
}

// The background with `inside` pasted over the blob's box.
cv::Mat Frame(const cv::Mat& background, const cv::Mat& inside) {
  cv::Mat frame = background.clone();
  inside(kBlob).copyTo(frame(kBlob));
  return frame;
}

int Cleared(const cv::Mat& frame, const cv::Mat& background, cv::Mat* blob = nullptr) {
  cv::Mat mask(kBlob.size(), CV_8UC1, cv::Scalar(255));
  int n = RemoveTextureShadow(frame, background, kBlob, TextureShadowOptions{}, &mask);
  EXPECT_EQ(n, kBlob.area() - cv::countNonZero(mask));
  if (blob) *blob = mask;
  return n;
}

TEST(TextureShadow, ADarkenedCopyOfTheGroundIsShadow) {
  const cv::Mat ground = Texture(1);
  cv::Mat dark;
  cv::Mat f;
  ground.convertTo(f, CV_32F);
  f = 0.55 * f + Noise(2, 2.0);
  f.convertTo(dark, CV_8U);
  cv::Mat mask;
  EXPECT_GT(Cleared(Frame(ground, dark), ground, &mask), 0.95 * kBlob.area());
}

TEST(TextureShadow, AnotherTextureOrAFlatTargetIsKept) {
  const cv::Mat ground = Texture(1);
  cv::Mat other;
  Texture(3, 30, 110).copyTo(other);  // darker on the whole, as a shadow is, but other texture
  EXPECT_LT(Cleared(Frame(ground, other), ground), 0.05 * kBlob.area());
  cv::Mat flat;
  cv::Mat f(kSize, kSize, CV_32F, cv::Scalar(70));
  f += Noise(4, 2.0);
  f.convertTo(flat, CV_8U);
  EXPECT_LT(Cleared(Frame(ground, flat), ground), 0.05 * kBlob.area());
}

TEST(TextureShadow, AFlatGroundSaysNothing) {
  const cv::Mat ground(kSize, kSize, CV_8UC1, cv::Scalar(150));
  const cv::Mat dark(kSize, kSize, CV_8UC1, cv::Scalar(80));  // a shadow or a dark shirt
  EXPECT_EQ(Cleared(Frame(ground, dark), ground), 0);
}

TEST(TextureShadow, BrighterThanTheGroundIsNeverShadow) {
  const cv::Mat ground = Texture(1, 40, 120);
  cv::Mat bright;
  ground.convertTo(bright, CV_8U, 1.5);
  EXPECT_EQ(Cleared(Frame(ground, bright), ground), 0);
}

TEST(TextureShadow, OptionsAreChecked) {
  std::string error;
  EXPECT_TRUE(TextureShadowOptions{}.IsValid(&error));
  TextureShadowOptions even;
  even.window_px = 6;
  EXPECT_FALSE(even.IsValid(&error));
  EXPECT_THAT(error, HasSubstr("window_px"));
  TextureShadowOptions ncc;
  ncc.min_ncc = 1.5;
  EXPECT_FALSE(ncc.IsValid(&error));
  EXPECT_THAT(error, HasSubstr("min_ncc"));
  TextureShadowOptions bounds;
  bounds.min_brightness = 0.9;
  bounds.max_brightness = 0.5;
  EXPECT_FALSE(bounds.IsValid(&error));
  EXPECT_THAT(error, HasSubstr("brightness"));
}

}  // namespace
}  // namespace campos::engine::detect
