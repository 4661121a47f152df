#include "engine/calib/vanishing.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <Eigen/SVD>

#include "engine/calib/vanishing_internal.hpp"

// SolveFromVanishingPoints runs in six stages: the input (vanishing_input.cpp), then, one or two
// functions each below, the vanishing points, the focal length / principal point / rotation
// candidates, the translation, the uncertainties and the quality report. The numerical fits are
// in vanishing_fit.cpp. The stages stay in this one file (some 650 lines, over the usual 600)
// so that the solver reads in order, top to bottom.

namespace campos::engine::calib {
namespace {

using vanishing_internal::CheckInput;
using vanishing_internal::ConditionedIntrinsics;
using vanishing_internal::Conditioning;
using vanishing_internal::DistanceDiagonals;
using vanishing_internal::EndPointDistance;
using vanishing_internal::First;
using vanishing_internal::FitVanishingPoint;
using vanishing_internal::Format;
using vanishing_internal::FromThree;
using vanishing_internal::FromTwo;
using vanishing_internal::Homogeneous;
using vanishing_internal::JointCost;
using vanishing_internal::JointFit;
using vanishing_internal::JointModel;
using vanishing_internal::JointNormalEquations;
using vanishing_internal::LengthPx;
using vanishing_internal::RefineJointly;
using vanishing_internal::Second;
using vanishing_internal::Segment;
using vanishing_internal::TangentBasis;
using vanishing_internal::VanishingFit;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kDegPerRad = 180.0 / M_PI;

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

std::vector<Segment> ToConditioned(const std::vector<LineSegmentPx>& segments,
                                   const Conditioning& conditioning) {
  std::vector<Segment> out;
  out.reserve(segments.size());
  for (const LineSegmentPx& s : segments) {
    out.push_back({conditioning.Apply(First(s)), conditioning.Apply(Second(s))});
  }
  return out;
}

// --- Stage 2: the vanishing points. One fit per set (x, y and, when given, z), in conditioned
// coordinates, kept for the later stages; the public VanishingPoint of each goes to the solution.
struct FittedSets {
  std::vector<VanishingFit> fits;
  std::vector<std::vector<Segment>> conditioned_sets;
  double initial_cost = 0;  // pixels^2, over all end points
  double end_points = 0;
  bool converged = true;
};

// The warnings one set's fit earns: few segments, short segments, a poor meeting point, a point
// near infinity.
void WarnAboutSet(const VanishingPoint& vp, const std::vector<LineSegmentPx>& segments,
                  const VanishingOptions& options, std::vector<std::string>* warnings) {
  const char* name = WorldAxisName(vp.axis);
  const int count = vp.segments;
  if (count < options.recommended_segments) {
    warnings->push_back(Format(
        "only %d %s segments: with 2 the vanishing point fits them exactly and nothing checks "
        "it; %d or more are recommended",
        count, name, options.recommended_segments));
  }
  for (int i = 0; i < count; ++i) {
    const double length = LengthPx(segments[static_cast<std::size_t>(i)]);
    if (length < options.short_segment_length_px) {
      warnings->push_back(
          Format("%s segment %d is short (%.1f px, less than %.0f px): its direction, and the "
                 "vanishing point, are poorly defined; draw longer segments",
                 name, i, length, options.short_segment_length_px));
    }
  }
  if (vp.rms_residual_px > options.max_residual_px) {
    warnings->push_back(Format(
        "the %s segments do not meet well in one point: RMS residual %.2f px (more than %.2f "
        "px); a segment may not be parallel to the others or may belong to another axis",
        name, vp.rms_residual_px, options.max_residual_px));
  }
  if (vp.near_infinity) {
    warnings->push_back(Format(
        "the %s vanishing point is near infinity (%.1f image diagonals from the centre): the "
        "%s lines are nearly parallel in the image, which makes %s poorly defined",
        name, vp.distance_diagonals, name,
        vp.axis == WorldAxis::kZ ? "the principal point" : "the focal length"));
  }
}

Result<FittedSets> FitVanishingPoints(const VanishingInput& input, const Conditioning& conditioning,
                                      const VanishingOptions& options,
                                      VanishingSolution* solution) {
  const bool three = !input.z_segments.empty();
  struct Set {
    WorldAxis axis;
    const std::vector<LineSegmentPx>* segments;
  };
  std::vector<Set> sets = {{WorldAxis::kX, &input.x_segments}, {WorldAxis::kY, &input.y_segments}};
  if (three) sets.push_back({WorldAxis::kZ, &input.z_segments});

  const double s = conditioning.scale;
  const Eigen::Matrix3d pixel_from_conditioned = conditioning.PixelFromConditioned();
  FittedSets out;
  for (const Set& set : sets) {
    out.conditioned_sets.push_back(ToConditioned(*set.segments, conditioning));
    auto fit = FitVanishingPoint(out.conditioned_sets.back(), set.axis, s, options);
    if (!fit.ok()) return fit.status();
    const VanishingFit& f = fit.value();
    const int count = static_cast<int>(set.segments->size());
    out.initial_cost += f.initial_rms_px * f.initial_rms_px * 2 * count;
    out.end_points += 2 * count;
    solution->summary.iterations += f.iterations;
    out.converged = out.converged && f.converged;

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
    WarnAboutSet(vp, *set.segments, options, &solution->summary.warnings);
    out.fits.push_back(f);
    solution->vanishing_points.push_back(vp);
  }
  return out;
}

// --- Stage 3: focal length, principal point and rotation. Candidates: the principal point at
// the image centre (f from v_x, v_y; with three points then (f, R) fitted jointly to all
// segments), and with three points the orthocentre. Each gives R by the sign rule.
//
// R's columns are the world axes in the camera frame, the directions K^-1 v_i (any sign).
// The sign rule: X follows the first x segment; the camera centre is C = -R^T t with
// t = lambda o, o = K^-1 [u_o, v_o, 1]^T, lambda > 0, so C_z = -lambda (R e_z) . o and the
// camera is above the ground when Z's column points against the ray of the world origin;
// Y = Z x X. Then the nearest rotation in the Frobenius norm: U V^T, the last singular
// direction flipped if that makes det -1 (already orthogonal when f and the principal point
// come from the same points; not when the image centre is used with three points).
class RotationRule {
 public:
  RotationRule(const VanishingInput& input, const std::vector<VanishingFit>& fits,
               const Eigen::Matrix3d& pixel_from_conditioned)
      : input_(input),
        fits_(fits),
        conditioned_from_pixel_(pixel_from_conditioned.inverse()),
        origin_px_h_(Homogeneous(input.origin_px)) {}

