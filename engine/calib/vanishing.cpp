#include "engine/calib/vanishing.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <utility>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <Eigen/LU>
#include <Eigen/SVD>

namespace campos::engine::calib {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kDegPerRad = 180.0 / M_PI;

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

Eigen::Vector2d First(const LineSegmentPx& s) { return {s[0], s[1]}; }
Eigen::Vector2d Second(const LineSegmentPx& s) { return {s[2], s[3]}; }
double LengthPx(const LineSegmentPx& s) { return (Second(s) - First(s)).norm(); }

Eigen::Vector3d Homogeneous(const Eigen::Vector2d& p) { return {p.x(), p.y(), 1.0}; }

// [w]x: [w]x v = w x v.
Eigen::Matrix3d Skew(const Eigen::Vector3d& w) {
  Eigen::Matrix3d m;
  m << 0, -w.z(), w.y(), w.z(), 0, -w.x(), -w.y(), w.x(), 0;
  return m;
}

// Two unit vectors spanning the plane orthogonal to the unit vector v: the tangent space of the
// sphere |v| = 1 at v, on which the refinement moves v <- normalise(v + B delta).
Eigen::Matrix<double, 3, 2> TangentBasis(const Eigen::Vector3d& v) {
  int smallest = 0;
  v.cwiseAbs().minCoeff(&smallest);
  const Eigen::Vector3d b1 = v.cross(Eigen::Vector3d::Unit(smallest)).normalized();
  Eigen::Matrix<double, 3, 2> basis;
  basis.col(0) = b1;
  basis.col(1) = v.cross(b1);
  return basis;
}

// The signed distance (conditioned units) of the end point p from the line through the
// segment's midpoint m and the vanishing point v (homogeneous), and its gradient in v:
//   l = m~ x v,  d = (l . p~) / |l_xy|  with  l . p~ = v . (p~ x m~)
//   dd/dv = (p~ x m~) / |l_xy| - d / |l_xy| * (l_x [m~]x_row0 + l_y [m~]x_row1) / |l_xy|
double EndPointDistance(const Eigen::Vector2d& m, const Eigen::Vector2d& p,
                        const Eigen::Vector3d& v, Eigen::Vector3d* gradient) {
  const Eigen::Vector3d mh = Homogeneous(m);
  const Eigen::Vector3d ph = Homogeneous(p);
  const Eigen::Vector3d l = mh.cross(v);
  const double q = std::hypot(l.x(), l.y());
  if (!(q > 1e-300)) {  // v at the midpoint itself: no line; the segment says nothing
    if (gradient != nullptr) gradient->setZero();
    return 0;
  }
  const Eigen::Vector3d a = ph.cross(mh);
  const double d = a.dot(v) / q;
  if (gradient != nullptr) {
    const Eigen::Matrix3d cross_m = Skew(mh);
    const Eigen::Vector3d dq = (l.x() * cross_m.row(0) + l.y() * cross_m.row(1)).transpose() / q;
    *gradient = a / q - (d / q) * dq;
  }
  return d;
}

// Sum over both end points of every segment of the squared distance, pixels^2.
double EndPointCost(const std::vector<Segment>& segments, const Eigen::Vector3d& v, double scale) {
  double cost = 0;
  for (const Segment& s : segments) {
    const Eigen::Vector2d m = 0.5 * (s.a + s.b);
    for (const Eigen::Vector2d* p : {&s.a, &s.b}) {
      const double d = scale * EndPointDistance(m, *p, v, nullptr);
      cost += d * d;
    }
  }
  return cost;
}

// J^T J and J^T r of the end-point residuals (pixels) in the tangent parameters at v.
void NormalEquations(const std::vector<Segment>& segments, const Eigen::Vector3d& v, double scale,
                     const Eigen::Matrix<double, 3, 2>& basis, Eigen::Matrix2d* jtj,
                     Eigen::Vector2d* jtr) {
  jtj->setZero();
  jtr->setZero();
  for (const Segment& s : segments) {
    const Eigen::Vector2d m = 0.5 * (s.a + s.b);
    for (const Eigen::Vector2d* p : {&s.a, &s.b}) {
      Eigen::Vector3d gradient;
      const double r = scale * EndPointDistance(m, *p, v, &gradient);
      const Eigen::RowVector2d j = scale * gradient.transpose() * basis;
      *jtj += j.transpose() * j;
      *jtr += j.transpose() * r;
    }
  }
}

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

// The vanishing point of one set of segments (see the header): the algebraic estimate, the
// smallest eigenvector of A = sum_i w_i l_i l_i^T with l_i = a~_i x b~_i scaled to |l_xy| = 1
// (so that l_i . v~ is a distance) and w_i = |b_i - a_i|^2 (a line's angle is known to
// sigma / length, so w_i is its inverse variance up to a constant); then Levenberg-Marquardt on
// the end-point distances.
Result<VanishingFit> FitVanishingPoint(const std::vector<Segment>& segments, WorldAxis axis,
                                       double scale, const VanishingOptions& options) {
  Eigen::Matrix3d a = Eigen::Matrix3d::Zero();
  for (const Segment& s : segments) {
    Eigen::Vector3d l = Homogeneous(s.a).cross(Homogeneous(s.b));
    l /= std::hypot(l.x(), l.y());
    a += (s.b - s.a).squaredNorm() * l * l.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(a);
  const Eigen::Vector3d values = eigen.eigenvalues();  // ascending
  // With every segment on one image line A has rank 1 and any point of the line fits.
  if (!(values(1) > 1e-12 * values(2))) {
    return InvalidArgument(Format(
        "the %s segments all lie on one image line, so their vanishing point could be anywhere "
        "on it; draw the %s segments along different parallel lines",
        WorldAxisName(axis), WorldAxisName(axis)));
  }
  VanishingFit fit;
  fit.v = eigen.eigenvectors().col(0).normalized();
  double cost = EndPointCost(segments, fit.v, scale);
  const double ends = 2.0 * static_cast<double>(segments.size());
  fit.initial_rms_px = std::sqrt(cost / ends);

  if (options.refine) {
    fit.converged = false;
    double lambda = 1e-4;  // damping, relative to diag(J^T J)
    for (int it = 0; it < options.max_iterations; ++it) {
      const Eigen::Matrix<double, 3, 2> basis = TangentBasis(fit.v);
      Eigen::Matrix2d jtj;
      Eigen::Vector2d jtr;
      NormalEquations(segments, fit.v, scale, basis, &jtj, &jtr);
      bool improved = false;
      Eigen::Vector3d candidate;
      double candidate_cost = cost;
      Eigen::Vector2d step = Eigen::Vector2d::Zero();
      while (lambda < 1e12) {
        Eigen::Matrix2d h = jtj;
        h.diagonal() *= 1 + lambda;
        h.diagonal().array() += 1e-300;
        step = -h.ldlt().solve(jtr);
        candidate = (fit.v + basis * step).normalized();
        candidate_cost = EndPointCost(segments, candidate, scale);
        if (step.allFinite() && candidate_cost <= cost) {
          improved = true;
          break;
        }
        lambda *= 10;
      }
      if (!improved) {  // no step lowers the cost: at the minimum to rounding
        fit.converged = true;
        break;
      }
      const double decrease = cost - candidate_cost;
      fit.v = candidate;
      cost = candidate_cost;
      ++fit.iterations;
      lambda = std::max(lambda / 10, 1e-12);
      if (decrease <= options.function_tolerance * cost || step.norm() < 1e-15) {
        fit.converged = true;
        break;
      }
    }
  }
  fit.rms_px = std::sqrt(cost / ends);

  // Residual per segment d ~ (n1 - n2) / 2 for perpendicular end-point noise n1, n2 of variance
  // sigma^2, so the cost (both ends) is ~ sigma^2 (N - 2) after fitting 2 parameters, and the
  // covariance of the tangent parameters is sigma^2 (J^T J)^-1 with J over both ends.
  const double n = static_cast<double>(segments.size());
  const double observed = n > 2 ? std::sqrt(cost / (n - 2)) : 0;
  fit.noise_px = std::max(options.pixel_noise_px, observed);
  Eigen::Matrix2d jtj;
  Eigen::Vector2d jtr;
  NormalEquations(segments, fit.v, scale, TangentBasis(fit.v), &jtj, &jtr);
  Eigen::FullPivLU<Eigen::Matrix2d> lu(jtj);
  // Eigen's own default threshold (epsilon times the size), set explicitly: g++ 12 at -O3 warns
  // that the unset one may be read uninitialised when the decomposition is copied.
  lu.setThreshold(2 * std::numeric_limits<double>::epsilon());
  fit.unit_covariance =
      lu.isInvertible() ? Eigen::Matrix2d(lu.inverse()) : Eigen::Matrix2d::Constant(kInf);
  return fit;
}

// Distance of a conditioned homogeneous point from the image centre, in image diagonals.
double DistanceDiagonals(const Eigen::Vector3d& v) {
  const double w = std::abs(v.z());
  return w == 0 ? kInf : v.head<2>().norm() / w;
}

// Focal length and principal point in conditioned units.
struct ConditionedIntrinsics {
  double f2 = 0;  // f^2
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();
};

// Principal point at the (conditioned) origin: the camera-frame directions (v - c, f) of two
// vanishing points of orthogonal directions are orthogonal, so f^2 = -(v_1 - c).(v_2 - c), in
// homogeneous form f^2 = -(v1_xy . v2_xy) / (v1_w v2_w).
ConditionedIntrinsics FromTwo(const Eigen::Vector3d& v1, const Eigen::Vector3d& v2) {
  ConditionedIntrinsics k;
  k.f2 = -v1.head<2>().dot(v2.head<2>()) / (v1.z() * v2.z());
  return k;
}

// Three finite points: the principal point is the orthocentre c of their triangle,
//   (c - v1).(v2 - v3) = 0,  (c - v2).(v1 - v3) = 0,
// and then -(v1 - c).(v2 - c) = -(v1 - c).(v3 - c) = -(v2 - c).(v3 - c) = f^2. `ok` false for
// collinear points.
ConditionedIntrinsics FromThree(const Eigen::Vector3d& h1, const Eigen::Vector3d& h2,
                                const Eigen::Vector3d& h3, bool* ok) {
  const Eigen::Vector2d v1 = h1.head<2>() / h1.z();
  const Eigen::Vector2d v2 = h2.head<2>() / h2.z();
  const Eigen::Vector2d v3 = h3.head<2>() / h3.z();
  Eigen::Matrix2d a;
  a.row(0) = (v2 - v3).transpose();
  a.row(1) = (v1 - v3).transpose();
  const Eigen::Vector2d b(v1.dot(v2 - v3), v2.dot(v1 - v3));
  ConditionedIntrinsics k;
  const double det = a.determinant();
  *ok = std::abs(det) > 1e-12 * (v2 - v3).norm() * (v1 - v3).norm();
  if (!*ok) return k;
  k.centre = a.inverse() * b;
  k.f2 = -(v1 - k.centre).dot(v2 - k.centre);
  return k;
}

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

// End-point cost (pixels^2) of all sets (x, y and, when given, z) against the model's
// vanishing points.
double JointCost(const std::vector<std::vector<Segment>>& sets, const JointModel& model,
                 double scale) {
  double cost = 0;
  for (std::size_t i = 0; i < sets.size(); ++i) {
    cost += EndPointCost(sets[i], model.VanishingPoint(static_cast<int>(i)), scale);
  }
  return cost;
}

// J^T J and J^T r of the end-point residuals (pixels) in the parameters (f_c, omega) or, with
// free_centre, (f_c, omega, c_x, c_y), where R <- exp([omega]x) R. For v_i = K_c r_i:
//   dv/df_c = (r_x, r_y, 0),   dv/domega = -K_c [r_i]x,
//   dv/dc_x = (r_z, 0, 0),     dv/dc_y = (0, r_z, 0).
void JointNormalEquations(const std::vector<std::vector<Segment>>& sets, const JointModel& model,
                          double scale, bool free_centre, Eigen::MatrixXd* jtj,
                          Eigen::VectorXd* jtr) {
  const int n = free_centre ? 6 : 4;
  jtj->setZero(n, n);
  jtr->setZero(n);
  Eigen::Matrix3d k;
  k << model.f, 0, model.centre.x(), 0, model.f, model.centre.y(), 0, 0, 1;
  for (std::size_t i = 0; i < sets.size(); ++i) {
    const Eigen::Vector3d r = model.rotation.col(static_cast<int>(i));
    const Eigen::Vector3d v = model.VanishingPoint(static_cast<int>(i));
    Eigen::Matrix<double, 3, Eigen::Dynamic> dv(3, n);
    dv.col(0) = Eigen::Vector3d(r.x(), r.y(), 0);
    dv.middleCols<3>(1) = -k * Skew(r);
    if (free_centre) {
      dv.col(4) = Eigen::Vector3d(r.z(), 0, 0);
      dv.col(5) = Eigen::Vector3d(0, r.z(), 0);
    }
    for (const Segment& seg : sets[i]) {
      const Eigen::Vector2d m = 0.5 * (seg.a + seg.b);
      for (const Eigen::Vector2d* p : {&seg.a, &seg.b}) {
        Eigen::Vector3d gradient;
        const double residual = scale * EndPointDistance(m, *p, v, &gradient);
        const Eigen::RowVectorXd j = scale * gradient.transpose() * dv;
        *jtj += j.transpose() * j;
        *jtr += j.transpose() * residual;
      }
    }
  }
}

// Levenberg-Marquardt on (f_c, R) with the principal point fixed, over all sets: the maximum
// likelihood focal length and rotation when the vertical lines add constraints.
struct JointFit {
  JointModel model;
  double cost_px2 = 0;
  int iterations = 0;
  bool converged = true;
};

JointFit RefineJointly(const std::vector<std::vector<Segment>>& sets, const JointModel& start,
                       double scale, const VanishingOptions& options) {
  JointFit fit;
  fit.model = start;
  fit.cost_px2 = JointCost(sets, fit.model, scale);
  fit.converged = false;
  double lambda = 1e-4;
  for (int it = 0; it < options.max_iterations; ++it) {
    Eigen::MatrixXd jtj;
    Eigen::VectorXd jtr;
    JointNormalEquations(sets, fit.model, scale, false, &jtj, &jtr);
    bool improved = false;
    JointModel candidate;
    double candidate_cost = fit.cost_px2;
    Eigen::VectorXd step;
    while (lambda < 1e12) {
      Eigen::MatrixXd h = jtj;
      h.diagonal() *= 1 + lambda;
      h.diagonal().array() += 1e-300;
      step = -h.ldlt().solve(jtr);
      candidate = fit.model;
      candidate.f += step(0);
      candidate.rotation = RotationFromRodrigues(step.segment<3>(1)) * fit.model.rotation;
      candidate_cost = JointCost(sets, candidate, scale);
      if (step.allFinite() && candidate.f > 0 && candidate_cost <= fit.cost_px2) {
        improved = true;
        break;
      }
      lambda *= 10;
    }
    if (!improved) {
      fit.converged = true;
      break;
    }
    const double decrease = fit.cost_px2 - candidate_cost;
    fit.model = candidate;
    fit.cost_px2 = candidate_cost;
    ++fit.iterations;
    lambda = std::max(lambda / 10, 1e-12);
    if (decrease <= options.function_tolerance * fit.cost_px2 || step.norm() < 1e-15) {
      fit.converged = true;
      break;
    }
  }
  return fit;
}

// Which way the world line through an image segment's first end, with camera-frame direction d,
// runs in the image: moving the 3D point X along d moves its normalised image point x by
// (d_xy - x d_z) / X_z, X_z > 0; the sign of that against (x2 - x1) is +1 when d follows the
// segment from its first end to its second.
double SegmentSign(const Eigen::Matrix3d& k_inv, const LineSegmentPx& s, const Eigen::Vector3d& d) {
  const Eigen::Vector3d x1 = k_inv * Homogeneous(First(s));
  const Eigen::Vector3d x2 = k_inv * Homogeneous(Second(s));
  const Eigen::Vector2d motion = d.head<2>() - x1.head<2>() / x1.z() * d.z();
  return motion.dot(x2.head<2>() / x2.z() - x1.head<2>() / x1.z()) < 0 ? -1.0 : 1.0;
}

Status ParallelLinesError(WorldAxis axis, double distance_diagonals,
                          const VanishingOptions& options) {
  return InvalidArgument(Format(
      "the %s lines are nearly parallel in the image: their vanishing point is at infinity "
      "(%.3g image diagonals from the centre, more than max_vanishing_point_diagonals = %g), so "
      "the focal length cannot be found; tilt or turn the camera so that both the x and the y "
      "lines converge in the image, or draw lines along other ground directions",
      WorldAxisName(axis), distance_diagonals, options.max_vanishing_point_diagonals));
}

Status CheckSegments(const std::vector<LineSegmentPx>& segments, WorldAxis axis, bool optional,
                     const VanishingOptions& options) {
  const char* name = WorldAxisName(axis);
  if (optional && segments.empty()) return Status::Ok();
  if (segments.size() < 2) {
    return InvalidArgument(Format(
        "%zu %s segment%s given: a vanishing point needs at least 2 segments along the %s axis%s",
        segments.size(), name, segments.size() == 1 ? "" : "s", name,
        optional ? " (or none, to solve from the x and y vanishing points only)" : ""));
  }
  for (std::size_t i = 0; i < segments.size(); ++i) {
    const LineSegmentPx& s = segments[i];
    if (!std::isfinite(s[0]) || !std::isfinite(s[1]) || !std::isfinite(s[2]) ||
        !std::isfinite(s[3])) {
      return InvalidArgument(
          Format("%s segment %zu has a coordinate that is not a finite number", name, i));
    }
    const double length = LengthPx(s);
    if (length < options.min_segment_length_px || length == 0) {
      return InvalidArgument(Format(
          "%s segment %zu has (nearly) zero length (%.3g px, less than min_segment_length_px = "
          "%.3g): its direction is undefined; give two distinct end points",
          name, i, length, options.min_segment_length_px));
    }
  }
  return Status::Ok();
}

std::vector<Segment> ToConditioned(const std::vector<LineSegmentPx>& segments,
                                   const Conditioning& conditioning) {
  std::vector<Segment> out;
  out.reserve(segments.size());
  for (const LineSegmentPx& s : segments) {
    out.push_back({conditioning.Apply(First(s)), conditioning.Apply(Second(s))});
  }
  return out;
}

}  // namespace

const char* WorldAxisName(WorldAxis axis) {
  switch (axis) {
    case WorldAxis::kX:
      return "x";
    case WorldAxis::kY:
      return "y";
    case WorldAxis::kZ:
      return "z";
  }
  return "x";
}

const char* PrincipalPointModeName(PrincipalPointMode mode) {
  switch (mode) {
    case PrincipalPointMode::kImageCentre:
      return "image_centre";
    case PrincipalPointMode::kOrthocentre:
      return "orthocentre";
    case PrincipalPointMode::kOrthocentreIfSignificant:
      return "orthocentre_if_significant";
  }
  return "orthocentre";
}

bool VanishingOptions::IsValid(std::string* error) const {
  auto fail = [error](const char* why) {
    *error = why;
    return false;
  };
  if (max_iterations < 1) return fail("max_iterations must be at least 1");
  if (!(function_tolerance > 0) || !std::isfinite(function_tolerance)) {
    return fail("function_tolerance must be a positive number");
  }
  if (!(min_segment_length_px >= 0) || !std::isfinite(min_segment_length_px)) {
    return fail("min_segment_length_px must be a number of pixels >= 0");
  }
  if (!(short_segment_length_px >= min_segment_length_px) ||
      !std::isfinite(short_segment_length_px)) {
    return fail("short_segment_length_px must be a number of pixels >= min_segment_length_px");
  }
  if (recommended_segments < 2) return fail("recommended_segments must be at least 2");
  if (!(pixel_noise_px > 0) || !std::isfinite(pixel_noise_px)) {
    return fail("pixel_noise_px must be a positive number of pixels");
  }
  if (!(max_residual_px > 0) || !std::isfinite(max_residual_px)) {
    return fail("max_residual_px must be a positive number of pixels");
  }
  if (!(far_vanishing_point_diagonals > 0) || !std::isfinite(far_vanishing_point_diagonals)) {
    return fail("far_vanishing_point_diagonals must be a positive number");
  }
  if (!(max_vanishing_point_diagonals >= far_vanishing_point_diagonals) ||
      !std::isfinite(max_vanishing_point_diagonals)) {
    return fail("max_vanishing_point_diagonals must be a number >= far_vanishing_point_diagonals");
  }
  if (principal_point != PrincipalPointMode::kImageCentre &&
      principal_point != PrincipalPointMode::kOrthocentre &&
      principal_point != PrincipalPointMode::kOrthocentreIfSignificant) {
    return fail("principal_point must be one of the PrincipalPointMode values");
  }
  if (!(principal_point_test_chi2 > 0) || !std::isfinite(principal_point_test_chi2)) {
    return fail("principal_point_test_chi2 must be a positive number");
  }
  if (!(max_principal_point_offset > 0 && max_principal_point_offset <= 0.5)) {
    return fail("max_principal_point_offset must be in (0, 0.5]");
  }
  if (!(warn_focal_uncertainty > 0) || !std::isfinite(warn_focal_uncertainty)) {
    return fail("warn_focal_uncertainty must be a positive number");
  }
  if (!(confidence_angle_deg > 0) || !std::isfinite(confidence_angle_deg)) {
    return fail("confidence_angle_deg must be a positive number of degrees");
  }
  if (quality_grid_columns < 1) return fail("quality_grid_columns must be at least 1");
  return true;
}

Result<VanishingSolution> SolveFromVanishingPoints(const VanishingInput& input,
                                                   const VanishingOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) return InvalidArgument("invalid vanishing options: " + error);

