// Accuracy of the fast calibration from vanishing points (engine/calib/vanishing.hpp), Monte Carlo
// over synthetic surveillance views with a fixed seed:
//   calib_vanishing [TRIALS=1000] [SEED=20240605] [NOISE_PX=1] [PP_OFFSET_PX=0]
//                   [SEGMENTS_PER_AXIS=4] [MIN_SEGMENT_PX=80]
// Each view: a camera 3-12 m above the ground, tilted down 15-60 degrees, any yaw, focal length
// 600-2000 px at 1280x720 (no distortion; the principal point at the image centre, or with
// PP_OFFSET_PX off it by a uniform amount in [-PP_OFFSET_PX, PP_OFFSET_PX] per axis); 4 segments
// per axis (ground X, ground Y, vertical poles), each at least 80 px long in the image, inside it,
// at a random visible place within 80 m of the camera, their midpoints at least 80 px apart; the
// world origin at a random visible ground point; the scale from the first x segment (its known
// length). Gaussian noise of NOISE_PX on every end point and on the origin's pixel. The same
// views are solved from two vanishing points (x, y) and from three (x, y, z), with and without
// the end-point refinement, and with each principal-point mode. Prints markdown tables: errors
// (median, p95), failures by reason, and the focal error against the uncertainty the solver
// reports. The defaults are the benchmark; the other arguments show what an input needs.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "engine/calib/vanishing.hpp"

using namespace campos::engine::calib;

