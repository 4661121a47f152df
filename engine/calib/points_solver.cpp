#include "engine/calib/points_solver.hpp"

// One file for the control-point solvers (some 640 lines, over the usual 600): the minimal and
// closed-form estimators, RANSAC over them, and the shared refinement and finishing are one
// pipeline that every solver below runs, and read best together.

#include <algorithm>
#include <cmath>
#include <functional>
#include <numeric>
#include <optional>
#include <random>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <Eigen/LU>
#include <Eigen/SVD>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

namespace campos::engine::calib {
namespace {

using Points = std::vector<Correspondence>;

// Which parameters the refinement moves. The pose is always free: a rotation update w applied
// on the left (R <- Rodrigues(w) R) and a translation update; then the intrinsics that are free.
enum class Free { kPose, kPoseFocal, kPoseIntrinsics };

int ParameterCount(Free free) {
  return free == Free::kPose ? 6 : free == Free::kPoseFocal ? 7 : 10;
}

CameraModel Apply(const CameraModel& cam, const Eigen::VectorXd& delta, Free free) {
  CameraModel out = cam;
  out.rotation = RotationFromRodrigues(delta.head<3>()) * cam.rotation;
  out.translation = cam.translation + delta.segment<3>(3);
  if (free == Free::kPoseFocal) {
    out.intrinsics.fx = cam.intrinsics.fx + delta(6);
    out.intrinsics.fy = out.intrinsics.fx;
  } else if (free == Free::kPoseIntrinsics) {
    out.intrinsics.fx = cam.intrinsics.fx + delta(6);
    out.intrinsics.fy = cam.intrinsics.fy + delta(7);
    out.intrinsics.cx = cam.intrinsics.cx + delta(8);
    out.intrinsics.cy = cam.intrinsics.cy + delta(9);
  }
  return out;
}

// Reprojection residuals (projected - observed, pixels) of the points in `use`. A point behind
// the camera gets a large constant residual, which steers the search away from such poses.
Eigen::VectorXd Residuals(const CameraModel& cam, const Points& points,
                          const std::vector<int>& use) {
  Eigen::VectorXd r(2 * static_cast<Eigen::Index>(use.size()));
  for (std::size_t k = 0; k < use.size(); ++k) {
    const Correspondence& c = points[static_cast<std::size_t>(use[k])];
    auto p = cam.Project(c.world);
    Eigen::Vector2d e =
        p.ok() && p->allFinite() ? Eigen::Vector2d(p.value() - c.pixel) : Eigen::Vector2d(1e4, 1e4);
    r.segment<2>(2 * static_cast<Eigen::Index>(k)) = e;
  }
  return r;
}

double Rms(const Eigen::VectorXd& r) {
  return r.size() == 0 ? 0 : std::sqrt(r.squaredNorm() / (static_cast<double>(r.size()) / 2));
}

struct Refined {
  CameraModel camera;
  int iterations = 0;
  bool converged = false;
  double initial_rms = 0;
  double final_rms = 0;
};

// Levenberg-Marquardt (Marquardt's diagonal scaling) with a central-difference Jacobian.
Refined Refine(const CameraModel& start, const Points& points, const std::vector<int>& use,
               Free free, int max_iterations) {
  const int p = ParameterCount(free);
  Refined out;
  out.camera = start;
  Eigen::VectorXd r = Residuals(start, points, use);
  double cost = r.squaredNorm();
  out.initial_rms = Rms(r);
  double lambda = -1;
  for (int it = 0; it < max_iterations; ++it) {
    out.iterations = it + 1;
    Eigen::MatrixXd j(r.size(), p);
    for (int k = 0; k < p; ++k) {
      double scale = 1;
      if (k >= 3 && k < 6) scale = std::max(1.0, out.camera.translation.norm());
      if (k >= 6) scale = std::max(1.0, out.camera.intrinsics.fx);
      const double h = 1e-6 * scale;
      Eigen::VectorXd d = Eigen::VectorXd::Zero(p);
      d(k) = h;
      Eigen::VectorXd plus = Residuals(Apply(out.camera, d, free), points, use);
      d(k) = -h;
      Eigen::VectorXd minus = Residuals(Apply(out.camera, d, free), points, use);
      j.col(k) = (plus - minus) / (2 * h);
    }
    const Eigen::MatrixXd jtj = j.transpose() * j;
    const Eigen::VectorXd g = j.transpose() * r;
    if (lambda < 0) lambda = 1e-4 * std::max(1e-12, jtj.diagonal().maxCoeff());
    bool accepted = false;
    for (int attempt = 0; attempt < 12 && !accepted; ++attempt) {
      Eigen::MatrixXd a = jtj;
      a.diagonal() += lambda * jtj.diagonal().cwiseMax(1e-12);
      Eigen::VectorXd step = a.ldlt().solve(-g);
      if (!step.allFinite()) {
        lambda *= 10;
        continue;
      }
      CameraModel trial = Apply(out.camera, step, free);
      Eigen::VectorXd tr = Residuals(trial, points, use);
      const double trial_cost = tr.squaredNorm();
      if (trial_cost < cost) {
        const double gain = (cost - trial_cost) / std::max(cost, 1e-300);
        out.camera = trial;
        r = tr;
        cost = trial_cost;
        lambda = std::max(1e-15, lambda / 3);
        accepted = true;
        if (gain < 1e-12 || step.norm() < 1e-12) out.converged = true;
      } else {
        lambda *= 4;
      }
    }
    if (!accepted || out.converged || cost < 1e-24) {
      out.converged = true;
      break;
    }
  }
  out.final_rms = Rms(r);
  return out;
}

// The nearest rotation (Frobenius) to a 3x3 matrix.
Eigen::Matrix3d NearestRotation(const Eigen::Matrix3d& m) {
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0) d(2, 2) = -1;
  return svd.matrixU() * d * svd.matrixV().transpose();
}

// --- minimal and closed-form estimators ---------------------------------------------------

// SQPnP on undistorted normalised coordinates (K = I, so any distortion model works).
std::optional<CameraModel> PoseSqpnp(const CameraModel& intrinsics, const Points& points,
                                     const std::vector<int>& use) {
  std::vector<cv::Point3d> object;
  std::vector<cv::Point2d> image;
  for (int i : use) {
    const Correspondence& c = points[static_cast<std::size_t>(i)];
    auto n = intrinsics.PixelToNormalised(c.pixel);
    if (!n.ok()) continue;
    object.emplace_back(c.world.x(), c.world.y(), c.world.z());
    image.emplace_back(n->x(), n->y());
  }
  if (object.size() < 4) return std::nullopt;
  cv::Mat rvec;
  cv::Mat tvec;
  try {
    if (!cv::solvePnP(object, image, cv::Mat::eye(3, 3, CV_64F), cv::Mat(), rvec, tvec, false,
                      cv::SOLVEPNP_SQPNP)) {
      return std::nullopt;
    }
  } catch (const cv::Exception&) {
    return std::nullopt;
  }
  CameraModel cam = intrinsics;
  cam.rotation = RotationFromRodrigues(
      Eigen::Vector3d(rvec.at<double>(0), rvec.at<double>(1), rvec.at<double>(2)));
  cam.translation = Eigen::Vector3d(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2));
  return cam;
}