  // --- The input.
  const cv::Size size = input.image_size;
  if (size.width <= 0 || size.height <= 0) {
    return InvalidArgument("the image size must be positive");
  }
  for (auto [segments, axis] :
       {std::pair{&input.x_segments, WorldAxis::kX}, std::pair{&input.y_segments, WorldAxis::kY},
        std::pair{&input.z_segments, WorldAxis::kZ}}) {
    Status status = CheckSegments(*segments, axis, axis == WorldAxis::kZ, options);
    if (!status.ok()) return status;
  }
  if (!input.origin_px.allFinite()) {
    return InvalidArgument("the world origin's pixel is not a finite number");
  }
  const ReferenceSegment& ref = input.reference;
  if (input.scale == ScaleReferenceKind::kSegment) {
    if (!(ref.length_m > 0) || !std::isfinite(ref.length_m)) {
      return InvalidArgument("the reference segment's length must be a positive number of metres");
    }
    for (double c : ref.segment_px) {
      if (!std::isfinite(c)) {
        return InvalidArgument(
            "the reference segment has a coordinate that is not a finite number");
      }
    }
    if (LengthPx(ref.segment_px) < options.min_segment_length_px || LengthPx(ref.segment_px) == 0) {
      return InvalidArgument(
          "the reference segment has (nearly) zero length in the image: give two distinct end "
          "points");
    }
  } else if (!(input.camera_height_m > 0) || !std::isfinite(input.camera_height_m)) {
    return InvalidArgument("the camera height must be a positive number of metres");
  }

