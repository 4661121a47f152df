// The engine on a simulated scene, whose ground truth is exact: per camera, the detector's
// precision, recall and F1 at IoU 0.5 (engine/eval/detection_metrics), the tracker's MOTA and
// IDF1 (engine/eval/mot_metrics), and the world position error of the detections' foot pixels
// through the camera's exact calibration (engine/position/ground_positioner) as a function of
// the ground distance from the camera, beside the error of the true boxes' bottom centres (what
// the geometry alone costs: the soles are not a point, and a box's bottom centre is not the point
// between the feet). Boxes cut by the image's edges are left out of the position errors. Prints
// the tables and draws the error against distance into a PNG.
//   sim_accuracy [OUT.png] [key=value ...]
// Keys: cameras (4), targets (5), seconds (90), fps (10), size (640x480), seed (1), warmup
// (frames fed but not scored, 50), model (ours | mog2), shadow (as campos detect --shadow; both),
// shadow_strength (0.45; 0: no cast shadows), sun_elevation (50 degrees), dump (a directory:
// every 25th frame of each camera with the true boxes green, the detections red, and the mask),
// ncc, texture, window (the texture shadow test's, engine/detect/shadow.hpp), colour (1, the
// default: our model in colour; 0: grey), radius (our model's grey R), analysis (the working
// size's longer side, as the camera option analysis_long_side: the detector runs on the frames
// scaled down by that whole factor and its boxes are scaled back; 0, the default: full size).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "engine/detect/detector.hpp"
#include "engine/eval/detection_metrics.hpp"
#include "engine/eval/mot_metrics.hpp"
#include "engine/pipeline/frame_detector.hpp"
#include "engine/position/ground_positioner.hpp"
#include "engine/sim/live_scene.hpp"
#include "engine/track/tracker.hpp"

using namespace campos::engine;

namespace {

constexpr double kBins[] = {0, 5, 10, 15, 20, 30};  // ground distance from the camera, metres
constexpr int kBinCount = 5;

struct Errors {
  std::vector<double> by_bin[kBinCount];
  void Add(double distance, double error) {
    for (int b = 0; b < kBinCount; ++b) {
      if (distance >= kBins[b] && distance < kBins[b + 1]) by_bin[b].push_back(error);
    }
  }
};

double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(q * (v.size() - 1) + 0.5)];
}

// Greedy one-to-one matching by IoU (>= min_iou), best pairs first: pairs (detection, truth).
std::vector<std::pair<int, int>> Match(const std::vector<cv::Rect2f>& detections,
                                       const std::vector<sim::TargetTruth>& truth, double min_iou) {
  struct Pair {
    double iou;
    int d, t;
  };
  std::vector<Pair> pairs;
  for (std::size_t d = 0; d < detections.size(); ++d) {
    for (std::size_t t = 0; t < truth.size(); ++t) {
      const double iou = eval::IoU(detections[d], truth[t].box_px);
      if (iou >= min_iou) pairs.push_back({iou, static_cast<int>(d), static_cast<int>(t)});
    }
  }
  std::sort(pairs.begin(), pairs.end(), [](const Pair& a, const Pair& b) {
    if (a.iou != b.iou) return a.iou > b.iou;
    return a.d != b.d ? a.d < b.d : a.t < b.t;
  });
  std::vector<bool> used_d(detections.size()), used_t(truth.size());
  std::vector<std::pair<int, int>> out;
  for (const Pair& p : pairs) {
    if (used_d[static_cast<std::size_t>(p.d)] || used_t[static_cast<std::size_t>(p.t)]) continue;
    used_d[static_cast<std::size_t>(p.d)] = used_t[static_cast<std::size_t>(p.t)] = true;
    out.emplace_back(p.d, p.t);
  }
  return out;
}

// The box reaches the image's left, right or bottom edge.
bool Cut(const cv::Rect2f& box, cv::Size size) {
  return box.x <= 0 || box.x + box.width >= size.width - 1.5f ||
         box.y + box.height >= size.height - 1.5f;
}