// Hartley's normalisation: a similarity taking the points' centroid to 0 and their mean distance
// from it to sqrt(dimension).
template <int D>
Eigen::Matrix<double, D + 1, D + 1> Normaliser(const std::vector<Eigen::Matrix<double, D, 1>>& x) {
  Eigen::Matrix<double, D, 1> mean = Eigen::Matrix<double, D, 1>::Zero();
  for (const auto& p : x) mean += p;
  mean /= static_cast<double>(x.size());
  double dist = 0;
  for (const auto& p : x) dist += (p - mean).norm();
  dist = std::max(1e-12, dist / static_cast<double>(x.size()));
  const double s = std::sqrt(static_cast<double>(D)) / dist;
  Eigen::Matrix<double, D + 1, D + 1> t = Eigen::Matrix<double, D + 1, D + 1>::Identity();
  t.template topLeftCorner<D, D>() *= s;
  t.template topRightCorner<D, 1>() = -s * mean;
  return t;
}

// Normalised DLT: P (3x4) with p ~ P [X; 1], decomposed as K [R | t].
std::optional<CameraModel> Dlt(cv::Size size, const Points& points, const std::vector<int>& use) {
  std::vector<Eigen::Vector2d> px;
  std::vector<Eigen::Vector3d> w;
  for (int i : use) {
    px.push_back(points[static_cast<std::size_t>(i)].pixel);
    w.push_back(points[static_cast<std::size_t>(i)].world);
  }
  const Eigen::Matrix3d tp = Normaliser<2>(px);
  const Eigen::Matrix4d tw = Normaliser<3>(w);
  Eigen::MatrixXd a(2 * static_cast<Eigen::Index>(px.size()), 12);
  for (std::size_t k = 0; k < px.size(); ++k) {
    Eigen::Vector3d u = tp * px[k].homogeneous();
    Eigen::Vector4d x = tw * w[k].homogeneous();
    const auto r = 2 * static_cast<Eigen::Index>(k);
    a.row(r) << x.transpose(), Eigen::RowVector4d::Zero(), -u.x() * x.transpose();
    a.row(r + 1) << Eigen::RowVector4d::Zero(), x.transpose(), -u.y() * x.transpose();
  }
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(a, Eigen::ComputeFullV);
  Eigen::VectorXd v = svd.matrixV().col(11);
  Eigen::Matrix<double, 3, 4> pn;
  pn << v.segment<4>(0).transpose(), v.segment<4>(4).transpose(), v.segment<4>(8).transpose();
  Eigen::Matrix<double, 3, 4> p = tp.inverse() * pn * tw;
  Eigen::Matrix3d m = p.leftCols<3>();
  if (m.determinant() < 0) {
    p = -p;
    m = -m;
  }
  // RQ decomposition of M = K R through OpenCV.
  cv::Mat mcv;
  cv::eigen2cv(m, mcv);
  cv::Mat kcv;
  cv::Mat rcv;
  cv::RQDecomp3x3(mcv, kcv, rcv);
  Eigen::Matrix3d k;
  Eigen::Matrix3d r;
  cv::cv2eigen(kcv, k);
  cv::cv2eigen(rcv, r);
  // Make K's diagonal positive: K R = (K D)(D R) with D = diag(+-1).
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  for (int i = 0; i < 3; ++i) {
    if (k(i, i) < 0) d(i, i) = -1;
  }
  k = k * d;
  r = d * r;
  if (!(std::abs(k(2, 2)) > 1e-15)) return std::nullopt;
  const double scale = k(2, 2);
  Eigen::Vector3d t = k.inverse() * p.col(3);
  k /= scale;
  CameraModel cam;
  cam.image_size = size;
  cam.intrinsics = {k(0, 0), k(1, 1), k(0, 2), k(1, 2), 0};
  if (r.determinant() < 0) return std::nullopt;
  cam.rotation = NearestRotation(r);
  cam.translation = t;
  if (!(cam.intrinsics.fx > 0 && cam.intrinsics.fy > 0)) return std::nullopt;
  return cam;
}