  VanishingSolution solution;
  SolverSummary& summary = solution.summary;
  std::vector<std::string>& warnings = summary.warnings;

  Conditioning conditioning;
  conditioning.centre = Eigen::Vector2d((size.width - 1) / 2.0, (size.height - 1) / 2.0);
  conditioning.scale =
      std::hypot(static_cast<double>(size.width), static_cast<double>(size.height));
  const double s = conditioning.scale;
  const Eigen::Matrix3d pixel_from_conditioned = conditioning.PixelFromConditioned();

  // --- The vanishing points.
  const bool three = !input.z_segments.empty();
  struct Set {
    WorldAxis axis;
    const std::vector<LineSegmentPx>* segments;
  };
  std::vector<Set> sets = {{WorldAxis::kX, &input.x_segments}, {WorldAxis::kY, &input.y_segments}};
  if (three) sets.push_back({WorldAxis::kZ, &input.z_segments});

  std::vector<VanishingFit> fits;
  std::vector<std::vector<Segment>> conditioned_sets;
  double initial_cost = 0;
  double end_points = 0;
  bool converged = true;
  for (const Set& set : sets) {
    const char* name = WorldAxisName(set.axis);
    conditioned_sets.push_back(ToConditioned(*set.segments, conditioning));
    auto fit = FitVanishingPoint(conditioned_sets.back(), set.axis, s, options);
    if (!fit.ok()) return fit.status();
    const VanishingFit& f = fit.value();
    const int count = static_cast<int>(set.segments->size());
    initial_cost += f.initial_rms_px * f.initial_rms_px * 2 * count;
    end_points += 2 * count;
    summary.iterations += f.iterations;
    converged = converged && f.converged;

    VanishingPoint vp;
    vp.axis = set.axis;
    vp.segments = count;
    vp.homogeneous = (pixel_from_conditioned * f.v).normalized();
    if (vp.homogeneous.z() < 0) vp.homogeneous = -vp.homogeneous;
    vp.finite = vp.homogeneous.z() != 0;
    vp.pixel = vp.finite ? Eigen::Vector2d(vp.homogeneous.head<2>() / vp.homogeneous.z())
                         : Eigen::Vector2d(kNaN, kNaN);
    vp.distance_diagonals = DistanceDiagonals(f.v);
    vp.near_infinity = vp.distance_diagonals > options.far_vanishing_point_diagonals;
    vp.rms_residual_px = f.rms_px;
    vp.iterations = f.iterations;

    // Two points need both ground points finite; with three, a pair with the vertical one
    // can stand in (below).
    if (!three && set.axis != WorldAxis::kZ &&
        !(vp.distance_diagonals <= options.max_vanishing_point_diagonals)) {
      return ParallelLinesError(set.axis, vp.distance_diagonals, options);
    }
    if (count < options.recommended_segments) {
      warnings.push_back(Format(
          "only %d %s segments: with 2 the vanishing point fits them exactly and nothing checks "
          "it; %d or more are recommended",
          count, name, options.recommended_segments));
    }
    for (int i = 0; i < count; ++i) {
      const double length = LengthPx((*set.segments)[static_cast<std::size_t>(i)]);
      if (length < options.short_segment_length_px) {
        warnings.push_back(
            Format("%s segment %d is short (%.1f px, less than %.0f px): its direction, and the "
                   "vanishing point, are poorly defined; draw longer segments",
                   name, i, length, options.short_segment_length_px));
      }
    }
    if (vp.rms_residual_px > options.max_residual_px) {
      warnings.push_back(Format(
          "the %s segments do not meet well in one point: RMS residual %.2f px (more than %.2f "
          "px); a segment may not be parallel to the others or may belong to another axis",
          name, vp.rms_residual_px, options.max_residual_px));
    }
    if (vp.near_infinity) {
      warnings.push_back(Format(
          "the %s vanishing point is near infinity (%.1f image diagonals from the centre): the "
          "%s lines are nearly parallel in the image, which makes %s poorly defined",
          name, vp.distance_diagonals, name,
          set.axis == WorldAxis::kZ ? "the principal point" : "the focal length"));
    }
    fits.push_back(f);
    solution.vanishing_points.push_back(vp);
  }
  summary.initial_rms_px = std::sqrt(initial_cost / end_points);