namespace {

constexpr int kWidth = 1280;
constexpr int kHeight = 720;
constexpr double kMinSpacingPx = 80;
constexpr double kMaxRangeM = 80;

// What a view holds (the defaults are the benchmark's; the command line may change them to see
// what an input needs, never to report the default figures).
struct ViewSpec {
  double noise_px = 1.0;
  double pp_offset_px = 0;
  int segments_per_axis = 4;
  double min_segment_px = 80;
};

struct View {
  CameraModel truth;
  VanishingInput input;  // with z segments; drop them for two vanishing points
};

bool Inside(const Eigen::Vector2d& p) {
  return p.x() >= 0 && p.y() >= 0 && p.x() <= kWidth - 1 && p.y() <= kHeight - 1;
}

// One view, or false when this camera cannot show 4 segments per axis (too little ground in
// view); the caller then draws another camera.
bool MakeView(std::mt19937& rng, const ViewSpec& spec, View* view) {
  const double pp_offset_px = spec.pp_offset_px;
  std::uniform_real_distribution<double> unit(0, 1);
  auto uniform = [&](double lo, double hi) { return lo + (hi - lo) * unit(rng); };
  const double height = uniform(3, 12);
  const double tilt = uniform(15, 60) * M_PI / 180;
  const double yaw = uniform(0, 2 * M_PI);
  const double focal = uniform(600, 2000);

  CameraModel camera;
  camera.image_size = cv::Size(kWidth, kHeight);
  camera.intrinsics = {focal, focal, (kWidth - 1) / 2.0 + uniform(-pp_offset_px, pp_offset_px),
                       (kHeight - 1) / 2.0 + uniform(-pp_offset_px, pp_offset_px), 0};
  const Eigen::Vector3d foot_centre(0, 0, height);
  const Eigen::Vector3d forward(std::cos(tilt) * std::cos(yaw), std::cos(tilt) * std::sin(yaw),
                                -std::sin(tilt));
  camera.rotation = LookAtRotation(foot_centre, foot_centre + forward);
  camera.translation = -camera.rotation * foot_centre;

  // A visible ground point within range, from a uniformly drawn pixel.
  auto ground_point = [&](Eigen::Vector3d* point) {
    const Eigen::Vector2d px(uniform(0, kWidth - 1), uniform(0, kHeight - 1));
    auto g = camera.BackProjectToPlane(px, 0);
    if (!g.ok() || (g->head<2>() - camera.Centre().head<2>()).norm() > kMaxRangeM) return false;
    *point = g.value();
    return true;
  };

  // The world origin: a visible ground point; shift the world so that it is (0, 0, 0).
  Eigen::Vector3d origin;
  int tries = 0;
  while (!ground_point(&origin)) {
    if (++tries > 1000) return false;
  }
  camera.translation = -camera.rotation * (foot_centre - origin);

  VanishingInput& in = view->input;
  in = VanishingInput();
  in.image_size = camera.image_size;
  std::vector<Eigen::Vector2d> midpoints;
  double reference_length = 0;
  for (int axis = 0; axis < 3; ++axis) {
    std::vector<LineSegmentPx>& set =
        axis == 0 ? in.x_segments : (axis == 1 ? in.y_segments : in.z_segments);
    for (int attempt = 0; attempt < 4000 && static_cast<int>(set.size()) < spec.segments_per_axis;
         ++attempt) {
      Eigen::Vector3d a;
      if (!ground_point(&a)) continue;
      Eigen::Vector3d direction = Eigen::Vector3d::Unit(axis);
      double length = axis == 2 ? uniform(2, 6) : uniform(2, 15);
      // The first x segment runs along +X (it defines X's sign); the others either way.
      if (axis < 2 && !(axis == 0 && set.empty()) && unit(rng) < 0.5) direction = -direction;
      const Eigen::Vector3d b = a + length * direction;
      auto pa = camera.Project(a);
      auto pb = camera.Project(b);
      if (!pa.ok() || !pb.ok() || !Inside(*pa) || !Inside(*pb)) continue;
      if ((*pb - *pa).norm() < spec.min_segment_px) continue;
      const Eigen::Vector2d mid = 0.5 * (*pa + *pb);
      bool crowded = false;
      for (const Eigen::Vector2d& m : midpoints)
        crowded = crowded || (m - mid).norm() < kMinSpacingPx;
      if (crowded) continue;
      midpoints.push_back(mid);
      set.push_back({pa->x(), pa->y(), pb->x(), pb->y()});
      if (axis == 0 && set.size() == 1) reference_length = length;
    }
    if (static_cast<int>(set.size()) < spec.segments_per_axis) return false;
  }
  in.origin_px = camera.Project(Eigen::Vector3d::Zero()).value();

  std::normal_distribution<double> noise(0, spec.noise_px);
  for (auto* set : {&in.x_segments, &in.y_segments, &in.z_segments}) {
    for (LineSegmentPx& s : *set) {
      for (double& c : s) c += noise(rng);
    }
  }
  in.origin_px += Eigen::Vector2d(noise(rng), noise(rng));
  in.scale = ScaleReferenceKind::kSegment;
  in.reference.axis = WorldAxis::kX;
  in.reference.segment_px = in.x_segments.front();
  in.reference.length_m = reference_length;
  view->truth = camera;
  return true;
}

double Percentile(std::vector<double> values, double q) {
  if (values.empty()) return std::nan("");
  std::sort(values.begin(), values.end());
  const double position = q * static_cast<double>(values.size() - 1);
  const auto below = static_cast<std::size_t>(std::floor(position));
  const std::size_t above = std::min(below + 1, values.size() - 1);
  const double fraction = position - static_cast<double>(below);
  return values[below] * (1 - fraction) + values[above] * fraction;
}

// A short name for a failure's message.
std::string Reason(const std::string& message) {
  if (message.find("x lines are nearly parallel") != std::string::npos) return "x VP at infinity";
  if (message.find("y lines are nearly parallel") != std::string::npos) return "y VP at infinity";
  if (message.find("f^2") != std::string::npos) return "f^2 <= 0";
  if (message.find("horizon") != std::string::npos) return "above the horizon";
  if (message.find("one image line") != std::string::npos) return "collinear segments";
  return message.substr(0, 60);
}

struct Method {
  const char* name = "";
  bool vertical = false;
  bool refine = true;
  PrincipalPointMode mode = PrincipalPointMode::kOrthocentre;
  std::vector<double> focal;     // relative error
  std::vector<double> rotation;  // degrees
  std::vector<double> centre;    // metres
  std::vector<double> sigma;     // the solver's focal_sigma_px / focal length, per solved view
  int within_two_sigma = 0;      // |focal error| <= 2 focal_sigma_px
  int centre_fallbacks = 0;      // three points, principal point left at the image centre
  std::map<std::string, int> failures;
};

Method MakeMethod(const char* name, bool vertical, bool refine,
                  PrincipalPointMode mode = PrincipalPointMode::kOrthocentre) {
  Method m;
  m.name = name;
  m.vertical = vertical;
  m.refine = refine;
  m.mode = mode;
  return m;
}

}  // namespace