// Focal length and pose from a ground-to-image homography, principal point c, square pixels.
// With h_i the columns of H after moving the principal point to the origin, H ~ diag(f, f, 1)
// [r1 r2 t'], so for w = 1 / f^2:
//   h1x h2x w + h1y h2y w + h1z h2z = 0                         (r1 . r2 = 0)
//   (h1x^2 + h1y^2 - h2x^2 - h2y^2) w + h1z^2 - h2z^2 = 0      (|r1| = |r2|)
// solved together by least squares.
Result<CameraModel> FocalAndPose(cv::Size size, const Eigen::Matrix3d& ground_to_image,
                                 double plane_z) {
  const Eigen::Vector2d c((size.width - 1) / 2.0, (size.height - 1) / 2.0);
  Eigen::Matrix3d shift = Eigen::Matrix3d::Identity();
  shift.topRightCorner<2, 1>() = -c;
  Eigen::Matrix3d h = shift * ground_to_image;
  h /= h.col(0).norm() + h.col(1).norm();
  const Eigen::Vector3d h1 = h.col(0);
  const Eigen::Vector3d h2 = h.col(1);
  const double a1 = h1.x() * h2.x() + h1.y() * h2.y();
  const double b1 = h1.z() * h2.z();
  const double a2 = h1.head<2>().squaredNorm() - h2.head<2>().squaredNorm();
  const double b2 = h1.z() * h1.z() - h2.z() * h2.z();
  const double den = a1 * a1 + a2 * a2;
  const double w = den > 0 ? -(a1 * b1 + a2 * b2) / den : 0;
  // |b| small against |a| w: the image plane is (nearly) parallel to the ground, where the
  // focal length and the distance trade off exactly.
  if (!(w > 0) || std::max(std::abs(b1), std::abs(b2)) < 1e-9) {
    return InvalidArgument(
        "the focal length cannot be found from these ground points: the camera looks (nearly) "
        "straight at the ground plane, or the points are degenerate (collinear, or too few "
        "distinct); give the intrinsics, or points that are not all on the ground");
  }
  const double f = 1 / std::sqrt(w);
  if (!(f > 1e-3 * size.width && f < 1e3 * size.width)) {
    return InvalidArgument("the focal length from these ground points is implausible (" +
                           std::to_string(f) + " px); check the correspondences");
  }
  Eigen::Matrix3d kinv = Eigen::Matrix3d::Identity();
  kinv(0, 0) = 1 / f;
  kinv(1, 1) = 1 / f;
  Eigen::Matrix3d g = kinv * h;
  double lambda = 2 / (g.col(0).norm() + g.col(1).norm());
  if (g(2, 2) * lambda < 0) lambda = -lambda;  // the plane's origin in front of the camera
  Eigen::Vector3d r1 = lambda * g.col(0);
  Eigen::Vector3d r2 = lambda * g.col(1);
  Eigen::Matrix3d r;
  r << r1, r2, r1.cross(r2);
  CameraModel cam;
  cam.image_size = size;
  cam.intrinsics = {f, f, c.x(), c.y(), 0};
  cam.rotation = NearestRotation(r);
  // The homography's third column is the image of the plane's (0, 0, plane_z): t + r3 plane_z.
  cam.translation = lambda * g.col(2) - cam.rotation.col(2) * plane_z;
  return cam;
}

