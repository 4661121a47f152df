#include "engine/track/kalman_box.hpp"

#include <algorithm>

#include <Eigen/Cholesky>
#include <Eigen/LU>

namespace campos::engine::track {

KalmanBox::Vector4 KalmanBox::Measure(const cv::Rect2f& b) {
  return Vector4(b.x + b.width / 2.0, b.y + b.height / 2.0, b.width, b.height);
}

KalmanBox::KalmanBox(const cv::Rect2f& box, const KalmanBoxOptions& options) : options_(options) {
  x_.setZero();
  x_.head<4>() = Measure(box);
  const double h = std::max(1.0, x_(3));
  Vector8 sd;
  // Unknown velocity at birth: wide.
  sd << 2 * options.position_noise * h, 2 * options.position_noise * h,
      2 * options.position_noise * h, 2 * options.position_noise * h,
      10 * options.velocity_noise * h, 10 * options.velocity_noise * h,
      10 * options.velocity_noise * h, 10 * options.velocity_noise * h;
  p_ = sd.cwiseProduct(sd).asDiagonal();
}

void KalmanBox::Predict() {
  Matrix8 f = Matrix8::Identity();
  f.topRightCorner<4, 4>() = Eigen::Matrix4d::Identity();  // dt = 1 frame
  const double h = std::max(1.0, x_(3));
  Vector8 sd;
  sd << options_.position_noise * h, options_.position_noise * h, options_.position_noise * h,
      options_.position_noise * h, options_.velocity_noise * h, options_.velocity_noise * h,
      options_.velocity_noise * h, options_.velocity_noise * h;
  x_ = f * x_;
  x_(2) = std::max(1.0, x_(2));
  x_(3) = std::max(1.0, x_(3));
  p_ = f * p_ * f.transpose() + Matrix8(sd.cwiseProduct(sd).asDiagonal());
}

KalmanBox::Matrix4 KalmanBox::MeasurementNoise() const {
  const double s = options_.measurement_noise * std::max(1.0, x_(3));
  return Matrix4::Identity() * s * s;
}

void KalmanBox::Update(const cv::Rect2f& box) {
  Eigen::Matrix<double, 4, 8> hm = Eigen::Matrix<double, 4, 8>::Zero();
  hm.leftCols<4>() = Matrix4::Identity();
  Matrix4 s = hm * p_ * hm.transpose() + MeasurementNoise();
  Eigen::Matrix<double, 8, 4> k = p_ * hm.transpose() * s.inverse();
  x_ += k * (Measure(box) - hm * x_);
  p_ = (Matrix8::Identity() - k * hm) * p_;
}

void KalmanBox::UpdateCentre(const cv::Point2f& centre) {
  Eigen::Matrix<double, 2, 8> hm = Eigen::Matrix<double, 2, 8>::Zero();
  hm(0, 0) = 1;
  hm(1, 1) = 1;
  const double sd = options_.measurement_noise * std::max(1.0, x_(3));
  Eigen::Matrix2d s = hm * p_ * hm.transpose() + Eigen::Matrix2d::Identity() * sd * sd;
  Eigen::Matrix<double, 8, 2> k = p_ * hm.transpose() * s.inverse();
  x_ += k * (Eigen::Vector2d(centre.x, centre.y) - hm * x_);
  p_ = (Matrix8::Identity() - k * hm) * p_;
}

cv::Rect2f KalmanBox::Box() const {
  return cv::Rect2f(static_cast<float>(x_(0) - x_(2) / 2), static_cast<float>(x_(1) - x_(3) / 2),
                    static_cast<float>(x_(2)), static_cast<float>(x_(3)));
}

double KalmanBox::Mahalanobis2(const cv::Rect2f& box) const {
  Matrix4 s = p_.topLeftCorner<4, 4>() + MeasurementNoise();
  Vector4 d = Measure(box) - x_.head<4>();
  return d.dot(s.ldlt().solve(d));
}

}  // namespace campos::engine::track