  // --- Focal length, principal point and rotation. Candidates: the principal point at the
  // image centre (f from v_x, v_y; with three points then (f, R) fitted jointly to all segments),
  // and with three points the orthocentre. Each gives R by the sign rule.
  const Eigen::Vector3d& vx = fits[0].v;
  const Eigen::Vector3d& vy = fits[1].v;
  const Eigen::Vector3d origin_px_h = Homogeneous(input.origin_px);

  // R's columns are the world axes in the camera frame, the directions K^-1 v_i (any sign).
  // The sign rule: X follows the first x segment; the camera centre is C = -R^T t with
  // t = lambda o, o = K^-1 [u_o, v_o, 1]^T, lambda > 0, so C_z = -lambda (R e_z) . o and the
  // camera is above the ground when Z's column points against the ray of the world origin;
  // Y = Z x X. Then the nearest rotation in the Frobenius norm: U V^T, the last singular
  // direction flipped if that makes det -1 (already orthogonal when f and the principal point
  // come from the same points; not when the image centre is used with three points).
  const Eigen::Matrix3d conditioned_from_pixel = pixel_from_conditioned.inverse();
  auto rotation_for = [&](const JointModel& k) -> Result<Eigen::Matrix3d> {
    // K = T^-1 K_c, so K^-1 = K_c^-1 T and the camera frame from conditioned is K_c^-1.
    const Eigen::Matrix3d camera_from_conditioned_k =
        (Eigen::Matrix3d() << k.f, 0, k.centre.x(), 0, k.f, k.centre.y(), 0, 0, 1)
            .finished()
            .inverse();
    const Eigen::Matrix3d camera_from_pixel = camera_from_conditioned_k * conditioned_from_pixel;
    auto direction = [&](const Eigen::Vector3d& v) -> Eigen::Vector3d {
      return (camera_from_conditioned_k * v).normalized();
    };
    Eigen::Vector3d rx = direction(vx);
    rx *= SegmentSign(camera_from_pixel, input.x_segments.front(), rx);
    const Eigen::Vector3d ry_any = direction(vy);
    Eigen::Vector3d rz = three ? direction(fits[2].v) : Eigen::Vector3d(rx.cross(ry_any));
    const double origin_up = rz.dot((camera_from_pixel * origin_px_h).normalized());
    if (!(std::abs(origin_up) > 1e-9)) {
      return InvalidArgument(
          "the world origin's pixel lies on the horizon of the solved camera, so the origin "
          "cannot be a ground point in front of it; mark the origin on the ground below the "
          "horizon");
    }
    if (origin_up > 0) rz = -rz;
    Eigen::Vector3d ry = ry_any;
    if (rz.cross(rx).dot(ry) < 0) ry = -ry;
    Eigen::Matrix3d m;
    m.col(0) = rx;
    m.col(1) = ry;
    m.col(2) = rz;
    Eigen::JacobiSVD<Eigen::Matrix3d> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
    Eigen::Matrix3d u = svd.matrixU();
    if ((u * svd.matrixV().transpose()).determinant() < 0) u.col(2) = -u.col(2);
    return Eigen::Matrix3d(u * svd.matrixV().transpose());
  };