struct CameraResult {
  std::string name;
  double height_m = 0;
  long scored_frames = 0;
  long truth_boxes = 0;
  eval::DetectionCounts all;
  eval::DetectionCounts visible;  // truths with visibility >= 0.5
  eval::MotMetrics mot;
  double detect_ms = 0;
  Errors detected;    // from the detections' foot pixels
  Errors true_boxes;  // from the true boxes' bottom centres
};

void Plot(const std::vector<CameraResult>& results, const std::string& path) {
  const cv::Size size(900, 560);
  const cv::Rect area(80, 40, 760, 440);
  cv::Mat img(size, CV_8UC3, cv::Scalar(255, 255, 255));
  double max_error = 0.2;
  for (const CameraResult& r : results) {
    for (int b = 0; b < kBinCount; ++b) {
      const double e = Quantile(r.detected.by_bin[b], 0.5);
      if (std::isfinite(e)) max_error = std::max(max_error, e);
      const double t = Quantile(r.true_boxes.by_bin[b], 0.5);
      if (std::isfinite(t)) max_error = std::max(max_error, t);
    }
  }
  max_error = std::ceil(max_error * 10 * 1.1) / 10;
  auto at = [&](double distance, double error) {
    return cv::Point(area.x + static_cast<int>(area.width * distance / kBins[kBinCount]),
                     area.y + area.height - static_cast<int>(area.height * error / max_error));
  };
  const cv::Scalar grey(200, 200, 200), black(0, 0, 0);
  for (int i = 0; i <= 6; ++i) {
    const double d = kBins[kBinCount] * i / 6;
    cv::line(img, at(d, 0), at(d, max_error), grey, 1);
    char label[16];
    std::snprintf(label, sizeof label, "%.0f", d);
    cv::putText(img, label, at(d, 0) + cv::Point(-8, 22), cv::FONT_HERSHEY_SIMPLEX, 0.5, black, 1,
                cv::LINE_AA);
  }
  for (int i = 0; i <= 5; ++i) {
    const double e = max_error * i / 5;
    cv::line(img, at(0, e), at(kBins[kBinCount], e), grey, 1);
    char label[16];
    std::snprintf(label, sizeof label, "%.2f", e);
    cv::putText(img, label, at(0, e) + cv::Point(-55, 5), cv::FONT_HERSHEY_SIMPLEX, 0.5, black, 1,
                cv::LINE_AA);
  }
  cv::rectangle(img, area, black, 1);
  cv::putText(img, "ground distance from the camera (m)", cv::Point(area.x + 250, size.height - 20),
              cv::FONT_HERSHEY_SIMPLEX, 0.55, black, 1, cv::LINE_AA);
  cv::putText(img, "median position error (m): detections (solid), true boxes (thin)",
              cv::Point(area.x, 25), cv::FONT_HERSHEY_SIMPLEX, 0.55, black, 1, cv::LINE_AA);
  const cv::Scalar colours[] = {{200, 60, 30},  {30, 140, 30}, {30, 30, 210},
                                {160, 40, 160}, {0, 150, 200}, {120, 120, 0}};
  for (std::size_t c = 0; c < results.size(); ++c) {
    const cv::Scalar colour = colours[c % 6];
    for (int which = 0; which < 2; ++which) {
      const Errors& errors = which == 0 ? results[c].detected : results[c].true_boxes;
      cv::Point last(-1, -1);
      for (int b = 0; b < kBinCount; ++b) {
        const double e = Quantile(errors.by_bin[b], 0.5);
        if (!std::isfinite(e) || errors.by_bin[b].size() < 5) continue;
        const cv::Point p = at(0.5 * (kBins[b] + kBins[b + 1]), e);
        cv::circle(img, p, which == 0 ? 4 : 2, colour, cv::FILLED, cv::LINE_AA);
        if (last.x >= 0) cv::line(img, last, p, colour, which == 0 ? 2 : 1, cv::LINE_AA);
        last = p;
      }
    }
    const cv::Point legend(area.x + 15, area.y + 20 + 22 * static_cast<int>(c));
    cv::line(img, legend, legend + cv::Point(25, 0), colour, 2, cv::LINE_AA);
    char label[64];
    std::snprintf(label, sizeof label, "%s (%.1f m up)", results[c].name.c_str(),
                  results[c].height_m);
    cv::putText(img, label, legend + cv::Point(32, 5), cv::FONT_HERSHEY_SIMPLEX, 0.5, black, 1,
                cv::LINE_AA);
  }
  if (cv::imwrite(path, img)) std::printf("plot: %s\n", path.c_str());
}