  Result<Eigen::Matrix3d> RotationFor(const JointModel& k) const {
    const bool three = fits_.size() == 3;
    // K = T^-1 K_c, so K^-1 = K_c^-1 T and the camera frame from conditioned is K_c^-1.
    const Eigen::Matrix3d camera_from_conditioned_k =
        (Eigen::Matrix3d() << k.f, 0, k.centre.x(), 0, k.f, k.centre.y(), 0, 0, 1)
            .finished()
            .inverse();
    const Eigen::Matrix3d camera_from_pixel = camera_from_conditioned_k * conditioned_from_pixel_;
    auto direction = [&](const Eigen::Vector3d& v) -> Eigen::Vector3d {
      return (camera_from_conditioned_k * v).normalized();
    };
    Eigen::Vector3d rx = direction(fits_[0].v);
    rx *= SegmentSign(camera_from_pixel, input_.x_segments.front(), rx);
    const Eigen::Vector3d ry_any = direction(fits_[1].v);
    Eigen::Vector3d rz = three ? direction(fits_[2].v) : Eigen::Vector3d(rx.cross(ry_any));
    const double origin_up = rz.dot((camera_from_pixel * origin_px_h_).normalized());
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
  }

 private:
  const VanishingInput& input_;
  const std::vector<VanishingFit>& fits_;
  const Eigen::Matrix3d conditioned_from_pixel_;
  const Eigen::Vector3d origin_px_h_;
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
Candidate CentredCandidate(const std::vector<VanishingPoint>& points, const FittedSets& sets,
                           const RotationRule& rule, double s, const VanishingOptions& options) {
  const bool three = sets.fits.size() == 3;
  Candidate centred;
  std::vector<std::pair<int, int>> pairs = {{0, 1}};
  if (three) {
    pairs.push_back({0, 2});
    pairs.push_back({1, 2});
  }
  Status failure;
  for (auto [i, j] : pairs) {
    const VanishingPoint& pi = points[static_cast<std::size_t>(i)];
    const VanishingPoint& pj = points[static_cast<std::size_t>(j)];
    if (!(pi.distance_diagonals <= options.max_vanishing_point_diagonals) ||
        !(pj.distance_diagonals <= options.max_vanishing_point_diagonals)) {
      const VanishingPoint& far = pi.distance_diagonals > pj.distance_diagonals ? pi : pj;
      if (failure.ok() && far.axis != WorldAxis::kZ) {
        failure = ParallelLinesError(far.axis, far.distance_diagonals, options);
      }
      continue;
    }
    const ConditionedIntrinsics k =
        FromTwo(sets.fits[static_cast<std::size_t>(i)].v, sets.fits[static_cast<std::size_t>(j)].v);
    if (!(k.f2 > 0)) {
      if (failure.ok()) {
        failure = InvalidArgument(Format(
            "the %s and %s vanishing points give f^2 = -(v_%s - c).(v_%s - c) = %.4g px^2 <= 0 "
            "with c the image centre, so no focal length fits: the %s and %s lines are not "
            "orthogonal in the world (or some are mislabelled), or the principal point is far "
            "from the image centre",
            WorldAxisName(pi.axis), WorldAxisName(pj.axis), WorldAxisName(pi.axis),
            WorldAxisName(pj.axis), k.f2 * s * s, WorldAxisName(pi.axis), WorldAxisName(pj.axis)));
      }
      continue;
    }
    JointModel model;
    model.f = std::sqrt(k.f2);
    auto rotation = rule.RotationFor(model);
    if (!rotation.ok()) {
      if (failure.ok()) failure = rotation.status();
      continue;
    }
    model.rotation = rotation.value();
    const double cost = JointCost(sets.conditioned_sets, model, s);
    if (!centred.ok || cost < centred.cost_px2) {
      centred.ok = true;
      centred.model = model;
      centred.cost_px2 = cost;
    }
  }
  if (!centred.ok) {
    centred.failure = failure;
  } else if (three && options.refine) {
    const JointFit joint = RefineJointly(sets.conditioned_sets, centred.model, s, options);
    centred.model = joint.model;
    centred.cost_px2 = joint.cost_px2;
    centred.iterations = joint.iterations;
    centred.converged = joint.converged;
  }
  return centred;
}

// The principal point at the orthocentre of three points, unless a point is near infinity, the
// triangle is not acute or the orthocentre is far off; each of those warns and leaves the
// candidate not ok.
Candidate OrthocentredCandidate(const std::vector<VanishingPoint>& points, const FittedSets& sets,
                                const RotationRule& rule, cv::Size size, double s,
                                const VanishingOptions& options,
                                std::vector<std::string>* warnings) {
  Candidate orthocentred;
  bool ok = false;
  const ConditionedIntrinsics k = FromThree(sets.fits[0].v, sets.fits[1].v, sets.fits[2].v, &ok);
  const Eigen::Vector2d offset_px = k.centre * s;
  if (points[2].near_infinity) {
    warnings->push_back(
        "the vertical lines are nearly parallel in the image (the camera looks almost "
        "horizontally): their vanishing point is near infinity, so it cannot place the "
        "principal point; the image centre is used");
  } else if (points[0].near_infinity || points[1].near_infinity) {
    warnings->push_back(
        Format("the %s vanishing point is near infinity, so the orthocentre of the three is "
               "unreliable; the image centre is used",
               points[0].near_infinity ? "x" : "y"));
  } else if (!ok || !(k.f2 > 0)) {
    warnings->push_back(
        "the three vanishing points do not form an acute triangle, as three orthogonal "
        "directions must: the principal point cannot be their orthocentre; the image centre "
        "is used (check that the vertical segments are vertical)");
  } else if (std::abs(offset_px.x()) > options.max_principal_point_offset * size.width ||
             std::abs(offset_px.y()) > options.max_principal_point_offset * size.height) {
    warnings->push_back(Format(
        "the orthocentre of the vanishing points lies far from the image centre (%.0f, %.0f "
        "px off; allowed %.0f %% of the width and height): the principal point is unreliable "
        "there, so the image centre is used",
        offset_px.x(), offset_px.y(), 100 * options.max_principal_point_offset));
  } else {
    orthocentred.model.f = std::sqrt(k.f2);
    orthocentred.model.centre = k.centre;
    auto rotation = rule.RotationFor(orthocentred.model);
    if (rotation.ok()) {
      orthocentred.ok = true;
      orthocentred.model.rotation = rotation.value();
      orthocentred.cost_px2 = JointCost(sets.conditioned_sets, orthocentred.model, s);
    } else {
      orthocentred.failure = rotation.status();
    }
  }
  return orthocentred;
}

// Whether the orthocentre wins. The likelihood ratio of fixing the principal point: the cost
// difference over the noise variance, chi-square with 2 degrees of freedom when the principal
// point is at the centre. The free model has 6 parameters for the 2 N end-point residuals of N
// segments (N - 6 dof). `centre_text` gets the test's figures when it ran.
bool ChooseOrthocentre(const Candidate& centred, const Candidate& orthocentred, double end_points,
                       const VanishingOptions& options, std::string* centre_text) {
  if (!orthocentred.ok) return false;
  if (options.principal_point == PrincipalPointMode::kOrthocentre || !centred.ok) return true;
  const double dof = end_points / 2 - 6;
  const double variance = std::max(options.pixel_noise_px * options.pixel_noise_px,
                                   dof > 0 ? orthocentred.cost_px2 / dof : 0.0);
  const double ratio = (centred.cost_px2 - orthocentred.cost_px2) / variance;
  const bool orthocentre = ratio > options.principal_point_test_chi2;
  *centre_text = Format(" (centre test %.3g %s %.3g)", ratio,
                        orthocentre ? ">" : "<=", options.principal_point_test_chi2);
  return orthocentre;
}

// The camera of the chosen model, its translation the ray of the world origin (t = lambda o with
// lambda = 1, scaled in stage 4); refused when the origin is not below the horizon, with
// warnings for a reversed y axis and an upside-down camera.
Result<CameraModel> OrientedCamera(const Candidate& chosen, const Conditioning& conditioning,
                                   const VanishingInput& input,
                                   std::vector<std::string>* warnings) {
  const double s = conditioning.scale;
  CameraModel camera;
  camera.image_size = input.image_size;
  camera.intrinsics.fx = chosen.model.f * s;
  camera.intrinsics.fy = chosen.model.f * s;
  camera.intrinsics.cx = conditioning.centre.x() + s * chosen.model.centre.x();
  camera.intrinsics.cy = conditioning.centre.y() + s * chosen.model.centre.y();
  camera.intrinsics.skew = 0;
  camera.rotation = chosen.model.rotation;
  const Eigen::Matrix3d k_inv = camera.K().inverse();

  const Eigen::Vector3d origin_ray = k_inv * Homogeneous(input.origin_px);
  if (!(camera.rotation.col(2).dot(origin_ray) < 0)) {
    return InvalidArgument(
        "the world origin's pixel lies on or above the horizon of the solved camera, so the "
        "origin cannot be a ground point in front of it; mark the origin on the ground below the "
        "horizon");
  }
  if (SegmentSign(k_inv, input.y_segments.front(), camera.rotation.col(1)) < 0) {
    warnings->push_back(
        "the first y segment points along -Y: Y = Z x X follows from the first x segment and "
        "the up direction, so the y segments' own direction is not used; reverse them (or the x "
        "segments) if you meant the other way");
  }
  // Row 1 of R is the image's down direction in the world frame.
  if (camera.rotation(1, 2) > 1e-6) {
    warnings->push_back(
        "the solved camera is upside down (the world's up points down the image): check that "
        "the world origin is marked on the ground below the horizon");
  }
  camera.translation = origin_ray;
  return camera;
}

// The ground point (Z = 0) of one end of the reference segment, `which` naming it.
Result<Eigen::Vector3d> ReferenceEndOnGround(const CameraModel& camera, const Eigen::Vector2d& end,
                                             const char* which) {
  auto ground = camera.BackProjectToPlane(end, 0);
  if (!ground.ok()) {
    return InvalidArgument(Format(
        "the reference segment's %s end (%.1f, %.1f) is on or above the horizon of the solved "
        "camera, so it cannot be on the ground; mark the reference on the ground below the "
        "horizon",
        which, end.x(), end.y()));
  }
  return ground.value();
}

// --- Stage 4: translation, t = lambda o. `camera` has t = o (lambda = 1); every world length
// (and the camera centre) is proportional to lambda, so measure the reference and rescale.
// Returns lambda; `scale_text` says what gave it.
Result<double> ScaleFromReference(const CameraModel& camera, const VanishingInput& input,
                                  const Conditioning& conditioning,
                                  const std::vector<VanishingFit>& fits,
                                  const VanishingOptions& options,
                                  std::vector<std::string>* warnings, std::string* scale_text) {
  if (input.scale != ScaleReferenceKind::kSegment) {
    *scale_text = Format("a camera height of %g m", input.camera_height_m);
    return input.camera_height_m / camera.Centre().z();
  }
  const ReferenceSegment& ref = input.reference;
  const Eigen::Vector2d a = First(ref.segment_px);
  const Eigen::Vector2d b = Second(ref.segment_px);
  double lambda = 0;
  auto ground_a = ReferenceEndOnGround(camera, a, "first");
  if (!ground_a.ok()) return ground_a.status();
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
    auto ground_b = ReferenceEndOnGround(camera, b, "second");
    if (!ground_b.ok()) return ground_b.status();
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
    const double off_px = std::abs(
        conditioning.scale * EndPointDistance(0.5 * (c.a + c.b), c.a, fits[index].v, nullptr));
    if (off_px > options.max_residual_px) {
      warnings->push_back(
          Format("the reference segment does not run towards the %s vanishing point (its ends are "
                 "%.1f px off the line from its midpoint): check its axis",
                 WorldAxisName(ref.axis), off_px));
    }
  }
  *scale_text = Format("a %g m %s segment", ref.length_m, WorldAxisName(ref.axis));
  return lambda;
}

// --- Stage 5: uncertainties, first order: covariance noise^2 (J^T J)^-1 of the chosen model's
// parameters, J the end-point residuals' Jacobian (JointNormalEquations), noise the larger of
// pixel_noise_px and what the residuals show. Two points: 4 parameters for 4 constraints,
// the same as propagating the vanishing points' covariances.
void ModelUncertainties(const FittedSets& sets, const Candidate& chosen, bool orthocentre, double s,
                        const VanishingOptions& options, VanishingSolution* solution) {
  const double focal_px = chosen.model.f * s;
  const int parameters = orthocentre ? 6 : 4;
  Eigen::MatrixXd jtj;
  Eigen::VectorXd jtr;
  JointNormalEquations(sets.conditioned_sets, chosen.model, s, orthocentre, &jtj, &jtr);
  const double dof = sets.end_points / 2 - parameters;
  const double noise =
      std::max(options.pixel_noise_px, dof > 0 ? std::sqrt(chosen.cost_px2 / dof) : 0.0);
  Eigen::FullPivLU<Eigen::MatrixXd> lu(jtj);
  if (lu.isInvertible()) {
    const Eigen::MatrixXd covariance = noise * noise * lu.inverse();
    solution->focal_sigma_px = s * std::sqrt(std::max(covariance(0, 0), 0.0));
    if (orthocentre) {
      solution->principal_point_sigma_px =
          s * Eigen::Vector2d(std::sqrt(std::max(covariance(4, 4), 0.0)),
                              std::sqrt(std::max(covariance(5, 5), 0.0)));
    }
  } else {
    solution->focal_sigma_px = kInf;
  }
  if (!(solution->focal_sigma_px <= options.warn_focal_uncertainty * focal_px)) {
    solution->summary.warnings.push_back(Format(
        "weak configuration: the focal length is uncertain to about %.1f %% (1 sigma for %.2g "
        "px of end-point noise); longer segments spread over the image, and x and y directions "
        "oblique to the view, help",
        100 * solution->focal_sigma_px / focal_px, noise));
  }
}

// Direction uncertainty: u = K^-1 T^-1 v, d = u / |u|, dd/ddelta = (I - d d^T) / |u| K^-1 T^-1 B.
void DirectionUncertainties(const std::vector<VanishingFit>& fits,
                            const Eigen::Matrix3d& camera_from_conditioned,
                            const VanishingOptions& options,
                            std::vector<VanishingPoint>* vanishing_points) {
  for (std::size_t i = 0; i < fits.size(); ++i) {
    const VanishingFit& f = fits[i];
    const Eigen::Vector3d u_dir = camera_from_conditioned * f.v;
    const Eigen::Vector3d d = u_dir.normalized();
    const Eigen::Matrix<double, 3, 2> g = (Eigen::Matrix3d::Identity() - d * d.transpose()) /
                                          u_dir.norm() * camera_from_conditioned *
                                          TangentBasis(f.v);
    const double variance = (g * f.unit_covariance * g.transpose()).trace();
    VanishingPoint& vp = (*vanishing_points)[i];
    vp.direction_sigma_deg = f.noise_px * std::sqrt(std::max(variance, 0.0)) * kDegPerRad;
    const double ratio = vp.direction_sigma_deg / options.confidence_angle_deg;
    vp.confidence = std::isfinite(ratio) ? 1 / (1 + ratio * ratio) : 0;
  }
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

Result<VanishingSolution> SolveFromVanishingPoints(const VanishingInput& input,
                                                   const VanishingOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) return InvalidArgument("invalid vanishing options: " + error);
  Status status = CheckInput(input, options);
  if (!status.ok()) return status;

  VanishingSolution solution;
  SolverSummary& summary = solution.summary;
  std::vector<std::string>& warnings = summary.warnings;

  Conditioning conditioning;
  const cv::Size size = input.image_size;
  conditioning.centre = Eigen::Vector2d((size.width - 1) / 2.0, (size.height - 1) / 2.0);
  conditioning.scale =
      std::hypot(static_cast<double>(size.width), static_cast<double>(size.height));
  const double s = conditioning.scale;
  const Eigen::Matrix3d pixel_from_conditioned = conditioning.PixelFromConditioned();

  auto fitted = FitVanishingPoints(input, conditioning, options, &solution);
  if (!fitted.ok()) return fitted.status();
  const FittedSets& sets = fitted.value();
  const bool three = sets.fits.size() == 3;
  summary.initial_rms_px = std::sqrt(sets.initial_cost / sets.end_points);

  const RotationRule rule(input, sets.fits, pixel_from_conditioned);
  const Candidate centred = CentredCandidate(solution.vanishing_points, sets, rule, s, options);
  const Candidate orthocentred =
      three && options.principal_point != PrincipalPointMode::kImageCentre
          ? OrthocentredCandidate(solution.vanishing_points, sets, rule, size, s, options,
                                  &warnings)
          : Candidate();
  std::string centre_text;
  const bool orthocentre =
      ChooseOrthocentre(centred, orthocentred, sets.end_points, options, &centre_text);
  if (!orthocentre && !centred.ok) return centred.failure;
  const Candidate& chosen = orthocentre ? orthocentred : centred;
  solution.principal_point_estimated = orthocentre;
  summary.iterations += chosen.iterations;
  const bool converged = sets.converged && chosen.converged;
  summary.termination = converged ? Termination::kConvergence : Termination::kNoConvergence;
  summary.final_rms_px = std::sqrt(chosen.cost_px2 / sets.end_points);

  auto oriented = OrientedCamera(chosen, conditioning, input, &warnings);
  if (!oriented.ok()) return oriented.status();
  CameraModel camera = oriented.value();
  std::string scale_text;
  auto lambda =
      ScaleFromReference(camera, input, conditioning, sets.fits, options, &warnings, &scale_text);
  if (!lambda.ok()) return lambda.status();
  camera.translation = lambda.value() * camera.translation;

  solution.calibration.camera = camera;
  solution.calibration.ground_z_m = 0;
  solution.calibration.source = "vanishing";
  if (!solution.calibration.IsValid(&error)) {
    return Internal("the vanishing-point solver built an invalid camera: " + error);
  }

  ModelUncertainties(sets, chosen, orthocentre, s, options, &solution);
  DirectionUncertainties(sets.fits, camera.K().inverse() * pixel_from_conditioned, options,
                         &solution.vanishing_points);

  // --- Stage 6: the quality report.
  const ReferenceSegment& ref = input.reference;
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
      three ? "x, y, z" : "x, y", camera.intrinsics.fx,
      orthocentre ? "at the orthocentre" : "at the image centre", centre_text.c_str(),
      camera.intrinsics.cx, camera.intrinsics.cy, scale_text.c_str(),
      !options.refine ? "off" : (converged ? "converged" : "stopped at max_iterations"),
      summary.iterations, summary.final_rms_px);
  return solution;
}

}  // namespace campos::engine::calib
