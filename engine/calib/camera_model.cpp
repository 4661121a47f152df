#include "engine/calib/camera_model.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Geometry>
#include <Eigen/LU>

namespace campos::engine::calib {
namespace {

bool Finite(double v) { return std::isfinite(v); }

// OpenCV's model, forward, with its Jacobian d(x_d, y_d)/d(x, y).
Eigen::Vector2d DistortOpenCv(const Distortion& d, const Eigen::Vector2d& p, Eigen::Matrix2d* j) {
  const double x = p.x();
  const double y = p.y();
  const double r2 = x * x + y * y;
  const double radial = 1 + r2 * (d.k1 + r2 * (d.k2 + r2 * d.k3));
  const double dradial = d.k1 + r2 * (2 * d.k2 + 3 * r2 * d.k3);  // d radial / d r2
  Eigen::Vector2d out(x * radial + 2 * d.p1 * x * y + d.p2 * (r2 + 2 * x * x),
                      y * radial + d.p1 * (r2 + 2 * y * y) + 2 * d.p2 * x * y);
  if (j != nullptr) {
    (*j)(0, 0) = radial + x * dradial * 2 * x + 2 * d.p1 * y + d.p2 * 6 * x;
    (*j)(0, 1) = x * dradial * 2 * y + 2 * d.p1 * x + d.p2 * 2 * y;
    (*j)(1, 0) = y * dradial * 2 * x + d.p1 * 2 * x + 2 * d.p2 * y;
    (*j)(1, 1) = radial + y * dradial * 2 * y + d.p1 * 6 * y + 2 * d.p2 * x;
  }
  return out;
}

// Tsai, forward: the distorted radius r_d solves r_d (1 + k1 r_d^2) = r. For k1 >= 0 the left
// side increases without bound and Newton from r_d = r descends monotonically onto the root; for
// k1 < 0 it peaks at r_d = 1 / sqrt(-3 k1), beyond which no distorted point maps to r, and Newton
// from 0 climbs monotonically onto the root below the peak.
Result<Eigen::Vector2d> DistortTsai(double k1, const Eigen::Vector2d& p) {
  const double r = p.norm();
  if (r == 0 || k1 == 0) return p;
  double rd = r;
  if (k1 < 0) {
    const double peak = 1 / std::sqrt(-3 * k1);
    if (r > peak * (1 + k1 * peak * peak)) {
      return OutOfRange("the point lies beyond the largest radius Tsai's distortion reaches");
    }
    rd = 0;
  }
  for (int i = 0; i < 100; ++i) {
    const double f = rd * (1 + k1 * rd * rd) - r;
    const double step = f / (1 + 3 * k1 * rd * rd);
    rd -= step;
    if (std::abs(step) <= 1e-15 * std::max(1.0, rd)) break;
  }
  return Eigen::Vector2d(p * (rd / r));
}

}  // namespace

const char* DistortionModelName(DistortionModel model) {
  switch (model) {
    case DistortionModel::kNone:
      return "none";
    case DistortionModel::kOpenCv:
      return "opencv";
    case DistortionModel::kTsai:
      return "tsai";
  }
  return "none";
}

bool CameraModel::IsValid(std::string* error) const {
  auto fail = [error](const std::string& why) {
    *error = why;
    return false;
  };
  if (image_size.width <= 0 || image_size.height <= 0) {
    return fail("image size must be positive");
  }
  const Intrinsics& in = intrinsics;
  if (!Finite(in.fx) || !Finite(in.fy) || !(in.fx > 0) || !(in.fy > 0)) {
    return fail("focal lengths fx and fy must be positive numbers of pixels");
  }
  if (!Finite(in.cx) || !Finite(in.cy) || !Finite(in.skew)) {
    return fail("principal point and skew must be finite numbers");
  }
  const Distortion& d = distortion;
  for (double v : {d.k1, d.k2, d.p1, d.p2, d.k3}) {
    if (!Finite(v)) return fail("distortion coefficients must be finite numbers");
  }
  if (d.model == DistortionModel::kNone &&
      (d.k1 != 0 || d.k2 != 0 || d.p1 != 0 || d.p2 != 0 || d.k3 != 0)) {
    return fail("distortion model 'none' takes no coefficients");
  }
  if (d.model == DistortionModel::kTsai && (d.k2 != 0 || d.p1 != 0 || d.p2 != 0 || d.k3 != 0)) {
    return fail("distortion model 'tsai' takes k1 only");
  }
  if (!rotation.allFinite() || !translation.allFinite()) {
    return fail("rotation and translation must be finite numbers");
  }
  if ((rotation * rotation.transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() >
          1e-6 ||
      rotation.determinant() < 0) {
    return fail("rotation must be orthonormal with determinant +1 (to 1e-6)");
  }
  return true;
}

Eigen::Matrix3d CameraModel::K() const {
  Eigen::Matrix3d k;
  k << intrinsics.fx, intrinsics.skew, intrinsics.cx, 0, intrinsics.fy, intrinsics.cy, 0, 0, 1;
  return k;
}

Eigen::Vector3d CameraModel::Centre() const { return -rotation.transpose() * translation; }

Eigen::Vector2d CameraModel::NormalisedToPixel(const Eigen::Vector2d& normalised) const {
  Eigen::Vector2d d = normalised;
  if (distortion.model == DistortionModel::kOpenCv) {
    d = DistortOpenCv(distortion, normalised, nullptr);
  } else if (distortion.model == DistortionModel::kTsai) {
    auto r = DistortTsai(distortion.k1, normalised);
    if (!r.ok()) return {std::nan(""), std::nan("")};
    d = r.value();
  }
  return {intrinsics.fx * d.x() + intrinsics.skew * d.y() + intrinsics.cx,
          intrinsics.fy * d.y() + intrinsics.cy};
}

Result<Eigen::Vector2d> CameraModel::PixelToNormalised(const Eigen::Vector2d& pixel) const {
  if (!pixel.allFinite()) return InvalidArgument("the pixel is not a finite number");
  const double yd = (pixel.y() - intrinsics.cy) / intrinsics.fy;
  const double xd = (pixel.x() - intrinsics.cx - intrinsics.skew * yd) / intrinsics.fx;
  const Eigen::Vector2d distorted(xd, yd);
  switch (distortion.model) {
    case DistortionModel::kNone:
      return distorted;
    case DistortionModel::kTsai:
      // With k1 < 0 the forward model r_d -> r_d (1 + k1 r_d^2) peaks at r_d^2 = -1 / (3 k1) and
      // folds back beyond: such a pixel has no ray that projects to it.
      if (distortion.k1 < 0 && -3 * distortion.k1 * distorted.squaredNorm() >= 1) {
        return OutOfRange(
            "the pixel lies beyond the radius where Tsai's distortion (k1 < 0) "
            "folds back: no ray projects there");
      }
      return Eigen::Vector2d(distorted * (1 + distortion.k1 * distorted.squaredNorm()));
    case DistortionModel::kOpenCv:
      break;
  }
  // Gauss-Newton on Distort(p) = distorted, from p = distorted.
  Eigen::Vector2d p = distorted;
  for (int i = 0; i < 50; ++i) {
    Eigen::Matrix2d j;
    Eigen::Vector2d residual = DistortOpenCv(distortion, p, &j) - distorted;
    if (residual.norm() < 1e-13) return p;
    if (std::abs(j.determinant()) < 1e-12) break;
    p -= j.inverse() * residual;
    if (!p.allFinite()) break;
  }
  if ((DistortOpenCv(distortion, p, nullptr) - distorted).norm() < 1e-9) return p;
  return OutOfRange(
      "the lens distortion cannot be undone at this pixel (outside the region "
      "where the distortion model is invertible)");
}

Result<Eigen::Vector2d> CameraModel::Project(const Eigen::Vector3d& world) const {
  const Eigen::Vector3d c = rotation * world + translation;
  if (!(c.z() > 1e-9)) return OutOfRange("the point is behind the camera");
  const Eigen::Vector2d n(c.x() / c.z(), c.y() / c.z());
  Eigen::Vector2d d = n;
  if (distortion.model == DistortionModel::kOpenCv) {
    d = DistortOpenCv(distortion, n, nullptr);
  } else if (distortion.model == DistortionModel::kTsai) {
    auto r = DistortTsai(distortion.k1, n);
    if (!r.ok()) return r.status();
    d = r.value();
  }
  return Eigen::Vector2d(intrinsics.fx * d.x() + intrinsics.skew * d.y() + intrinsics.cx,
                         intrinsics.fy * d.y() + intrinsics.cy);
}

Result<Ray> CameraModel::BackProject(const Eigen::Vector2d& pixel) const {
  auto n = PixelToNormalised(pixel);
  if (!n.ok()) return n.status();
  Eigen::Vector3d dir = rotation.transpose() * Eigen::Vector3d(n->x(), n->y(), 1.0);
  return Ray{Centre(), dir.normalized()};
}

Result<Eigen::Vector3d> CameraModel::BackProjectToPlane(const Eigen::Vector2d& pixel,
                                                        double plane_z) const {
  auto ray = BackProject(pixel);
  if (!ray.ok()) return ray.status();
  const double dz = ray->direction.z();
  const double s = std::abs(dz) < 1e-12 ? -1 : (plane_z - ray->origin.z()) / dz;
  if (!(s > 0)) {
    return OutOfRange("the pixel is on or above the horizon: its ray never meets the plane Z = " +
                      std::to_string(plane_z) + " m in front of the camera");
  }
  return Eigen::Vector3d(ray->origin + s * ray->direction);
}

Result<double> CameraModel::HeightAbove(const Eigen::Vector3d& foot,
                                        const Eigen::Vector2d& pixel) const {
  auto ray = BackProject(pixel);
  if (!ray.ok()) return ray.status();
  // Closest points of the lines foot + h e_z and o + s d (|d| = 1):
  //   [1, -d_z; d_z, -1] [h; s] = [(o - foot)_z; d . (o - foot)]
  const Eigen::Vector3d w = ray->origin - foot;
  const double dz = ray->direction.z();
  const double det = dz * dz - 1;
  if (std::abs(det) < 1e-12) return OutOfRange("the pixel's ray is vertical: no height follows");
  const double b = ray->direction.dot(w);
  const double s = (w.z() * dz - b) / (-det);
  const double h = w.z() + dz * s;
  if (!(s > 0)) return OutOfRange("the pixel's ray points away from the vertical line");
  return h;
}

Result<Eigen::Matrix2d> CameraModel::PlaneJacobian(const Eigen::Vector2d& pixel,
                                                   double plane_z) const {
  Eigen::Matrix2d j;
  for (int axis = 0; axis < 2; ++axis) {
    Eigen::Vector2d step = Eigen::Vector2d::Zero();
    step(axis) = 0.5;
    auto plus = BackProjectToPlane(pixel + step, plane_z);
    auto minus = BackProjectToPlane(pixel - step, plane_z);
    if (!plus.ok()) return plus.status();
    if (!minus.ok()) return minus.status();
    j.col(axis) = (plus->head<2>() - minus->head<2>()) / 1.0;
  }
  return j;
}

Eigen::Matrix3d RotationX(double a) {
  return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitX()).toRotationMatrix();
}
Eigen::Matrix3d RotationY(double a) {
  return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitY()).toRotationMatrix();
}
Eigen::Matrix3d RotationZ(double a) {
  return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()).toRotationMatrix();
}