// The keys (key=value arguments, with their defaults) and the plot's path (the one other argument).
std::map<std::string, std::string> ParseKeys(int argc, char** argv, std::string* plot_path) {
  std::string& plot = *plot_path;
  std::map<std::string, std::string> keys = {{"cameras", "4"},
                                             {"targets", "5"},
                                             {"seconds", "90"},
                                             {"fps", "10"},
                                             {"seed", "1"},
                                             {"warmup", "50"},
                                             {"size", "640x480"},
                                             {"model", "ours"},
                                             {"shadow", "both"},
                                             {"shadow_strength", "0.45"},
                                             {"sun_elevation", "50"},
                                             {"dump", ""},
                                             {"ncc", ""},
                                             {"texture", ""},
                                             {"window", ""},
                                             {"colour", "1"},
                                             {"radius", ""},
                                             {"analysis", ""},
                                             {"close", ""}};
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const std::size_t eq = a.find('=');
    if (eq == std::string::npos) {
      plot = a;
    } else {
      keys[a.substr(0, eq)] = a.substr(eq + 1);
    }
  }
  return keys;
}

// The detector the keys ask for (model, shadow test and their settings).
campos::engine::Result<std::unique_ptr<detect::Detector>> MakeDetector(
    std::map<std::string, std::string>& keys) {
  detect::VibeOptions vibe;
  vibe.colour = keys["colour"] == "1";
  if (!keys["radius"].empty()) vibe.radius = std::stoi(keys["radius"]);
  auto model = detect::CreateBackgroundModel(keys["model"], vibe, {});
  auto shadow = detect::ParseShadowTest(keys["shadow"]);
  if (!model.ok() || !shadow.ok()) {
    return campos::engine::InvalidArgument("bad model or shadow test");
  }
  detect::DetectorOptions options;
  options.shadow = *shadow;
  if (!keys["ncc"].empty()) options.texture.min_ncc = std::stod(keys["ncc"]);
  if (!keys["texture"].empty()) options.texture.min_texture = std::stod(keys["texture"]);
  if (!keys["window"].empty()) options.texture.window_px = std::stoi(keys["window"]);
  if (!keys["close"].empty()) options.blobs.close_px = std::stoi(keys["close"]);
  return detect::Detector::Create(std::move(*model), options);
}