int main(int argc, char** argv) {
  const int trials = argc > 1 ? std::atoi(argv[1]) : 1000;
  const unsigned seed =
      argc > 2 ? static_cast<unsigned>(std::strtoul(argv[2], nullptr, 10)) : 20240605u;
  ViewSpec spec;
  if (argc > 3) spec.noise_px = std::atof(argv[3]);
  if (argc > 4) spec.pp_offset_px = std::atof(argv[4]);
  if (argc > 5) spec.segments_per_axis = std::atoi(argv[5]);
  if (argc > 6) spec.min_segment_px = std::atof(argv[6]);
  if (trials < 1 || !(spec.noise_px >= 0) || !(spec.pp_offset_px >= 0) ||
      spec.segments_per_axis < 2 || !(spec.min_segment_px > 0)) {
    std::fprintf(stderr,
                 "usage: calib_vanishing [TRIALS>=1] [SEED] [NOISE_PX>=0] [PP_OFFSET_PX>=0] "
                 "[SEGMENTS_PER_AXIS>=2] [MIN_SEGMENT_PX>0]\n");
    return 2;
  }
  std::mt19937 rng(seed);
  std::vector<Method> methods = {
      MakeMethod("2 VPs, algebraic", false, false),
      MakeMethod("2 VPs, refined", false, true),
      MakeMethod("3 VPs, orthocentre, algebraic", true, false),
      MakeMethod("3 VPs, orthocentre, refined", true, true),
      MakeMethod("3 VPs, image centre, joint fit", true, true, PrincipalPointMode::kImageCentre),
      MakeMethod("3 VPs, orthocentre if significant (default)", true, true,
                 PrincipalPointMode::kOrthocentreIfSignificant)};
  int redrawn = 0;
  for (int trial = 0; trial < trials; ++trial) {
    View view;
    while (!MakeView(rng, spec, &view)) ++redrawn;
    for (Method& m : methods) {
      VanishingInput in = view.input;
      if (!m.vertical) in.z_segments.clear();
      VanishingOptions options;
      options.refine = m.refine;
      options.principal_point = m.mode;
      auto r = SolveFromVanishingPoints(in, options);
      if (!r.ok()) {
        ++m.failures[Reason(r.status().message())];
        continue;
      }
      const CameraModel& got = r->calibration.camera;
      const double f0 = view.truth.intrinsics.fx;
      const double focal_error = std::abs(got.intrinsics.fx - f0);
      m.focal.push_back(focal_error / f0);
      m.rotation.push_back(RotationAngleDegrees(got.rotation, view.truth.rotation));
      m.centre.push_back((got.Centre() - view.truth.Centre()).norm());
      m.sigma.push_back(r->focal_sigma_px / got.intrinsics.fx);
      if (focal_error <= 2 * r->focal_sigma_px) ++m.within_two_sigma;
      if (m.vertical && !r->principal_point_estimated) ++m.centre_fallbacks;
    }
  }

  std::printf(
      "calib_vanishing: %d trials, seed %u, %.2f px end-point noise, principal point within "
      "+-%.0f px of the centre, %d segments per axis of at least %.0f px, 1280x720, %d cameras "
      "redrawn for too little visible ground\n\n",
      trials, seed, spec.noise_px, spec.pp_offset_px, spec.segments_per_axis, spec.min_segment_px,
      redrawn);
  std::printf(
      "| method | solved | focal err median | focal err p95 | rotation median | "
      "rotation p95 | centre median | centre p95 | focal err <= 2 sigma |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|\n");
  for (const Method& m : methods) {
    const double solved = static_cast<double>(m.focal.size());
    std::printf(
        "| %s | %zu / %d | %.2f %% | %.2f %% | %.3f deg | %.3f deg | %.3f m | %.3f m | "
        "%.0f %% |\n",
        m.name, m.focal.size(), trials, 100 * Percentile(m.focal, 0.5),
        100 * Percentile(m.focal, 0.95), Percentile(m.rotation, 0.5), Percentile(m.rotation, 0.95),
        Percentile(m.centre, 0.5), Percentile(m.centre, 0.95),
        solved > 0 ? 100 * m.within_two_sigma / solved : 0.0);
  }
  std::printf("\n| method | failures | reasons | principal point at the image centre |\n");
  std::printf("|---|---|---|---|\n");
  for (const Method& m : methods) {
    int failed = 0;
    std::string reasons;
    for (const auto& [reason, count] : m.failures) {
      failed += count;
      reasons += (reasons.empty() ? "" : ", ") + reason + ": " + std::to_string(count);
    }
    std::printf("| %s | %d | %s | %s |\n", m.name, failed, reasons.empty() ? "-" : reasons.c_str(),
                m.vertical ? std::to_string(m.centre_fallbacks).c_str() : "-");
  }
  // The focal error against the uncertainty the solver reports: the tail is the views it flags.
  const double bins[] = {0, 0.01, 0.03, 0.1, std::numeric_limits<double>::infinity()};
  std::printf("\n| method | reported focal sigma | views | focal err median | focal err p95 |\n");
  std::printf("|---|---|---|---|---|\n");
  for (const Method& m : methods) {
    if (!m.refine) continue;
    for (int b = 0; b < 4; ++b) {
      std::vector<double> errors;
      for (std::size_t i = 0; i < m.sigma.size(); ++i) {
        if (m.sigma[i] > bins[b] && m.sigma[i] <= bins[b + 1]) errors.push_back(m.focal[i]);
      }
      std::printf("| %s | %s | %zu | %.2f %% | %.2f %% |\n", m.name,
                  b == 0 ? "<= 1 %" : (b == 1 ? "1-3 %" : (b == 2 ? "3-10 %" : "> 10 %")),
                  errors.size(), 100 * Percentile(errors, 0.5), 100 * Percentile(errors, 0.95));
    }
  }
  std::printf("\ntarget: focal error <= 3 %% at p95\n");
  for (const Method& m : methods) {
    if (!m.refine) continue;
    const double p95 = Percentile(m.focal, 0.95);
    std::printf("  %s: %.2f %% -> %s\n", m.name, 100 * p95, p95 <= 0.03 ? "met" : "NOT met");
  }
  return 0;
}
