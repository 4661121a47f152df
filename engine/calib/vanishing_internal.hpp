#pragma once

// The parts of the vanishing-point solver (vanishing.cpp) kept in files of their own: the
// numerical core (vanishing_fit.cpp: conditioned coordinates, the fit of one vanishing point to a
// set of segments, the focal length and principal point from two or three points, the joint
// refinement of (f, R)) and the input checks (vanishing_input.cpp). Internal to engine/calib: the
// public interface is vanishing.hpp. Pure functions of their arguments, safe on any thread.

#include <cstdio>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "engine/calib/vanishing.hpp"
#include "engine/status.hpp"

namespace campos::engine::calib::vanishing_internal {

template <typename... Args>
std::string Format(const char* format, Args... args) {
  char buffer[640];
  std::snprintf(buffer, sizeof buffer, format, args...);
  return buffer;
}

// Conditioned coordinates: x_c = (x_px - centre) / scale, centre the image centre
// ((w - 1) / 2, (h - 1) / 2), scale the image diagonal (pixels). In homogeneous form
// x_c = T x_px, T = [1/s, 0, -cx/s; 0, 1/s, -cy/s; 0, 0, 1]; PixelFromConditioned() is T^-1.
struct Conditioning {
  Eigen::Vector2d centre;
  double scale = 1;

  Eigen::Vector2d Apply(const Eigen::Vector2d& px) const { return (px - centre) / scale; }
  Eigen::Matrix3d PixelFromConditioned() const {
    Eigen::Matrix3d m;
    m << scale, 0, centre.x(), 0, scale, centre.y(), 0, 0, 1;
    return m;
  }
};

// A segment in conditioned coordinates.
struct Segment {
  Eigen::Vector2d a;
  Eigen::Vector2d b;
};

inline Eigen::Vector2d First(const LineSegmentPx& s) { return {s[0], s[1]}; }
inline Eigen::Vector2d Second(const LineSegmentPx& s) { return {s[2], s[3]}; }
inline double LengthPx(const LineSegmentPx& s) { return (Second(s) - First(s)).norm(); }

inline Eigen::Vector3d Homogeneous(const Eigen::Vector2d& p) { return {p.x(), p.y(), 1.0}; }

struct VanishingFit {
  Eigen::Vector3d v;  // conditioned homogeneous, unit norm
  // Covariance of the tangent parameters at v (basis TangentBasis(v)) for unit end-point noise:
  // (J^T J)^-1; multiply by sigma^2 (pixels^2).
  Eigen::Matrix2d unit_covariance = Eigen::Matrix2d::Zero();
  double noise_px = 0;  // max(pixel_noise_px, the noise the residuals show)
  double initial_rms_px = 0;
  double rms_px = 0;
  int iterations = 0;
  bool converged = true;
};

// Focal length and principal point in conditioned units.
struct ConditionedIntrinsics {
  double f2 = 0;  // f^2
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();
};

// The camera in conditioned coordinates: K_c = T K = [f_c, 0, c_x; 0, f_c, c_y; 0, 0, 1] with
// f_c = f / s and c = (principal point - image centre) / s. The vanishing point of world axis
// i is K_c R e_i (R camera_from_world).
struct JointModel {
  double f = 1;
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();

  Eigen::Vector3d VanishingPoint(int axis) const {
    const Eigen::Vector3d r = rotation.col(axis);
    return {f * r.x() + centre.x() * r.z(), f * r.y() + centre.y() * r.z(), r.z()};
  }
};

// Levenberg-Marquardt on (f_c, R) with the principal point fixed, over all sets: the maximum
// likelihood focal length and rotation when the vertical lines add constraints.
struct JointFit {
  JointModel model;
  double cost_px2 = 0;
  int iterations = 0;
  bool converged = true;
};

// [w]x: [w]x v = w x v.
Eigen::Matrix3d Skew(const Eigen::Vector3d& w);

// Two unit vectors spanning the plane orthogonal to the unit vector v: the tangent space of the
// sphere |v| = 1 at v, on which the refinement moves v <- normalise(v + B delta).
Eigen::Matrix<double, 3, 2> TangentBasis(const Eigen::Vector3d& v);

// The signed distance (conditioned units) of the end point p from the line through the
// segment's midpoint m and the vanishing point v (homogeneous), and its gradient in v (when
// `gradient` is not null).
double EndPointDistance(const Eigen::Vector2d& m, const Eigen::Vector2d& p,
                        const Eigen::Vector3d& v, Eigen::Vector3d* gradient);

// The vanishing point of one set of conditioned segments; `scale` is the conditioning scale
// (pixels per conditioned unit), so that residuals are in pixels.
Result<VanishingFit> FitVanishingPoint(const std::vector<Segment>& segments, WorldAxis axis,
                                       double scale, const VanishingOptions& options);

// Distance of a conditioned homogeneous point from the image centre, in image diagonals.
double DistanceDiagonals(const Eigen::Vector3d& v);

// Principal point at the (conditioned) image centre: f^2 from two vanishing points of
// orthogonal directions.
ConditionedIntrinsics FromTwo(const Eigen::Vector3d& v1, const Eigen::Vector3d& v2);

// Three finite points: the principal point at the orthocentre of their triangle, and f^2. `ok`
// false for collinear points.
ConditionedIntrinsics FromThree(const Eigen::Vector3d& h1, const Eigen::Vector3d& h2,
                                const Eigen::Vector3d& h3, bool* ok);

// End-point cost (pixels^2) of all sets (x, y and, when given, z) against the model's
// vanishing points.
double JointCost(const std::vector<std::vector<Segment>>& sets, const JointModel& model,
                 double scale);

// J^T J and J^T r of the end-point residuals (pixels) in the parameters (f_c, omega) or, with
// free_centre, (f_c, omega, c_x, c_y), where R <- exp([omega]x) R.
void JointNormalEquations(const std::vector<std::vector<Segment>>& sets, const JointModel& model,
                          double scale, bool free_centre, Eigen::MatrixXd* jtj,
                          Eigen::VectorXd* jtr);

JointFit RefineJointly(const std::vector<std::vector<Segment>>& sets, const JointModel& start,
                       double scale, const VanishingOptions& options);

// Stage 1 of the solver (vanishing_input.cpp): the input's refusals that need no fit (image
// size, segment counts and lengths, the origin, the scale reference).
Status CheckInput(const VanishingInput& input, const VanishingOptions& options);

}  // namespace campos::engine::calib::vanishing_internal
