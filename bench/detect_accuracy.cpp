// Detection accuracy on real video: PETS 2009 S2L1 View_001 (vtest.avi) against the ground-truth
// boxes of frames 1-450, for our model and MOG2 with every shadow test. Prints one table.
//   detect_accuracy VIDEO GT.txt [LAST_FRAME] [key=value ...]
// With first=F, frames F..LAST_FRAME are scored (the detector still runs from frame 1), and
// min_score=S keeps truth rows scoring at least S: with the Faster R-CNN detections as "truth"
// this checks the held-out frames 451-795, which have no ground truth.
// Keys override the defaults, for exploring: radius, samples, min, phi, cradius,
// warmup, median, close, area_top, area_bottom, share, diff, band, gap, ncc, texture, window,
// tmin, tmax (the texture test's), models (ours: colour, ours-grey or mog2), shadows (as campos
// detect --shadow).
#include <cstdio>
#include <string>

#include <opencv2/imgproc.hpp>

#include "bench/detect_common.hpp"
#include "engine/detect/detector.hpp"
#include "engine/eval/detection_metrics.hpp"

using namespace campos;

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: detect_accuracy VIDEO GT.txt [LAST_FRAME]\n");
    return 2;
  }
  const long last = argc > 3 ? std::stol(argv[3]) : 450;
  long first = 1;
  double min_score = 0;
  engine::detect::VibeOptions vibe;
  engine::detect::DetectorOptions base;
  // Models: "ours" (colour, the default), "ours-grey" and "mog2".
  std::vector<std::string> models = {"ours", "ours-grey", "mog2"};
  std::vector<engine::detect::ShadowTest> shadows = {
      engine::detect::ShadowTest::kNone, engine::detect::ShadowTest::kBand,
      engine::detect::ShadowTest::kColour, engine::detect::ShadowTest::kBoth};
  for (int i = 4; i < argc; ++i) {
    std::string kv = argv[i];
    std::size_t eq = kv.find('=');
    if (eq == std::string::npos) continue;
    std::string k = kv.substr(0, eq);
    std::string v = kv.substr(eq + 1);
    if (k == "radius") vibe.radius = std::stoi(v);
    if (k == "samples") vibe.samples = std::stoi(v);
    if (k == "min") vibe.min_matches = std::stoi(v);
    if (k == "phi") vibe.subsampling = std::stoi(v);
    if (k == "cradius") vibe.colour_radius = std::stoi(v);
    if (k == "warmup") vibe.warmup_frames = std::stoi(v);
    if (k == "median") base.blobs.median_px = std::stoi(v);
    if (k == "area_top") base.blobs.min_area_top = std::stod(v);
    if (k == "area_bottom") base.blobs.min_area_bottom = std::stod(v);
    if (k == "share") base.band.min_moving_share = std::stod(v);
    if (k == "diff") base.band.diff_threshold = std::stoi(v);
    if (k == "band") base.band.band_px = std::stoi(v);
    if (k == "gap") base.blobs.merge_gap_px = std::stoi(v);
    if (k == "close") base.blobs.close_px = std::stoi(v);
    if (k == "ncc") base.texture.min_ncc = std::stod(v);
    if (k == "texture") base.texture.min_texture = std::stod(v);
    if (k == "window") base.texture.window_px = std::stoi(v);
    if (k == "tmin") base.texture.min_brightness = std::stod(v);
    if (k == "tmax") base.texture.max_brightness = std::stod(v);
    if (k == "models") models = {v};
    if (k == "first") first = std::stol(v);
    if (k == "min_score") min_score = std::stod(v);
    if (k == "shadows") shadows = {std::move(*engine::detect::ParseShadowTest(v))};
    std::printf("override %s\n", kv.c_str());
  }
  auto truth = bench::ReadMotBoxes(argv[2], first, last, min_score);
  for (long f = first; f <= last; ++f) truth[f];  // every frame is annotated, even an empty one
  std::vector<cv::Mat> frames = bench::ReadFrames(argv[1], static_cast<int>(last));
  if (frames.empty()) {
    std::fprintf(stderr, "cannot read %s\n", argv[1]);
    return 1;
  }
  std::printf(
      "PETS 2009 S2L1 View_001, frames %ld-%ld (%zu truth boxes), %dx%d\n", first, last,
      [&] {
        std::size_t n = 0;
        for (auto& [f, b] : truth) n += b.size();
        return n;
      }(),
      frames[0].cols, frames[0].rows);
  std::printf(
      "| model | shadow test | P@0.5 | R@0.5 | F1@0.5 | P@0.3 | R@0.3 | F1@0.3 | ms/frame |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|\n");
  for (const std::string& model_name : models) {
    for (auto shadow : shadows) {
      // On the grey model the colour test is the texture test (detector.hpp): "colour" alone
      // repeats "band+texture" less the band test, so the grey rows skip it.
      const bool grey = model_name == "ours-grey";
      if (grey && shadow == engine::detect::ShadowTest::kColour && shadows.size() > 1) continue;
      engine::detect::VibeOptions model_vibe = vibe;
      model_vibe.colour = !grey;
      auto model =
          engine::detect::CreateBackgroundModel(grey ? "ours" : model_name, model_vibe, {});
      engine::detect::DetectorOptions options = base;
      options.shadow = shadow;
      auto detector =
          std::move(engine::detect::Detector::Create(std::move(*model), options)).value();
      std::map<long, std::vector<cv::Rect2f>> detected;
      double total_ms = 0;
      for (std::size_t k = 0; k < frames.size(); ++k) {
        auto t0 = cv::getTickCount();
        auto found = detector->Process(frames[k]);
        total_ms += 1000.0 * static_cast<double>(cv::getTickCount() - t0) / cv::getTickFrequency();
        auto& boxes = detected[static_cast<long>(k) + 1];  // AVI frame k is MOT frame k + 1
        for (const auto& d : *found) boxes.push_back(d.box_px);
      }
      auto at5 = engine::eval::MatchSequence(truth, detected, 0.5);
      auto at3 = engine::eval::MatchSequence(truth, detected, 0.3);
      const std::string test =
          engine::detect::ShadowTestName(engine::detect::EffectiveShadowTest(shadow, grey ? 1 : 3));
      std::printf("| %s | %s | %.3f | %.3f | %.3f | %.3f | %.3f | %.3f | %.2f |\n",
                  model_name.c_str(), test.c_str(), at5.Precision(), at5.Recall(), at5.F1(),
                  at3.Precision(), at3.Recall(), at3.F1(), total_ms / frames.size());
      std::fflush(stdout);
    }
  }
  return 0;
}
