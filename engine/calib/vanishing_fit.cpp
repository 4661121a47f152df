#include "engine/calib/vanishing_internal.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Eigenvalues>
#include <Eigen/LU>

#include "engine/calib/camera_model.hpp"

namespace campos::engine::calib::vanishing_internal {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

}  // namespace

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

namespace {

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

}  // namespace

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

}  // namespace campos::engine::calib::vanishing_internal
