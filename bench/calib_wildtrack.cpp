// Calibration and positioning on WILDTRACK's real geometry (../shared/data/wildtrack): seven
// calibrated, overlapping 1920x1080 cameras and the true ground position of every annotated person
// in files 0-995 (every 5th frame).
//
// For each view it prints:
//   - back-projection: each annotated box's bottom centre taken to the ground (Z = 0) through the
//     given calibration, against the person's true position: median and p90 (cm). The data's
//     README gives 7-12 cm (median per view) for this baseline.
//   - PnP: the pose solved from those same foot points and true positions with the given
//     intrinsics (SolvePose, RANSAC at 10 px), against the given extrinsics: camera centre error
//     (cm) and rotation error (degrees). Targets: 15 cm and 0.3 degrees.
// Then the naive multi-view fusion of the data's README (the mean of the views' back-projections
// of one person) for comparison with its 8.1 cm median, 17.5 cm p90.
//
// Usage: calib_wildtrack [WILDTRACK_DIR]   (default ../shared/data/wildtrack from the repo root)
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "bench/wildtrack_common.hpp"
#include "engine/calib/import.hpp"
#include "engine/calib/points_solver.hpp"

namespace {

using campos::engine::calib::Calibration;
using campos::engine::calib::Correspondence;

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const double pos = p * static_cast<double>(v.size() - 1);
  const auto lo = static_cast<std::size_t>(pos);
  const std::size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (pos - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

struct Sample {
  int file = 0;
  int person = 0;
  Correspondence c;
};

}  // namespace

int main(int argc, char** argv) {
  const std::string dir = argc > 1 ? argv[1] : "../shared/data/wildtrack";
  std::vector<Calibration> cams;
  for (const char* v : campos::bench::kWildtrackViews) {
    auto c = campos::bench::ImportWildtrackView(dir, v);
    if (!c.ok()) {
      std::fprintf(stderr, "calib_wildtrack: %s: %s\n(is %s the WILDTRACK folder?)\n", v,
                   c.status().message().c_str(), dir.c_str());
      return 1;
    }
    cams.push_back(c.value());
  }
  // Annotations: files 00000000.json .. 00000995.json, every 5th.
  std::vector<std::vector<Sample>> per_view(7);
  int files = 0;
  for (int f = 0; f <= 995; f += 5) {
    char name[64];
    std::snprintf(name, sizeof name, "/annotations_positions/%08d.json", f);
    const std::string text = campos::bench::ReadFile(dir + name);
    if (text.empty()) continue;
    nlohmann::json people = nlohmann::json::parse(text, nullptr, false);
    if (!people.is_array()) continue;
    ++files;
    for (const auto& p : people) {
      const int pos = p["positionID"].get<int>();
      const double x = -3.0 + 0.025 * (pos % 480);
      const double y = -9.0 + 0.025 * (pos / 480);
      for (const auto& view : p["views"]) {
        const int v = view["viewNum"].get<int>();
        const double xmin = view["xmin"].get<double>();
        const double xmax = view["xmax"].get<double>();
        const double ymax = view["ymax"].get<double>();
        if (v < 0 || v > 6 || xmin < 0 || xmax < 0 || ymax < 0) continue;
        // The foot must be in the image: a box cut by the lower edge has no ground contact.
        if (ymax >= 1079) continue;
        per_view[static_cast<std::size_t>(v)].push_back(
            {f, p["personID"].get<int>(), {{(xmin + xmax) / 2, ymax}, {x, y, 0}, ""}});
      }
    }
  }
  std::printf("WILDTRACK, %d annotation files; foot = bottom centre of the annotated box\n\n",
              files);
  std::printf(
      "| view | feet | given: median cm | p90 cm | PnP: centre error cm | rotation error "
      "deg | height error cm | PnP camera: median cm | held out: given median cm | "
      "refit median cm | synthetic 2 px: centre cm / rotation deg |\n"
      "|---|---|---|---|---|---|---|---|---|---|---|\n");
  std::vector<double> synth_centre;
  std::vector<double> synth_rot;
  std::mt19937 rng(11);
  std::normal_distribution<double> noise(0, 2.0);
  std::vector<double> medians;
  std::vector<double> centre_errors;
  std::vector<double> rotation_errors;
  std::vector<double> refit_medians;
  std::map<std::pair<int, int>, std::vector<Eigen::Vector2d>> fused;  // (file, person) -> views
  std::map<std::pair<int, int>, Eigen::Vector2d> truth;
  campos::engine::calib::PointsOptions o;
  o.ransac = true;
  o.ransac_threshold_px = 10.0;
  auto median_error = [](const campos::engine::calib::CameraModel& cam,
                         const std::vector<Correspondence>& points) {
    std::vector<double> e;
    for (const auto& c : points) {
      auto g = cam.BackProjectToPlane(c.pixel, 0);
      if (g.ok()) e.push_back((g->head<2>() - c.world.head<2>()).norm());
    }
    return 100 * Percentile(e, 0.5);
  };
  for (std::size_t v = 0; v < 7; ++v) {
    const Calibration& cal = cams[v];
    std::vector<double> errors;
    std::vector<Correspondence> points;
    std::vector<Correspondence> first_half;
    std::vector<Correspondence> second_half;
    for (const Sample& s : per_view[v]) {
      auto g = cal.camera.BackProjectToPlane(s.c.pixel, 0);
      if (!g.ok()) continue;
      errors.push_back((g->head<2>() - s.c.world.head<2>()).norm());
      fused[{s.file, s.person}].push_back(g->head<2>());
      truth[{s.file, s.person}] = s.c.world.head<2>();
      points.push_back(s.c);
      (s.file < 500 ? first_half : second_half).push_back(s.c);
    }
    // The same world positions projected through the given camera with 2 px of noise: what PnP
    // recovers when the points and the extrinsics agree.
    std::vector<Correspondence> synthetic;
    for (const auto& c : points) {
      auto p = cal.camera.Project(c.world);
      if (p.ok())
        synthetic.push_back({p.value() + Eigen::Vector2d(noise(rng), noise(rng)), c.world, ""});
    }
    auto synth = campos::engine::calib::SolvePose(cal.camera, synthetic, o);
    auto pose = campos::engine::calib::SolvePose(cal.camera, points, o);
    auto refit = campos::engine::calib::SolvePose(cal.camera, first_half, o);
    if (!pose.ok() || !refit.ok() || !synth.ok()) {
      std::fprintf(stderr, "%s: PnP failed: %s %s\n", campos::bench::kWildtrackViews[v],
                   pose.status().message().c_str(), refit.status().message().c_str());
      continue;
    }
    const auto& solved = pose->calibration.camera;
    const double centre_cm = 100 * (solved.Centre() - cal.camera.Centre()).norm();
    const double rot_deg =
        campos::engine::calib::RotationAngleDegrees(solved.rotation, cal.camera.rotation);
    centre_errors.push_back(centre_cm);
    rotation_errors.push_back(rot_deg);
    const double median = 100 * Percentile(errors, 0.5);
    medians.push_back(median);
    refit_medians.push_back(median_error(refit->calibration.camera, second_half));
    synth_centre.push_back(100 * (synth->calibration.camera.Centre() - cal.camera.Centre()).norm());
    synth_rot.push_back(campos::engine::calib::RotationAngleDegrees(
        synth->calibration.camera.rotation, cal.camera.rotation));
    std::printf(
        "| %s | %zu | %.1f | %.1f | %.1f | %.3f | %+.1f | %.1f | %.1f | %.1f | %.1f / %.3f |\n",
        campos::bench::kWildtrackViews[v], errors.size(), median, 100 * Percentile(errors, 0.9),
        centre_cm, rot_deg, 100 * (solved.Centre().z() - cal.camera.Centre().z()),
        median_error(solved, points), median_error(cal.camera, second_half), refit_medians.back(),
        synth_centre.back(), synth_rot.back());
  }
  std::vector<double> fused_errors;
  for (const auto& [key, xy] : fused) {
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    for (const auto& p : xy) mean += p;
    mean /= static_cast<double>(xy.size());
    fused_errors.push_back((mean - truth[key]).norm());
  }
  std::printf("\nrefit on files 0-495, scored on 500-995: per-view medians %.1f .. %.1f cm\n",
              *std::min_element(refit_medians.begin(), refit_medians.end()),
              *std::max_element(refit_medians.begin(), refit_medians.end()));
  std::printf(
      "given calibration: per-view back-projection medians: %.1f .. %.1f cm (README baseline 7-12 "
      "cm)\n",
      *std::min_element(medians.begin(), medians.end()),
      *std::max_element(medians.begin(), medians.end()));
  if (!centre_errors.empty()) {
    std::printf("PnP worst view: centre %.1f cm (target 15), rotation %.3f deg (target 0.3)\n",
                *std::max_element(centre_errors.begin(), centre_errors.end()),
                *std::max_element(rotation_errors.begin(), rotation_errors.end()));
  }
  std::printf(
      "synthetic (given camera, 2 px noise) worst view: centre %.1f cm, rotation %.3f deg\n",
      *std::max_element(synth_centre.begin(), synth_centre.end()),
      *std::max_element(synth_rot.begin(), synth_rot.end()));
  std::printf(
      "naive mean of the views: median %.1f cm, p90 %.1f cm over %zu people-frames "
      "(README: 8.1, 17.5)\n",
      100 * Percentile(fused_errors, 0.5), 100 * Percentile(fused_errors, 0.9),
      fused_errors.size());
  return 0;
}