Result<Eigen::Matrix3d> GroundHomography(const Points& points, const std::vector<int>& use) {
  std::vector<cv::Point2d> ground;
  std::vector<cv::Point2d> image;
  for (int i : use) {
    const Correspondence& c = points[static_cast<std::size_t>(i)];
    ground.emplace_back(c.world.x(), c.world.y());
    image.emplace_back(c.pixel.x(), c.pixel.y());
  }
  cv::Mat hcv;
  try {
    hcv = cv::findHomography(ground, image, 0);
  } catch (const cv::Exception&) {
    hcv.release();
  }
  if (hcv.empty()) {
    return InvalidArgument("no homography fits these ground points (are 3 of them collinear?)");
  }
  Eigen::Matrix3d h;
  cv::cv2eigen(hcv, h);
  return h;
}

// --- RANSAC -------------------------------------------------------------------------------

using Minimal = std::function<std::optional<CameraModel>(const std::vector<int>&)>;

// Returns the inlier mask of the best model found, or nullopt when no minimal set gave one.
std::optional<std::vector<bool>> Ransac(const Points& points, int sample_size,
                                        const Minimal& minimal, const PointsOptions& options) {
  const int n = static_cast<int>(points.size());
  std::mt19937 rng(options.seed);
  std::vector<int> all(static_cast<std::size_t>(n));
  std::iota(all.begin(), all.end(), 0);
  std::vector<bool> best;
  int best_count = 0;
  double best_error = 0;
  int needed = options.ransac_iterations;
  for (int it = 0; it < needed && it < options.ransac_iterations; ++it) {
    std::shuffle(all.begin(), all.end(), rng);  // partial shuffles would do; n is small
    std::vector<int> sample(all.begin(), all.begin() + sample_size);
    auto cam = minimal(sample);
    if (!cam) continue;
    std::vector<bool> in(static_cast<std::size_t>(n));
    int count = 0;
    double error = 0;
    for (int i = 0; i < n; ++i) {
      auto p = cam->Project(points[static_cast<std::size_t>(i)].world);
      double e = p.ok() ? (p.value() - points[static_cast<std::size_t>(i)].pixel).norm() : 1e9;
      in[static_cast<std::size_t>(i)] = e <= options.ransac_threshold_px;
      if (in[static_cast<std::size_t>(i)]) {
        ++count;
        error += e;
      }
    }
    if (count > best_count || (count == best_count && error < best_error)) {
      best = in;
      best_count = count;
      best_error = error;
      // Iterations for 99.9 % confidence of one all-inlier sample at this inlier ratio.
      const double ratio = static_cast<double>(count) / n;
      const double miss = 1 - std::pow(ratio, sample_size);
      if (miss <= 1e-12) break;
      needed = static_cast<int>(std::ceil(std::log(1e-3) / std::log(miss)));
    }
  }
  if (best_count < sample_size) return std::nullopt;
  return best;
}

