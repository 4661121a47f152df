// The camera model every part of campos uses: a pinhole camera with lens distortion and a pose.
//
//   X_c = R X_w + t                       R, t: camera_from_world; world in metres, Z up, ground
//                                          usually Z = 0; camera frame x right, y down, z forward
//   x = X_c / Z_c, y = Y_c / Z_c          normalised, undistorted image coordinates
//   (x_d, y_d) = Distort(x, y)            see DistortionModel
//   u = fx x_d + skew y_d + cx,  v = fy y_d + cy      pixels, (0, 0) the centre of the top-left
//   pixel
//
// A plain value: copyable, thread-compatible (const methods may be called from many threads).
#pragma once

#include <string>

#include <Eigen/Core>
#include <opencv2/core/types.hpp>

#include "engine/status.hpp"

namespace campos::engine::calib {

enum class DistortionModel {
  kNone,
  // OpenCV's (Brown-Conrady) model, r^2 = x^2 + y^2:
  //   x_d = x (1 + k1 r^2 + k2 r^4 + k3 r^6) + 2 p1 x y + p2 (r^2 + 2 x^2)
  //   y_d = y (1 + k1 r^2 + k2 r^4 + k3 r^6) + p1 (r^2 + 2 y^2) + 2 p2 x y
  kOpenCv,
  // Tsai's one-coefficient radial model, stated from the distorted side, r_d^2 = x_d^2 + y_d^2:
  //   x = x_d (1 + k1 r_d^2),  y = y_d (1 + k1 r_d^2)
  // k1 here is dimensionless (normalised coordinates): Tsai's kappa1 [1/mm^2] times focal^2 [mm^2].
  kTsai,
};

const char* DistortionModelName(DistortionModel model);  // "none", "opencv", "tsai"

struct Intrinsics {
  double fx = 0;  // focal length in pixels along u
  double fy = 0;  // along v
  double cx = 0;  // principal point, pixels
  double cy = 0;
  double skew = 0;
};

struct Distortion {
  DistortionModel model = DistortionModel::kNone;
  double k1 = 0;
  double k2 = 0;
  double p1 = 0;
  double p2 = 0;
  double k3 = 0;
};

// A ray in the world frame: origin the camera centre (metres), direction a unit vector.
struct Ray {
  Eigen::Vector3d origin;
  Eigen::Vector3d direction;
};

struct CameraModel {
  cv::Size image_size;  // pixels
  Intrinsics intrinsics;
  Distortion distortion;
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();  // camera_from_world, orthonormal
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();   // camera_from_world, metres

  // Positive image size and focal lengths, finite numbers, a rotation (orthonormal, det +1, to
  // 1e-6), a distortion model whose unused coefficients are zero.
  bool IsValid(std::string* error) const;

  Eigen::Matrix3d K() const;
  // The camera centre in the world frame: -R^T t (metres).
  Eigen::Vector3d Centre() const;

  // World point (metres) to pixel. Fails for a point on or behind the camera's plane, and (Tsai
  // with k1 < 0) beyond the radius the model can reach. Pixels outside the image are returned.
  Result<Eigen::Vector2d> Project(const Eigen::Vector3d& world) const;

  // Normalised undistorted (x, y) to pixel (NaN where Tsai's model with k1 < 0 cannot reach), and
  // back (for OpenCV's model the inverse iterates to 1e-13).
  Eigen::Vector2d NormalisedToPixel(const Eigen::Vector2d& normalised) const;
  Result<Eigen::Vector2d> PixelToNormalised(const Eigen::Vector2d& pixel) const;

  // Pixel to the ray of world points that project there.
  Result<Ray> BackProject(const Eigen::Vector2d& pixel) const;

  // Pixel to the world point on the horizontal plane Z = plane_z (metres). Fails, saying why,
  // for a pixel on or above the horizon (its ray never meets the plane in front of the camera).
  Result<Eigen::Vector3d> BackProjectToPlane(const Eigen::Vector2d& pixel, double plane_z) const;

  // The height above `foot` (world, metres) of the point on the vertical line through `foot`
  // nearest to the ray of `pixel` (a head above a foot, the top of a pole). Fails when the ray
  // is parallel to the vertical or points away from the line.
  Result<double> HeightAbove(const Eigen::Vector3d& foot, const Eigen::Vector2d& pixel) const;

  // d(X, Y)/d(u, v) of BackProjectToPlane at a pixel (metres per pixel), by central differences
  // of 0.5 px. With pixel noise covariance S (px^2) the ground covariance is J S J^T.
  Result<Eigen::Matrix2d> PlaneJacobian(const Eigen::Vector2d& pixel, double plane_z) const;
};

// Rotations about the world axes (radians), right-handed: Rx(a) = [[1,0,0],[0,c,-s],[0,s,c]].
Eigen::Matrix3d RotationX(double angle);
Eigen::Matrix3d RotationY(double angle);
Eigen::Matrix3d RotationZ(double angle);

// Rodrigues vector (axis times angle, radians) to rotation, and back.
Eigen::Matrix3d RotationFromRodrigues(const Eigen::Vector3d& rvec);
Eigen::Vector3d RodriguesFromRotation(const Eigen::Matrix3d& rotation);

// The angle (degrees) of the rotation that takes a to b.
double RotationAngleDegrees(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b);

// A camera at `centre` (world, metres) looking at `target`, with the world's +Z up in the image
// (the camera's roll is zero). Used by the simulator and the tests. `centre` != `target`, and
// the view direction not vertical.
Eigen::Matrix3d LookAtRotation(const Eigen::Vector3d& centre, const Eigen::Vector3d& target);

}  // namespace campos::engine::calib
