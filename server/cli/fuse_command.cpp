#include "server/cli/fuse_command.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <map>

#include <nlohmann/json.hpp>

#include "api/calibration_json.hpp"
#include "engine/eval/mot_metrics.hpp"
#include "engine/fuse/coverage.hpp"
#include "engine/fuse/reporting.hpp"
#include "engine/fuse/world_tracker.hpp"
#include "engine/pipeline/camera_pipeline.hpp"
#include "engine/position/ground_positioner.hpp"
#include "engine/track/tracker.hpp"
#include "server/cli/config.hpp"  // ReadTextFile
#include "server/cli/offline_io.hpp"

namespace campos::server {
namespace {

constexpr const char* kUsage =
    "Usage: campos fuse --site SITE.json --detections DIR [--fps F] [--min-hits N]\n"
    "                   [--foot-sigma PX] [--foot-sigma-rel R] [--upright H] [--min-views N]\n"
    "                   [--hold S] [--held-sigma M] [--min-person-px PX] [--out WORLD.csv]\n\n"
    "Each camera's detections (DIR/<camera>.txt, MOT detection rows frame,-1,left,top,width,\n"
    "height,score,...; frames synchronised across cameras) pass the camera's tracker and\n"
    "positioning (the bottom centre of a box is its foot, the top its head), then fusion across\n"
    "cameras (the paper's similarity with Mahalanobis gating, a Kalman filter on the ground).\n"
    "Writes rows frame,id,x,y,cov_xx,cov_xy,cov_yy,cameras (metres; cameras joined by ';') for\n"
    "the world tracks seen at each frame.\n\n"
    "SITE.json: {\"cameras\": [{\"name\": \"cam1\", \"calibration\": {...}} or\n"
    "                         {\"name\": \"cam1\", \"calibration_file\": \"cam1.json\"}, ...]}\n"
    "(calibration files relative to SITE.json; `campos simulate` writes one). An optional\n"
    "\"bounds\": {\"x\": [min, max], \"y\": [min, max]} drops points off the site.\n\n"
    "Options:\n"
    "  --site SITE.json     the cameras and their calibrations\n"
    "  --detections DIR     one detection file per camera\n"
    "  --fps F              frames a second (default 10; WILDTRACK's annotations: 2)\n"
    "  --min-hits N         hits that confirm a camera's local track (default 1: the given\n"
    "                       detections are trusted; fusion confirms across cameras)\n"
    "  --foot-sigma PX      the foot pixel's standard deviation, which sizes each ground\n"
    "                       point's covariance (default 1)\n"
    "  --foot-sigma-rel R   or, when larger, R times the box's side: each edge errs by R\n"
    "                       times the box's width (left, right) or height (top, bottom)\n"
    "                       (default 0)\n"
    "  --upright H          also position each target from its head (the box's top) on the\n"
    "                       plane H metres up, known to 0.1 m, combined with the foot by\n"
    "                       their covariances (default 1.7, a person; 0: the foot alone)\n"
    "  --min-views N        report a track seen by fewer than N cameras only where fewer\n"
    "                       than N cameras can see (default 2), or when two cameras saw\n"
    "                       it together within the hold\n"
    "  --hold S             how long two cameras' seeing a track together vouches for it\n"
    "                       while only one sees it (default 2; 0: not at all); what one\n"
    "                       camera alone reports must have a person's height (1.3-2.2 m)\n"
    "  --held-sigma M       a held track's largest standard deviation (default 0.15 m)\n"
    "  --min-person-px PX   a camera can see where a person 1.7 m tall is at least PX\n"
    "                       pixels tall in its image (default 30)\n"
    "  --out WORLD.csv      write the rows there (default: standard output)\n"
    "  --body-sigma M, --acceleration A, --gate-chi2 X, --sticky-chi2 X, --recover-chi2 X,\n"
    "  --merge-chi2 X, --distance-weight W, --world-min-hits N\n"
    "                       fusion's options, documented in engine/fuse/world_tracker.hpp\n";

int UsageError(const std::string& message) { return CommandUsageError("fuse", "fuse", message); }

int Fail(const std::string& message) {
  std::fprintf(stderr, "campos fuse: %s\n", message.c_str());
  return 1;
}

// The site's ground area ({"bounds": {"x": [min, max], "y": [min, max]}}, metres): observations
// outside it are nobody the site tracks (a false detection, a point far beyond the ground).
struct Bounds {
  bool set = false;
  double x0 = 0, x1 = 0, y0 = 0, y1 = 0;
  bool Contains(const Eigen::Vector2d& p) const {
    return !set || (p.x() >= x0 && p.x() <= x1 && p.y() >= y0 && p.y() <= y1);
  }
};

struct Camera {
  std::string name;
  engine::calib::Calibration calibration;
  std::map<long, std::vector<cv::Rect2f>> boxes;  // frame -> detections
};

engine::Result<std::vector<Camera>> LoadSite(const std::string& site_path,
                                             const std::string& detections_dir, Bounds* bounds) {
  auto text = ReadTextFile(site_path);
  if (!text.ok()) return text.status();
  nlohmann::json site = nlohmann::json::parse(text.value(), nullptr, false);
  if (site.is_discarded() || !site.is_object() || !site.contains("cameras") ||
      !site["cameras"].is_array() || site["cameras"].empty()) {
    return engine::InvalidArgument(site_path + ": expected {\"cameras\": [...]} (see --help)");
  }
  if (site.contains("bounds")) {
    const auto& b = site["bounds"];
    auto range = [&](const char* axis, double* lo, double* hi) {
      if (!b.is_object() || !b.contains(axis) || !b[axis].is_array() || b[axis].size() != 2 ||
          !b[axis][0].is_number() || !b[axis][1].is_number()) {
        return false;
      }
      *lo = b[axis][0].get<double>();
      *hi = b[axis][1].get<double>();
      return *lo < *hi;
    };
    if (!range("x", &bounds->x0, &bounds->x1) || !range("y", &bounds->y0, &bounds->y1)) {
      return engine::InvalidArgument(site_path +
                                     ": bounds must be {\"x\": [min, max], \"y\": [min, max]}");
    }
    bounds->set = true;
  }
  const std::filesystem::path base = std::filesystem::path(site_path).parent_path();
  std::vector<Camera> cameras;
  for (std::size_t i = 0; i < site["cameras"].size(); ++i) {
    const auto& c = site["cameras"][i];
    const std::string where = site_path + ": /cameras/" + std::to_string(i);
    if (!c.is_object() || !c.contains("name") || !c["name"].is_string() ||
        c["name"].get<std::string>().empty()) {
      return engine::InvalidArgument(where + ": each camera needs a name");
    }
    Camera cam;
    cam.name = c["name"].get<std::string>();
    nlohmann::json cal;
    if (c.contains("calibration")) {
      cal = c["calibration"];
    } else if (c.contains("calibration_file") && c["calibration_file"].is_string()) {
      auto file = ReadTextFile((base / c["calibration_file"].get<std::string>()).string());
      if (!file.ok()) return file.status();
      cal = nlohmann::json::parse(file.value(), nullptr, false);
    } else {
      return engine::InvalidArgument(where + ": needs calibration or calibration_file");
    }
    std::vector<api::FieldError> errors;
    auto parsed = api::ParseCalibration(cal, &errors);
    if (!parsed) {
      std::string what = where + " (" + cam.name + "): not a campos calibration:";
      for (const auto& e : errors) what += " " + e.field + ": " + e.detail + ";";
      return engine::InvalidArgument(what);
    }
    cam.calibration = *parsed;
    const std::string det_path = (std::filesystem::path(detections_dir) / (cam.name + ".txt"));
    auto det_text = ReadTextFile(det_path);
    if (!det_text.ok()) return det_text.status();
    auto rows = engine::eval::ParseMot(det_text.value());
    if (!rows.ok()) return engine::InvalidArgument(det_path + ": " + rows.status().message());
    for (const auto& r : rows.value()) cam.boxes[r.frame].push_back(r.box);
    cameras.push_back(std::move(cam));
  }
  return cameras;
}

}  // namespace

int RunFuse(const std::vector<std::string>& args) {
  std::string site_path;
  std::string detections_dir;
  std::string out_path;
  double fps = 10;
  int min_hits = 1;
  engine::pipeline::ObservationOptions observation;
  double& foot_sigma_px = observation.foot_sigma_px;
  double& foot_sigma_rel = observation.foot_sigma_rel;
  double& upright_height = observation.upright_height_m;
  engine::fuse::ReportOptions report;
  engine::fuse::CoverageOptions coverage;
  engine::fuse::FusionOptions fusion;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "-h" || a == "--help") {
      std::fputs(kUsage, stdout);
      return 0;
    }
    if (i + 1 >= args.size()) return UsageError("option '" + a + "' needs a value");
    const std::string& v = args[++i];
    char* end = nullptr;
    if (a == "--site") {
      site_path = v;
    } else if (a == "--detections") {
      detections_dir = v;
    } else if (a == "--out") {
      out_path = v;
    } else if (a == "--fps") {
      fps = std::strtod(v.c_str(), &end);
      if (end == v.c_str() || *end != '\0' || !(fps > 0 && fps <= 1000)) {
        return UsageError("--fps must be above 0 and at most 1000");
      }
    } else if (a == "--foot-sigma") {
      foot_sigma_px = std::strtod(v.c_str(), &end);
      if (end == v.c_str() || *end != '\0' || !(foot_sigma_px > 0 && foot_sigma_px < 1000)) {
        return UsageError("--foot-sigma must be a positive number of pixels");
      }
    } else if (a == "--body-sigma" || a == "--acceleration" || a == "--merge-chi2" ||
               a == "--gate-chi2" || a == "--distance-weight" || a == "--sticky-chi2" ||
               a == "--recover-chi2" || a == "--world-min-hits") {
      const double x = std::strtod(v.c_str(), &end);
      if (end == v.c_str() || *end != '\0') return UsageError(a + " needs a number");
      if (a == "--world-min-hits") {
        fusion.min_hits = static_cast<int>(x);
        continue;
      }
      (a == "--body-sigma"     ? fusion.body_sigma_m
       : a == "--acceleration" ? fusion.acceleration_sigma
       : a == "--merge-chi2"   ? fusion.merge_chi2
       : a == "--gate-chi2"    ? fusion.gate_chi2
       : a == "--sticky-chi2"  ? fusion.sticky_gate_chi2
       : a == "--recover-chi2" ? fusion.recover_chi2
                               : fusion.distance_weight) = x;
    } else if (a == "--foot-sigma-rel") {
      foot_sigma_rel = std::strtod(v.c_str(), &end);
      if (end == v.c_str() || *end != '\0' || !(foot_sigma_rel >= 0 && foot_sigma_rel < 1)) {
        return UsageError("--foot-sigma-rel must be from 0 to below 1 (of the box height)");
      }
    } else if (a == "--upright") {
      upright_height = std::strtod(v.c_str(), &end);
      if (end == v.c_str() || *end != '\0' || !(upright_height >= 0 && upright_height < 10)) {
        return UsageError("--upright needs a height in metres (0: off)");
      }
    } else if (a == "--min-views") {
      report.min_views = static_cast<int>(std::strtol(v.c_str(), &end, 10));
      if (end == v.c_str() || *end != '\0' || report.min_views < 1 || report.min_views > 100) {
        return UsageError("--min-views must be from 1 to 100");
      }
    } else if (a == "--held-sigma") {
      report.held_max_sigma_m = std::strtod(v.c_str(), &end);
      if (end == v.c_str() || *end != '\0' ||
          !(report.held_max_sigma_m > 0 && report.held_max_sigma_m <= 100)) {
        return UsageError("--held-sigma must be above 0 and at most 100 metres");
      }
    } else if (a == "--min-person-px") {
      coverage.min_person_px = std::strtod(v.c_str(), &end);
      std::string why;
      if (end == v.c_str() || *end != '\0' || !coverage.IsValid(&why)) {
        return UsageError("--min-person-px must be from 1 to 10000 pixels");
      }
    } else if (a == "--hold") {
      report.hold_s = std::strtod(v.c_str(), &end);
      if (end == v.c_str() || *end != '\0' || !(report.hold_s >= 0 && report.hold_s <= 3600)) {
        return UsageError("--hold must be from 0 to 3600 seconds");
      }
    } else if (a == "--min-hits") {
      min_hits = static_cast<int>(std::strtol(v.c_str(), &end, 10));
      if (end == v.c_str() || *end != '\0' || min_hits < 1 || min_hits > 100) {
        return UsageError("--min-hits must be from 1 to 100");
      }
    } else {
      return UsageError("unknown option '" + a + "'");
    }
  }
  if (site_path.empty() || detections_dir.empty()) {
    return UsageError("--site and --detections are required");
  }
  Bounds bounds;
  auto cameras = LoadSite(site_path, detections_dir, &bounds);
  if (!cameras.ok()) return Fail(cameras.status().message());

  std::vector<engine::track::Tracker> trackers;
  std::vector<engine::position::GroundPositioner> positioners;
  engine::track::TrackerOptions track_options;
  track_options.min_hits = min_hits;
  long first = std::numeric_limits<long>::max();  // the frames any camera has detections in
  long last = std::numeric_limits<long>::min();
  for (const Camera& c : cameras.value()) {
    trackers.emplace_back(track_options);
    engine::position::PositionOptions position_options;
    position_options.pixel_sigma_px = 1;  // scaled per observation below
    auto p = engine::position::GroundPositioner::Create(c.calibration, position_options);
    if (!p.ok()) return Fail(c.name + ": " + p.status().message());
    positioners.push_back(p.value());
    if (!c.boxes.empty()) {
      first = std::min(first, c.boxes.begin()->first);
      last = std::max(last, c.boxes.rbegin()->first);
    }
  }
  if (first > last) {  // no detections at all: nothing to fuse, an empty output
    first = 1;
    last = 0;
  }
  RowOutput output;
  if (engine::Status s = output.Open(out_path); !s.ok()) return Fail(s.message());
  std::ostream& out = output.stream();
  std::string why;
  if (!fusion.IsValid(&why)) return UsageError(why);
  engine::fuse::WorldTracker world(fusion);
  // How many cameras see a person at a ground point (coverage.hpp).
  std::vector<engine::fuse::CameraCoverage> views;
  for (const Camera& c : *cameras) views.emplace_back(c.calibration, 0.0, coverage);
  const engine::fuse::CoverageFn covering = [&](const Eigen::Vector2d& xy) {
    return engine::fuse::CountSeeing(views, xy);
  };
  long refused = 0;
  long clipped = 0;
  long outside = 0;
  for (long frame = first; frame <= last; ++frame) {
    const double t = static_cast<double>(frame - 1) / fps;
    for (std::size_t k = 0; k < cameras->size(); ++k) {
      const Camera& cam = (*cameras)[k];
      auto it = cam.boxes.find(frame);
      const std::vector<cv::Rect2f> none;
      const std::vector<cv::Rect2f>& boxes = it == cam.boxes.end() ? none : it->second;
      auto tracks = trackers[k].Update(boxes);
      std::vector<engine::fuse::WorldObservation> scan;
      for (const auto& tr : tracks) {
        // The measured box, not the camera filter's estimate: the filtering is fusion's, on the
        // ground, where all cameras' evidence meets. Tracks not updated by a detection now
        // (coasting, standing) give no observation.
        if (tr.detection < 0) continue;
        bool was_clipped = false;
        bool was_refused = false;
        auto o = engine::pipeline::ObserveBox(
            positioners[k], observation, boxes[static_cast<std::size_t>(tr.detection)], tr.id,
            static_cast<std::int64_t>(k), t, &was_clipped, &was_refused);
        clipped += was_clipped;
        refused += was_refused;
        if (!o) continue;
        if (!bounds.Contains(o->xy_m)) {
          ++outside;
          continue;
        }
        scan.push_back(std::move(*o));
      }
      world.AddScan(scan);
    }
    for (const auto& w : engine::fuse::SelectReported(world.Tracks(t), t, covering, report)) {
      // Fusion knows a camera by its index here; the output names it, in the names' order.
      std::vector<std::string> seen_by;
      for (std::int64_t k : w.cameras)
        seen_by.push_back((*cameras)[static_cast<std::size_t>(k)].name);
      std::sort(seen_by.begin(), seen_by.end());
      std::string names;
      for (const auto& n : seen_by) names += (names.empty() ? "" : ";") + n;
      char line[256];
      std::snprintf(line, sizeof line, "%ld,%ld,%.4f,%.4f,%.6g,%.6g,%.6g,", frame, w.id, w.xy_m.x(),
                    w.xy_m.y(), w.covariance_m2(0, 0), w.covariance_m2(0, 1),
                    w.covariance_m2(1, 1));
      out << line << names << "\n";
    }
  }
  out.flush();
  std::fprintf(stderr,
               "campos fuse: %zu cameras, frames %ld-%ld, %ld world tracks, %ld observations, "
               "%ld foot points refused (above the horizon or too far), %ld boxes cut by the "
               "image edge, %ld points outside the site's bounds; %ld tracks merged, %ld "
               "observations recovered a drifted track\n",
               cameras->size(), first, last, world.stats().tracks_confirmed,
               world.stats().observations, refused, clipped, outside, world.stats().merged,
               world.stats().recovered);
  return out ? 0 : 1;
}

}  // namespace campos::server