Eigen::Matrix3d RotationFromRodrigues(const Eigen::Vector3d& rvec) {
  const double angle = rvec.norm();
  if (angle < 1e-15) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(angle, rvec / angle).toRotationMatrix();
}

Eigen::Vector3d RodriguesFromRotation(const Eigen::Matrix3d& rotation) {
  Eigen::AngleAxisd aa(rotation);
  return aa.axis() * aa.angle();
}

double RotationAngleDegrees(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  // D = B A^T; its angle from atan2(|vee(D - D^T)| / 2, (tr D - 1) / 2), which keeps full
  // precision near 0 (acos of the trace alone loses it below about 1e-6 degrees).
  const Eigen::Matrix3d d = b * a.transpose();
  const Eigen::Vector3d vee(d(2, 1) - d(1, 2), d(0, 2) - d(2, 0), d(1, 0) - d(0, 1));
  return std::atan2(vee.norm() / 2, (d.trace() - 1) / 2) * 180.0 / M_PI;
}

Eigen::Matrix3d LookAtRotation(const Eigen::Vector3d& centre, const Eigen::Vector3d& target) {
  const Eigen::Vector3d z = (target - centre).normalized();
  const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d r;
  r.row(0) = x.transpose();
  r.row(1) = y.transpose();
  r.row(2) = z.transpose();
  return r;
}

}  // namespace campos::engine::calib