// One camera of the scene: detected, tracked and positioned frame by frame, scored after the
// warm-up frames against the simulator's truth. Nothing when a stage fails.
std::optional<CameraResult> EvaluateCamera(const sim::LiveScene& scene, int c,
                                           std::map<std::string, std::string>& keys, long warmup) {
  const sim::LiveScene* live = &scene;
  CameraResult r;
  r.name = live->camera(c).name;
  r.height_m = live->camera(c).model.Centre().z();
  auto detector = MakeDetector(keys);
  if (!detector.ok()) {
    std::fprintf(stderr, "%s\n", detector.status().ToString().c_str());
    return std::nullopt;
  }
  track::Tracker tracker(track::TrackerOptions{});
  auto positioner = position::GroundPositioner::Create(live->calibration(c), {});
  if (!positioner.ok()) return std::nullopt;
  const Eigen::Vector3d centre = live->camera(c).model.Centre();
  const cv::Size size = live->camera(c).model.image_size;
  std::map<long, std::vector<cv::Rect2f>> truth_all, truth_visible, detected_all, detected_visible;
  std::vector<eval::MotBox> truth_mot, track_mot;
  double detect_ms = 0;
  const int analysis = keys["analysis"].empty() ? 0 : std::stoi(keys["analysis"]);
  const pipeline::AnalysisScale scale = pipeline::ChooseAnalysisScale(size, analysis);
  cv::Mat working;
  for (long k = 0; k < live->frame_count(); ++k) {
    auto f = live->Render(c, k);
    if (!f.ok()) return std::nullopt;
    const auto t0 = std::chrono::steady_clock::now();
    if (scale.factor > 1) cv::resize(f->image, working, scale.working, 0, 0, cv::INTER_AREA);
    auto found = (*detector)->Process(scale.factor > 1 ? working : f->image);
    if (!found.ok()) return std::nullopt;
    std::optional<std::vector<detect::Detection>> detections(std::in_place);
    for (const detect::Detection& d : *found) {
      detections->push_back(pipeline::ToStreamPixels(d, scale));
    }
    detect_ms +=
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    std::vector<cv::Rect2f> boxes;
    for (const detect::Detection& d : *detections) boxes.push_back(d.box_px);
    const auto tracks = tracker.Update(boxes, f->image);
    if (!keys["dump"].empty() && k % 25 == 0) {
      cv::Mat view = f->image.clone();
      for (const sim::TargetTruth& t : f->truth) cv::rectangle(view, t.box_px, {0, 255, 0}, 1);
      for (const cv::Rect2f& b : boxes) cv::rectangle(view, b, {0, 0, 255}, 1);
      cv::Mat mask;
      cv::cvtColor((*detector)->foreground(), mask, cv::COLOR_GRAY2BGR);
      if (mask.size() != view.size()) cv::resize(mask, mask, view.size(), 0, 0, cv::INTER_NEAREST);
      cv::Mat both;
      cv::hconcat(view, mask, both);
      cv::imwrite(keys["dump"] + "/" + r.name + "-" + std::to_string(k) + ".png", both);
    }
    if (k < warmup) continue;
    ++r.scored_frames;
    const long frame = k + 1;
    truth_all[frame];
    truth_visible[frame];
    detected_all[frame] = boxes;
    std::vector<bool> keep(boxes.size(), true);
    for (const sim::TargetTruth& t : f->truth) {
      truth_all[frame].push_back(t.box_px);
      truth_mot.push_back({frame, t.id, t.box_px});
      if (t.visibility >= 0.5) {
        truth_visible[frame].push_back(t.box_px);
      } else {
        // A detection of a mostly hidden person is neither a hit nor a false alarm here.
        for (std::size_t d = 0; d < boxes.size(); ++d) {
          if (eval::IoU(boxes[d], t.box_px) >= 0.5) keep[d] = false;
        }
      }
      // The geometry alone: the true box's bottom centre. A box cut by the image's bottom or
      // sides has no foot in it and is left out, here and below.
      const Eigen::Vector2d foot(t.box_px.x + 0.5 * t.box_px.width, t.box_px.y + t.box_px.height);
      for (const sim::TargetState& p : live->People(k)) {
        if (p.id != t.id || Cut(t.box_px, size)) continue;
        const double distance = (p.position_m - centre.head<2>()).norm();
        auto g = positioner->Locate(foot);
        if (g.ok()) r.true_boxes.Add(distance, (g->xy_m - p.position_m).norm());
      }
    }
    for (std::size_t d = 0; d < boxes.size(); ++d) {
      if (keep[d]) detected_visible[frame].push_back(boxes[d]);
    }
    r.truth_boxes += static_cast<long>(f->truth.size());
    for (const track::TrackOutput& t : tracks) track_mot.push_back({frame, t.id, t.box_px});
    for (const auto& [d, t] : Match(boxes, f->truth, 0.5)) {
      const detect::Detection& det = (*detections)[static_cast<std::size_t>(d)];
      const sim::TargetTruth& truth = f->truth[static_cast<std::size_t>(t)];
      for (const sim::TargetState& p : live->People(k)) {
        if (p.id != truth.id || Cut(truth.box_px, size)) continue;
        const double distance = (p.position_m - centre.head<2>()).norm();
        auto g = positioner->Locate({det.foot_px.x, det.foot_px.y});
        if (g.ok()) r.detected.Add(distance, (g->xy_m - p.position_m).norm());
      }
    }
  }
  r.all = eval::MatchSequence(truth_all, detected_all, 0.5);
  r.visible = eval::MatchSequence(truth_visible, detected_visible, 0.5);
  r.mot = eval::EvaluateMot(truth_mot, track_mot, 0.5);
  r.detect_ms = detect_ms / static_cast<double>(live->frame_count());
  return r;
}

