#include "server/cli/fuse_command.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <map>
#include <utility>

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
#include "server/cli/flags.hpp"
#include "server/cli/offline_io.hpp"

namespace campos::server::cli {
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

// Everything the flags set.
struct FuseOptions {
  std::string site_path;
  std::string detections_dir;
  std::string out_path;
  double fps = 10;
  int min_hits = 1;
  double world_min_hits = engine::fuse::FusionOptions{}.min_hits;  // a number, cast as before
  engine::pipeline::ObservationOptions observation;
  engine::fuse::ReportOptions report;
  engine::fuse::CoverageOptions coverage;
  engine::fuse::FusionOptions fusion;
};

void DeclareFlags(Flags* flags, FuseOptions* o) {
  flags->Text("--site", "needs a value", &o->site_path);
  flags->Text("--detections", "needs a value", &o->detections_dir);
  flags->Text("--out", "needs a value", &o->out_path);
  flags->Number("--fps", "must be above 0 and at most 1000", &o->fps,
                [](double v) { return v > 0 && v <= 1000; });
  flags->Number("--foot-sigma", "must be a positive number of pixels",
                &o->observation.foot_sigma_px, [](double v) { return v > 0 && v < 1000; });
  flags->Number("--foot-sigma-rel", "must be from 0 to below 1 (of the box height)",
                &o->observation.foot_sigma_rel, [](double v) { return v >= 0 && v < 1; });
  flags->Number("--upright", "needs a height in metres (0: off)", &o->observation.upright_height_m,
                [](double v) { return v >= 0 && v < 10; });
  flags->Number("--min-views", "must be from 1 to 100", &o->report.min_views,
                [](int v) { return v >= 1 && v <= 100; });
  flags->Number("--held-sigma", "must be above 0 and at most 100 metres",
                &o->report.held_max_sigma_m, [](double v) { return v > 0 && v <= 100; });
  flags->Number("--min-person-px", "must be from 1 to 10000 pixels", &o->coverage.min_person_px,
                [](double v) {
                  engine::fuse::CoverageOptions c;
                  c.min_person_px = v;
                  std::string why;
                  return c.IsValid(&why);
                });
  flags->Number("--hold", "must be from 0 to 3600 seconds", &o->report.hold_s,
                [](double v) { return v >= 0 && v <= 3600; });
  flags->Number("--min-hits", "must be from 1 to 100", &o->min_hits,
                [](int v) { return v >= 1 && v <= 100; });
  // Fusion's own options: any number here, FusionOptions::IsValid judges them together.
  engine::fuse::FusionOptions& f = o->fusion;
  for (auto [name, into] :
       {std::pair{"--body-sigma", &f.body_sigma_m},
        std::pair{"--acceleration", &f.acceleration_sigma},
        std::pair{"--merge-chi2", &f.merge_chi2}, std::pair{"--gate-chi2", &f.gate_chi2},
        std::pair{"--sticky-chi2", &f.sticky_gate_chi2},
        std::pair{"--recover-chi2", &f.recover_chi2},
        std::pair{"--distance-weight", &f.distance_weight},
        std::pair{"--world-min-hits", &o->world_min_hits}}) {
    flags->Number(name, "needs a number", into);
  }
}

// What the run counts, for the summary line.
struct FuseCounts {
  long refused = 0;  // foot points above the horizon or too far
  long clipped = 0;  // boxes cut by the image's edge
  long outside = 0;  // points outside the site's bounds
};

// One camera's stages: its tracker and the positioning through its calibration.
struct CameraStages {
  engine::track::Tracker tracker;
  engine::position::GroundPositioner positioner;
};

engine::Result<std::vector<CameraStages>> MakeStages(const std::vector<Camera>& cameras,
                                                     int min_hits) {
  engine::track::TrackerOptions track_options;
  track_options.min_hits = min_hits;
  std::vector<CameraStages> stages;
  for (const Camera& c : cameras) {
    engine::position::PositionOptions position_options;
    position_options.pixel_sigma_px = 1;  // scaled per observation (ObserveBox)
    auto p = engine::position::GroundPositioner::Create(c.calibration, position_options);
    if (!p.ok()) return engine::InvalidArgument(c.name + ": " + p.status().message());
    stages.push_back({engine::track::Tracker(track_options), p.value()});
  }
  return stages;
}

// The frames any camera has detections in; [1, 0] (none) when there are none.
std::pair<long, long> FrameSpan(const std::vector<Camera>& cameras) {
  long first = std::numeric_limits<long>::max();
  long last = std::numeric_limits<long>::min();
  for (const Camera& c : cameras) {
    if (c.boxes.empty()) continue;
    first = std::min(first, c.boxes.begin()->first);
    last = std::max(last, c.boxes.rbegin()->first);
  }
  if (first > last) return {1, 0};  // no detections at all: nothing to fuse, an empty output
  return {first, last};
}

// One camera's scan of a frame: its tracks updated by a detection now, on the ground.
// `id`: the camera's index in the site, its id for fusion.
std::vector<engine::fuse::WorldObservation> Observe(const Camera& cam, std::int64_t id,
                                                    CameraStages* stages, const FuseOptions& o,
                                                    const Bounds& bounds, long frame, double t,
                                                    FuseCounts* counts) {
  auto it = cam.boxes.find(frame);
  const std::vector<cv::Rect2f> none;
  const std::vector<cv::Rect2f>& boxes = it == cam.boxes.end() ? none : it->second;
  std::vector<engine::fuse::WorldObservation> scan;
  for (const auto& tr : stages->tracker.Update(boxes)) {
    // The measured box, not the camera filter's estimate: the filtering is fusion's, on the
    // ground, where all cameras' evidence meets. Tracks not updated by a detection now
    // (coasting, standing) give no observation.
    if (tr.detection < 0) continue;
    bool was_clipped = false;
    bool was_refused = false;
    auto obs = engine::pipeline::ObserveBox(stages->positioner, o.observation,
                                            boxes[static_cast<std::size_t>(tr.detection)], tr.id,
                                            id, t, &was_clipped, &was_refused);
    counts->clipped += was_clipped;
    counts->refused += was_refused;
    if (!obs) continue;
    if (!bounds.Contains(obs->xy_m)) {
      ++counts->outside;
      continue;
    }
    scan.push_back(std::move(*obs));
  }
  return scan;
}

// Rows frame,id,x,y,cov_xx,cov_xy,cov_yy,cameras (the cameras' names, sorted, joined by ';';
// fusion knows a camera by its index in the site).
void WriteRows(std::ostream& out, long frame, const std::vector<engine::fuse::WorldTrack>& tracks,
               const std::vector<Camera>& cameras) {
  for (const auto& w : tracks) {
    std::vector<std::string> seen_by;
    for (std::int64_t k : w.cameras) seen_by.push_back(cameras[static_cast<std::size_t>(k)].name);
    std::sort(seen_by.begin(), seen_by.end());
    std::string names;
    for (const auto& n : seen_by) names += (names.empty() ? "" : ";") + n;
    char line[256];
    std::snprintf(line, sizeof line, "%ld,%ld,%.4f,%.4f,%.6g,%.6g,%.6g,", frame, w.id, w.xy_m.x(),
                  w.xy_m.y(), w.covariance_m2(0, 0), w.covariance_m2(0, 1), w.covariance_m2(1, 1));
    out << line << names << "\n";
  }
}

}  // namespace