  struct Candidate {
    bool ok = false;
    Status failure;
    JointModel model;
    double cost_px2 = 0;  // end points against the model's vanishing points
    int iterations = 0;
    bool converged = true;
  };

  // The principal point at the centre: f^2 = -(v_i . v_j) / (w_i w_j) from the x and y points
  // or, with three, from whichever usable pair (both points within max_vanishing_point_diagonals,
  // f^2 > 0) explains all segments best; then (f, R) jointly over all segments.
  Candidate centred;
  {
    std::vector<std::pair<int, int>> pairs = {{0, 1}};
    if (three) {
      pairs.push_back({0, 2});
      pairs.push_back({1, 2});
    }
    Status failure;
    for (auto [i, j] : pairs) {
      const VanishingPoint& pi = solution.vanishing_points[static_cast<std::size_t>(i)];
      const VanishingPoint& pj = solution.vanishing_points[static_cast<std::size_t>(j)];
      if (!(pi.distance_diagonals <= options.max_vanishing_point_diagonals) ||
          !(pj.distance_diagonals <= options.max_vanishing_point_diagonals)) {
        const VanishingPoint& far = pi.distance_diagonals > pj.distance_diagonals ? pi : pj;
        if (failure.ok() && far.axis != WorldAxis::kZ) {
          failure = ParallelLinesError(far.axis, far.distance_diagonals, options);
        }
        continue;
      }
      const ConditionedIntrinsics k =
          FromTwo(fits[static_cast<std::size_t>(i)].v, fits[static_cast<std::size_t>(j)].v);
      if (!(k.f2 > 0)) {
        if (failure.ok()) {
          failure = InvalidArgument(Format(
              "the %s and %s vanishing points give f^2 = -(v_%s - c).(v_%s - c) = %.4g px^2 <= 0 "
              "with c the image centre, so no focal length fits: the %s and %s lines are not "
              "orthogonal in the world (or some are mislabelled), or the principal point is far "
              "from the image centre",
              WorldAxisName(pi.axis), WorldAxisName(pj.axis), WorldAxisName(pi.axis),
              WorldAxisName(pj.axis), k.f2 * s * s, WorldAxisName(pi.axis),
              WorldAxisName(pj.axis)));
        }
        continue;
      }
      JointModel model;
      model.f = std::sqrt(k.f2);
      auto rotation = rotation_for(model);
      if (!rotation.ok()) {
        if (failure.ok()) failure = rotation.status();
        continue;
      }
      model.rotation = rotation.value();
      const double cost = JointCost(conditioned_sets, model, s);
      if (!centred.ok || cost < centred.cost_px2) {
        centred.ok = true;
        centred.model = model;
        centred.cost_px2 = cost;
      }
    }
    if (!centred.ok) {
      centred.failure = failure;
    } else if (three && options.refine) {
      const JointFit joint = RefineJointly(conditioned_sets, centred.model, s, options);
      centred.model = joint.model;
      centred.cost_px2 = joint.cost_px2;
      centred.iterations = joint.iterations;
      centred.converged = joint.converged;
    }
  }