// The detection and tracking table, then the world position errors by distance.
void PrintTables(const std::vector<CameraResult>& results) {
  std::printf(
      "\n| camera | height m | frames | truth boxes | P@0.5 | R@0.5 | F1@0.5 | F1@0.5, visibility "
      ">= 0.5 | MOTA | IDF1 | ID switches | detect ms/frame |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (const CameraResult& r : results) {
    std::printf(
        "| %s | %.1f | %ld | %ld | %.3f | %.3f | %.3f | %.3f | %.3f | %.3f | %ld | %.2f |\n",
        r.name.c_str(), r.height_m, r.scored_frames, r.truth_boxes, r.all.Precision(),
        r.all.Recall(), r.all.F1(), r.visible.F1(), r.mot.mota, r.mot.idf1, r.mot.num_switches,
        r.detect_ms);
  }
  for (int which = 0; which < 2; ++which) {
    std::printf(
        "\nworld position error (m), median / 90th percentile (count), %s, by ground distance "
        "from the camera:\n",
        which == 0 ? "detections' foot pixels (matched to truth at IoU >= 0.5)"
                   : "true boxes' bottom centres");
    std::printf("| camera |");
    for (int b = 0; b < kBinCount; ++b) std::printf(" %.0f-%.0f m |", kBins[b], kBins[b + 1]);
    std::printf("\n|---|");
    for (int b = 0; b < kBinCount; ++b) std::printf("---|");
    std::printf("\n");
    for (const CameraResult& r : results) {
      std::printf("| %s |", r.name.c_str());
      const Errors& e = which == 0 ? r.detected : r.true_boxes;
      for (int b = 0; b < kBinCount; ++b) {
        if (e.by_bin[b].empty()) {
          std::printf(" - |");
        } else {
          std::printf(" %.2f / %.2f (%zu) |", Quantile(e.by_bin[b], 0.5),
                      Quantile(e.by_bin[b], 0.9), e.by_bin[b].size());
        }
      }
      std::printf("\n");
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  std::string plot = "sim_accuracy.png";
  std::map<std::string, std::string> keys = ParseKeys(argc, argv, &plot);
  int w = 640, h = 480;
  std::sscanf(keys["size"].c_str(), "%dx%d", &w, &h);
  const long warmup = std::stol(keys["warmup"]);
  sim::Scene scene = sim::DefaultScene(std::stoi(keys["cameras"]), std::stoi(keys["targets"]),
                                       std::stod(keys["seconds"]), std::stod(keys["fps"]), {w, h},
                                       static_cast<std::uint32_t>(std::stoul(keys["seed"])));
  scene.lighting.shadow_strength = std::stod(keys["shadow_strength"]);
  scene.lighting.sun_elevation_deg = std::stod(keys["sun_elevation"]);
  auto live = sim::LiveScene::Create(scene);
  if (!live.ok()) {
    std::fprintf(stderr, "%s\n", live.status().ToString().c_str());
    return 2;
  }
  std::printf(
      "simulated scene: %d cameras %dx%d, %d people at once (%d in all), %ld frames at %g fps, "
      "seed %u; cast shadows %.2f dark, sun %.0f degrees up; detector %s + %s shadow test; "
      "frames 1-%ld fed, not scored\n",
      live->camera_count(), w, h, scene.targets.count, live->world().people(), live->frame_count(),
      scene.fps, scene.seed, scene.lighting.shadow_strength, scene.lighting.sun_elevation_deg,
      keys["model"].c_str(), keys["shadow"].c_str(), warmup);
  std::vector<CameraResult> results;
  for (int c = 0; c < live->camera_count(); ++c) {
    auto r = EvaluateCamera(*live, c, keys, warmup);
    if (!r) return 1;
    results.push_back(std::move(*r));
  }

  PrintTables(results);
  Plot(results, plot);
  return 0;
}