int RunFuse(const std::vector<std::string>& args) {
  FuseOptions o;
  Flags flags("fuse", kUsage);
  DeclareFlags(&flags, &o);
  if (auto exit = flags.ParseOrExit(args)) return *exit;
  o.fusion.min_hits = static_cast<int>(o.world_min_hits);
  if (o.site_path.empty() || o.detections_dir.empty()) {
    return flags.UsageError("--site and --detections are required");
  }
  Bounds bounds;
  auto cameras = LoadSite(o.site_path, o.detections_dir, &bounds);
  if (!cameras.ok()) return Fail(cameras.status().message());
  auto stages = MakeStages(*cameras, o.min_hits);
  if (!stages.ok()) return Fail(stages.status().message());
  const auto [first, last] = FrameSpan(*cameras);
  RowOutput output;
  if (engine::Status s = output.Open(o.out_path); !s.ok()) return Fail(s.message());
  std::ostream& out = output.stream();
  std::string why;
  if (!o.fusion.IsValid(&why)) return flags.UsageError(why);
  engine::fuse::WorldTracker world(o.fusion);
  // How many cameras see a person at a ground point (coverage.hpp).
  std::vector<engine::fuse::CameraCoverage> views;
  for (const Camera& c : *cameras) views.emplace_back(c.calibration, 0.0, o.coverage);
  const engine::fuse::CoverageFn covering = [&](const Eigen::Vector2d& xy) {
    return engine::fuse::CountSeeing(views, xy);
  };
  FuseCounts counts;
  for (long frame = first; frame <= last; ++frame) {
    const double t = static_cast<double>(frame - 1) / o.fps;
    for (std::size_t k = 0; k < cameras->size(); ++k) {
      world.AddScan(Observe((*cameras)[k], static_cast<std::int64_t>(k), &(*stages)[k], o, bounds,
                            frame, t, &counts));
    }
    WriteRows(out, frame, engine::fuse::SelectReported(world.Tracks(t), t, covering, o.report),
              *cameras);
  }
  out.flush();
  std::fprintf(stderr,
               "campos fuse: %zu cameras, frames %ld-%ld, %ld world tracks, %ld observations, "
               "%ld foot points refused (above the horizon or too far), %ld boxes cut by the "
               "image edge, %ld points outside the site's bounds; %ld tracks merged, %ld "
               "observations recovered a drifted track\n",
               cameras->size(), first, last, world.stats().tracks_confirmed,
               world.stats().observations, counts.refused, counts.clipped, counts.outside,
               world.stats().merged, world.stats().recovered);
  return out ? 0 : 1;
}

}  // namespace campos::server::cli