// The points a solver starts from: RANSAC's consensus over `minimal` when options.ransac (none
// when RANSAC finds no camera), else every point; `use` their indices.
struct Consensus {
  std::vector<bool> inliers;
  std::vector<int> use;
};

std::optional<Consensus> FindConsensus(const Points& points, int sample_size,
                                       const Minimal& minimal, const PointsOptions& options) {
  Consensus c;
  c.inliers.assign(points.size(), true);
  if (options.ransac) {
    auto mask = Ransac(points, sample_size, minimal, options);
    if (!mask) return std::nullopt;
    c.inliers = *mask;
  }
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (c.inliers[i]) c.use.push_back(static_cast<int>(i));
  }
  return c;
}

// --- shared finishing --------------------------------------------------------------------

Status CheckPoints(const Points& points, std::size_t minimum, const char* method) {
  if (points.size() < minimum) {
    return InvalidArgument(std::string(method) + " needs at least " + std::to_string(minimum) +
                           " correspondences; got " + std::to_string(points.size()));
  }
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (!points[i].pixel.allFinite() || !points[i].world.allFinite()) {
      return InvalidArgument("correspondence " + std::to_string(i + 1) +
                             " has a value that is not a finite number");
    }
  }
  return Status::Ok();
}

Result<PointsSolution> Finish(CameraModel start, const Points& points,
                              const std::vector<bool>& inliers, Free free, std::string method,
                              const PointsOptions& options) {
  std::vector<int> use;
  SolverSummary summary;
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (inliers[i]) {
      use.push_back(static_cast<int>(i));
    } else {
      summary.rejected.push_back(static_cast<int>(i));
    }
  }
  Refined refined = Refine(start, points, use, free, options.max_iterations);
  std::string why;
  if (!refined.camera.IsValid(&why)) {
    // The data's doing (an outlier the refinement followed to a negative focal length, found by
    // tests/fuzz/fuzz_rest_api), not campos's: the REST API answered it with a 500.
    return InvalidArgument("no valid camera fits the points (the refinement ended with " + why +
                           "); check that the pixels and world points are paired correctly, or "
                           "use RANSAC to leave outliers out");
  }
  // Every point used must end up in front of the camera.
  for (int i : use) {
    if (!refined.camera.Project(points[static_cast<std::size_t>(i)].world).ok()) {
      return InvalidArgument(
          "no camera in front of all the points fits them; check that the "
          "pixels and world points are paired correctly");
    }
  }
  PointsSolution out;
  out.calibration.camera = refined.camera;
  out.calibration.ground_z_m = options.ground_z_m;
  out.calibration.source = "points";
  summary.termination = refined.converged ? Termination::kConvergence : Termination::kNoConvergence;
  summary.iterations = refined.iterations;
  summary.initial_rms_px = refined.initial_rms;
  summary.final_rms_px = refined.final_rms;
  summary.message = method + ", then Levenberg-Marquardt: " +
                    (refined.converged ? "converged" : "stopped at the iteration limit") +
                    " after " + std::to_string(refined.iterations) + " iterations, RMS " +
                    std::to_string(refined.final_rms) + " px over " + std::to_string(use.size()) +
                    " points";
  if (!summary.rejected.empty()) {
    summary.message += " (" + std::to_string(summary.rejected.size()) + " rejected by RANSAC)";
  }
  if (use.size() <= static_cast<std::size_t>(ParameterCount(free)) / 2 + 1) {
    summary.warnings.push_back(
        "barely more points than unknowns: the residuals say little "
        "about the accuracy; add points");
  }
  out.summary = summary;
  out.quality = Assess(out.calibration, points, options.segments, &inliers);
  return out;
}

}  // namespace

