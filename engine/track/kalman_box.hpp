// A constant-velocity Kalman filter on an image box: the paper's state
//   X = [x, y, w, h, vx, vy, vw, vh]^T   (centre, size, their velocities; pixels, pixels/frame)
// and measurement Z = [x, y, w, h]^T (its equation 2). The noise is scaled to the box's height,
// as in DeepSORT: a person twice as near moves and jitters twice as many pixels.
//   process:     sigma_pos = position_noise * h,  sigma_vel = velocity_noise * h  (per frame)
//   measurement: sigma = measurement_noise * h
// Not thread-safe; a plain value.
#pragma once

#include <Eigen/Core>
#include <opencv2/core/types.hpp>

namespace campos::engine::track {

struct KalmanBoxOptions {
  double position_noise = 1.0 / 20;
  double velocity_noise = 1.0 / 160;
  double measurement_noise = 1.0 / 20;
};

class KalmanBox {
 public:
  using Vector8 = Eigen::Matrix<double, 8, 1>;
  using Matrix8 = Eigen::Matrix<double, 8, 8>;
  using Vector4 = Eigen::Matrix<double, 4, 1>;
  using Matrix4 = Eigen::Matrix<double, 4, 4>;

  KalmanBox(const cv::Rect2f& box, const KalmanBoxOptions& options);

  // Advances one frame.
  void Predict();
  // Corrects with a measured box.
  void Update(const cv::Rect2f& box);
  // Corrects the centre only (a sparse optical-flow step), keeping the size's estimate.
  void UpdateCentre(const cv::Point2f& centre);

  cv::Rect2f Box() const;
  cv::Point2f Velocity() const { return {static_cast<float>(x_(4)), static_cast<float>(x_(5))}; }
  // Squared Mahalanobis distance of a measured box from the predicted measurement.
  double Mahalanobis2(const cv::Rect2f& box) const;

 private:
  static Vector4 Measure(const cv::Rect2f& box);
  Matrix4 MeasurementNoise() const;

  KalmanBoxOptions options_;
  Vector8 x_;
  Matrix8 p_;
};

}  // namespace campos::engine::track