  Candidate orthocentred;
  if (three && options.principal_point != PrincipalPointMode::kImageCentre) {
    bool ok = false;
    const ConditionedIntrinsics k = FromThree(vx, vy, fits[2].v, &ok);
    const Eigen::Vector2d offset_px = k.centre * s;
    if (solution.vanishing_points[2].near_infinity) {
      warnings.push_back(
          "the vertical lines are nearly parallel in the image (the camera looks almost "
          "horizontally): their vanishing point is near infinity, so it cannot place the "
          "principal point; the image centre is used");
    } else if (solution.vanishing_points[0].near_infinity ||
               solution.vanishing_points[1].near_infinity) {
      warnings.push_back(
          Format("the %s vanishing point is near infinity, so the orthocentre of the three is "
                 "unreliable; the image centre is used",
                 solution.vanishing_points[0].near_infinity ? "x" : "y"));
    } else if (!ok || !(k.f2 > 0)) {
      warnings.push_back(
          "the three vanishing points do not form an acute triangle, as three orthogonal "
          "directions must: the principal point cannot be their orthocentre; the image centre "
          "is used (check that the vertical segments are vertical)");
    } else if (std::abs(offset_px.x()) > options.max_principal_point_offset * size.width ||
               std::abs(offset_px.y()) > options.max_principal_point_offset * size.height) {
      warnings.push_back(Format(
          "the orthocentre of the vanishing points lies far from the image centre (%.0f, %.0f "
          "px off; allowed %.0f %% of the width and height): the principal point is unreliable "
          "there, so the image centre is used",
          offset_px.x(), offset_px.y(), 100 * options.max_principal_point_offset));
    } else {
      orthocentred.model.f = std::sqrt(k.f2);
      orthocentred.model.centre = k.centre;
      auto rotation = rotation_for(orthocentred.model);
      if (rotation.ok()) {
        orthocentred.ok = true;
        orthocentred.model.rotation = rotation.value();
        orthocentred.cost_px2 = JointCost(conditioned_sets, orthocentred.model, s);
      } else {
        orthocentred.failure = rotation.status();
      }
    }
  }