bool PointsOptions::IsValid(std::string* error) const {
  auto fail = [error](const char* why) {
    *error = why;
    return false;
  };
  if (!(ransac_threshold_px > 0 && ransac_threshold_px < 1e4)) {
    return fail("ransac_threshold_px must be above 0 and below 10000");
  }
  if (ransac_iterations < 1 || ransac_iterations > 1000000) {
    return fail("ransac_iterations must be from 1 to 1000000");
  }
  if (max_iterations < 0 || max_iterations > 10000) {
    return fail("max_iterations must be from 0 to 10000");
  }
  if (!std::isfinite(ground_z_m)) return fail("ground_z_m must be a finite number");
  for (const KnownSegment& s : segments) {
    if (!(s.length_m > 0) || !s.a_px.allFinite() || !s.b_px.allFinite()) {
      return fail("each known segment needs finite end pixels and a positive length");
    }
  }
  return true;
}

Result<PointsSolution> SolvePose(const CameraModel& intrinsics, const Points& points,
                                 const PointsOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidArgument(why);
  CameraModel base = intrinsics;
  base.rotation = Eigen::Matrix3d::Identity();
  base.translation = Eigen::Vector3d::Zero();
  if (!base.IsValid(&why)) return InvalidArgument("the intrinsics are not valid: " + why);
  if (Status s = CheckPoints(points, 4, "a pose from control points"); !s.ok()) return s;
  auto consensus = FindConsensus(
      points, 4, [&](const std::vector<int>& s) { return PoseSqpnp(base, points, s); }, options);
  if (!consensus) return InvalidArgument("RANSAC found no pose that fits 4 of the points");
  const auto& [inliers, use] = *consensus;
  auto start = PoseSqpnp(base, points, use);
  if (!start) {
    return InvalidArgument(
        "no pose fits these points (SQPnP failed); check that at least 4 "
        "are distinct and not all on one line");
  }
  return Finish(*start, points, inliers, Free::kPose, "SQPnP on the undistorted points", options);
}

Result<PointsSolution> SolveDlt(cv::Size image_size, const Points& points,
                                const PointsOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidArgument(why);
  if (image_size.width <= 0 || image_size.height <= 0) {
    return InvalidArgument("image size must be positive");
  }
  if (Status s = CheckPoints(points, 6, "the DLT (unknown intrinsics)"); !s.ok()) return s;
  // Non-coplanar: the world points' scatter must have three significant directions.
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& c : points) mean += c.world;
  mean /= static_cast<double>(points.size());
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const auto& c : points) scatter += (c.world - mean) * (c.world - mean).transpose();
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(scatter);
  const Eigen::Vector3d sv = svd.singularValues();
  if (!(sv(2) > 1e-4 * sv(0))) {
    return InvalidArgument(
        "the points lie on one plane (or one line): the DLT needs at least 6 points not all on "
        "one plane; for ground points use the focal-length solver, or give the intrinsics");
  }
  auto consensus = FindConsensus(
      points, 6, [&](const std::vector<int>& s) { return Dlt(image_size, points, s); }, options);
  if (!consensus) return InvalidArgument("RANSAC found no camera that fits 6 of the points");
  const auto& [inliers, use] = *consensus;
  auto start = Dlt(image_size, points, use);
  if (!start) {
    return InvalidArgument(
        "the DLT gives no physical camera for these points (check the "
        "pairing of pixels and world points)");
  }
  return Finish(*start, points, inliers, Free::kPoseIntrinsics, "normalised DLT", options);
}