  // The likelihood ratio of fixing the principal point: the cost difference over the noise
  // variance, chi-square with 2 degrees of freedom when the principal point is at the centre.
  // The free model has 6 parameters for the 2 N end-point residuals of N segments (N - 6 dof).
  bool orthocentre = false;
  std::string centre_text;
  if (orthocentred.ok) {
    if (options.principal_point == PrincipalPointMode::kOrthocentre || !centred.ok) {
      orthocentre = true;
    } else {
      const double dof = end_points / 2 - 6;
      const double variance = std::max(options.pixel_noise_px * options.pixel_noise_px,
                                       dof > 0 ? orthocentred.cost_px2 / dof : 0.0);
      const double ratio = (centred.cost_px2 - orthocentred.cost_px2) / variance;
      orthocentre = ratio > options.principal_point_test_chi2;
      centre_text = Format(" (centre test %.3g %s %.3g)", ratio,
                           orthocentre ? ">" : "<=", options.principal_point_test_chi2);
    }
  }
  if (!orthocentre && !centred.ok) return centred.failure;
  const Candidate& chosen = orthocentre ? orthocentred : centred;
  solution.principal_point_estimated = orthocentre;
  summary.iterations += chosen.iterations;
  converged = converged && chosen.converged;
  summary.termination = converged ? Termination::kConvergence : Termination::kNoConvergence;
  summary.final_rms_px = std::sqrt(chosen.cost_px2 / end_points);

  const double focal_px = chosen.model.f * s;
  CameraModel camera;
  camera.image_size = size;
  camera.intrinsics.fx = focal_px;
  camera.intrinsics.fy = focal_px;
  camera.intrinsics.cx = conditioning.centre.x() + s * chosen.model.centre.x();
  camera.intrinsics.cy = conditioning.centre.y() + s * chosen.model.centre.y();
  camera.intrinsics.skew = 0;
  camera.rotation = chosen.model.rotation;
  const Eigen::Matrix3d k_inv = camera.K().inverse();
  const Eigen::Matrix3d camera_from_conditioned = k_inv * pixel_from_conditioned;

  const Eigen::Vector3d origin_ray = k_inv * origin_px_h;
  if (!(camera.rotation.col(2).dot(origin_ray) < 0)) {
    return InvalidArgument(
        "the world origin's pixel lies on or above the horizon of the solved camera, so the "
        "origin cannot be a ground point in front of it; mark the origin on the ground below the "
        "horizon");
  }
  if (SegmentSign(k_inv, input.y_segments.front(), camera.rotation.col(1)) < 0) {
    warnings.push_back(
        "the first y segment points along -Y: Y = Z x X follows from the first x segment and "
        "the up direction, so the y segments' own direction is not used; reverse them (or the x "
        "segments) if you meant the other way");
  }
  // Row 1 of R is the image's down direction in the world frame.
  if (camera.rotation(1, 2) > 1e-6) {
    warnings.push_back(
        "the solved camera is upside down (the world's up points down the image): check that "
        "the world origin is marked on the ground below the horizon");
  }

  // --- Translation: t = lambda o. Measure with lambda = 1 and rescale: every world length
  // (and the camera centre) is proportional to lambda.
  camera.translation = origin_ray;
  double lambda = 0;
  std::string scale_text;
  if (input.scale == ScaleReferenceKind::kSegment) {
    const Eigen::Vector2d a = First(ref.segment_px);
    const Eigen::Vector2d b = Second(ref.segment_px);
    auto ground_a = camera.BackProjectToPlane(a, 0);
    if (!ground_a.ok()) {
      return InvalidArgument(Format(
          "the reference segment's first end (%.1f, %.1f) is on or above the horizon of the "
          "solved camera, so it cannot be on the ground; mark the reference on the ground below "
          "the horizon",
          a.x(), a.y()));
    }
    if (ref.axis == WorldAxis::kZ) {
      auto height = camera.HeightAbove(ground_a.value(), b);
      if (!height.ok() || !(height.value() > 0)) {
        return InvalidArgument(Format(
            "the vertical reference's second end (%.1f, %.1f) is not above its first end in the "
            "solved camera: for axis z the first end must be on the ground and the second "
            "straight above it",
            b.x(), b.y()));
      }
      lambda = ref.length_m / height.value();
    } else {
      auto ground_b = camera.BackProjectToPlane(b, 0);
      if (!ground_b.ok()) {
        return InvalidArgument(Format(
            "the reference segment's second end (%.1f, %.1f) is on or above the horizon of the "
            "solved camera, so it cannot be on the ground; mark the reference on the ground below "
            "the horizon",
            b.x(), b.y()));
      }
      const double length = (ground_b.value() - ground_a.value()).norm();
      if (!(length > 0)) {
        return InvalidArgument("the reference segment has zero length on the ground");
      }
      lambda = ref.length_m / length;
    }
    // The axis is not needed for the length; it is checked against its vanishing point.
    const auto index = static_cast<std::size_t>(ref.axis);
    if (index < fits.size()) {
      const Segment c{conditioning.Apply(a), conditioning.Apply(b)};
      const double off_px =
          std::abs(s * EndPointDistance(0.5 * (c.a + c.b), c.a, fits[index].v, nullptr));
      if (off_px > options.max_residual_px) {
        warnings.push_back(Format(
            "the reference segment does not run towards the %s vanishing point (its ends are "
            "%.1f px off the line from its midpoint): check its axis",
            WorldAxisName(ref.axis), off_px));
      }
    }
    scale_text = Format("a %g m %s segment", ref.length_m, WorldAxisName(ref.axis));
  } else {
    lambda = input.camera_height_m / camera.Centre().z();
    scale_text = Format("a camera height of %g m", input.camera_height_m);
  }
  camera.translation = lambda * origin_ray;

  solution.calibration.camera = camera;
  solution.calibration.ground_z_m = 0;
  solution.calibration.source = "vanishing";
  if (!solution.calibration.IsValid(&error)) {
    return Internal("the vanishing-point solver built an invalid camera: " + error);
  }

  // --- Uncertainties, first order: covariance noise^2 (J^T J)^-1 of the chosen model's
  // parameters, J the end-point residuals' Jacobian (JointNormalEquations), noise the larger of
  // pixel_noise_px and what the residuals show. Two points: 4 parameters for 4 constraints,
  // the same as propagating the vanishing points' covariances.
  {
    const int parameters = orthocentre ? 6 : 4;
    Eigen::MatrixXd jtj;
    Eigen::VectorXd jtr;
    JointNormalEquations(conditioned_sets, chosen.model, s, orthocentre, &jtj, &jtr);
    const double dof = end_points / 2 - parameters;
    const double noise =
        std::max(options.pixel_noise_px, dof > 0 ? std::sqrt(chosen.cost_px2 / dof) : 0.0);
    Eigen::FullPivLU<Eigen::MatrixXd> lu(jtj);
    if (lu.isInvertible()) {
      const Eigen::MatrixXd covariance = noise * noise * lu.inverse();
      solution.focal_sigma_px = s * std::sqrt(std::max(covariance(0, 0), 0.0));
      if (orthocentre) {
        solution.principal_point_sigma_px =
            s * Eigen::Vector2d(std::sqrt(std::max(covariance(4, 4), 0.0)),
                                std::sqrt(std::max(covariance(5, 5), 0.0)));
      }
    } else {
      solution.focal_sigma_px = kInf;
    }
    if (!(solution.focal_sigma_px <= options.warn_focal_uncertainty * focal_px)) {
      warnings.push_back(Format(
          "weak configuration: the focal length is uncertain to about %.1f %% (1 sigma for %.2g "
          "px of end-point noise); longer segments spread over the image, and x and y directions "
          "oblique to the view, help",
          100 * solution.focal_sigma_px / focal_px, noise));
    }
  }

  // Direction uncertainty: u = K^-1 T^-1 v, d = u / |u|, dd/ddelta = (I - d d^T) / |u| K^-1 T^-1 B.
  for (std::size_t i = 0; i < fits.size(); ++i) {
    const VanishingFit& f = fits[i];
    const Eigen::Vector3d u_dir = camera_from_conditioned * f.v;
    const Eigen::Vector3d d = u_dir.normalized();
    const Eigen::Matrix<double, 3, 2> g = (Eigen::Matrix3d::Identity() - d * d.transpose()) /
                                          u_dir.norm() * camera_from_conditioned *
                                          TangentBasis(f.v);
    const double variance = (g * f.unit_covariance * g.transpose()).trace();
    VanishingPoint& vp = solution.vanishing_points[i];
    vp.direction_sigma_deg = f.noise_px * std::sqrt(std::max(variance, 0.0)) * kDegPerRad;
    const double ratio = vp.direction_sigma_deg / options.confidence_angle_deg;
    vp.confidence = std::isfinite(ratio) ? 1 / (1 + ratio * ratio) : 0;
  }

  // --- Quality report.
  std::vector<Correspondence> points = {{input.origin_px, Eigen::Vector3d::Zero(), "origin"}};
  std::vector<KnownSegment> known;
  if (input.scale == ScaleReferenceKind::kSegment) {
    known.push_back({First(ref.segment_px), Second(ref.segment_px), ref.length_m,
                     ref.axis == WorldAxis::kZ, "reference"});
  }
  solution.quality =
      Assess(solution.calibration, points, known, nullptr, options.quality_grid_columns);

  summary.message = Format(
      "vanishing points (%s): f = %.1f px, principal point %s%s (%.1f, %.1f) px, scale from %s; "
      "refinement %s after %d iterations, end-point RMS %.3g px",
      three ? "x, y, z" : "x, y", focal_px,
      orthocentre ? "at the orthocentre" : "at the image centre", centre_text.c_str(),
      camera.intrinsics.cx, camera.intrinsics.cy, scale_text.c_str(),
      !options.refine ? "off" : (converged ? "converged" : "stopped at max_iterations"),
      summary.iterations, summary.final_rms_px);
  return solution;
}

}  // namespace campos::engine::calib