Result<PointsSolution> SolveGroundFocal(cv::Size image_size, const Points& points,
                                        const PointsOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidArgument(why);
  if (image_size.width <= 0 || image_size.height <= 0) {
    return InvalidArgument("image size must be positive");
  }
  if (Status s = CheckPoints(points, 4, "the focal length and pose from ground points"); !s.ok()) {
    return s;
  }
  const double z = points.front().world.z();
  for (const auto& c : points) {
    if (std::abs(c.world.z() - z) > 1e-3) {
      return InvalidArgument("the focal-length solver needs every point at the same height Z");
    }
  }
  auto from = [&](const std::vector<int>& use) -> std::optional<CameraModel> {
    auto h = GroundHomography(points, use);
    if (!h.ok()) return std::nullopt;
    auto cam = FocalAndPose(image_size, h.value(), z);
    if (!cam.ok()) return std::nullopt;
    return cam.value();
  };
  auto consensus = FindConsensus(points, 4, from, options);
  if (!consensus) return InvalidArgument("RANSAC found no camera that fits 4 of the ground points");
  const auto& [inliers, use] = *consensus;
  auto h = GroundHomography(points, use);
  if (!h.ok()) return h.status();
  auto start = FocalAndPose(image_size, h.value(), z);
  if (!start.ok()) return start.status();
  return Finish(start.value(), points, inliers, Free::kPoseFocal,
                "ground homography, focal length from its orthogonality", options);
}

Result<PointsSolution> SolvePoints(cv::Size image_size, const Points& points,
                                   const CameraModel* intrinsics, const PointsOptions& options) {
  if (intrinsics != nullptr) {
    CameraModel given = *intrinsics;
    if (given.image_size != image_size) {
      return InvalidArgument("the intrinsics are for a " + std::to_string(given.image_size.width) +
                             "x" + std::to_string(given.image_size.height) +
                             " image, not for this one");
    }
    return SolvePose(given, points, options);
  }
  bool flat = !points.empty();
  for (const auto& c : points)
    flat = flat && std::abs(c.world.z() - points.front().world.z()) <= 1e-3;
  return flat ? SolveGroundFocal(image_size, points, options)
              : SolveDlt(image_size, points, options);
}

Result<PointsSolution> FromHomography(cv::Size image_size, const Eigen::Matrix3d& image_to_ground,
                                      const PointsOptions& options) {
  if (!image_to_ground.allFinite() || std::abs(image_to_ground.determinant()) < 1e-300) {
    return InvalidArgument("the homography is singular or not finite");
  }
  if (image_size.width <= 0 || image_size.height <= 0) {
    return InvalidArgument("image size must be positive");
  }
  // Sample its mapping on a grid over the lower three quarters of the image (where the ground
  // usually is); keep the pixels that map to finite ground points in front of the horizon.
  // A pixel whose homogeneous ground point has the other sign of w than the bottom centre's lies
  // beyond the horizon (the homography maps it to a point behind the camera): left out.
  const Eigen::Vector3d bottom =
      image_to_ground * Eigen::Vector3d((image_size.width - 1) / 2.0, image_size.height - 1, 1);
  Points points;
  for (int r = 0; r <= 8; ++r) {
    for (int c = 0; c <= 8; ++c) {
      Eigen::Vector2d px(c * (image_size.width - 1) / 8.0,
                         image_size.height * (0.25 + 0.75 * r / 8.0) - 0.5);
      Eigen::Vector3d g = image_to_ground * px.homogeneous();
      if (!(std::abs(g.z()) > 1e-12) || g.z() * bottom.z() < 0) continue;
      Eigen::Vector2d xy = g.hnormalized();
      if (!xy.allFinite()) continue;
      points.push_back({px, Eigen::Vector3d(xy.x(), xy.y(), options.ground_z_m), ""});
    }
  }
  if (points.size() < 8) {
    return InvalidArgument("the homography maps too little of the image to the ground");
  }
  PointsOptions o = options;
  o.ransac = false;
  auto solved = SolveGroundFocal(image_size, points, o);
  if (!solved.ok()) return solved.status();
  solved->calibration.source = "homography";
  solved->summary.message = "homography sampled on a 9x9 grid; " + solved->summary.message;
  return solved;
}

}  // namespace campos::engine::calib
