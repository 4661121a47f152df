#include "server/cli/detect_command.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <map>

#include <opencv2/videoio.hpp>

#include "engine/detect/detector.hpp"
#include "engine/pipeline/frame_detector.hpp"
#include "server/cli/detector_choice.hpp"
#include "server/cli/flags.hpp"
#include "server/cli/offline_io.hpp"
#include "server/cli/progress.hpp"

namespace campos::server::cli {
namespace {

constexpr const char* kUsage =
    "Usage: campos detect VIDEO [OPTIONS]\n\n"
    "Runs the detection stage over a video file or an image sequence (frames/%06d.jpg) and\n"
    "writes MOT detection rows\n"
    "  frame,-1,left,top,width,height,score,-1,-1,-1   (frames from 1)\n"
    "and, with --class-column, the box's class after them (person, bicycle, car, motorcycle,\n"
    "bus, truck, or unknown for the motion model's).\n"
    "A progress bar and a summary go to stderr.\n\n"
    "Options:\n"
    "  --detector motion|cnn|hybrid\n"
    "                           motion: the background model, shadow test and blobs; cnn: the\n"
    "                           person and vehicle CNN on every frame; hybrid (the default when\n"
    "                           the model is installed, else motion): the CNN --cnn-hz times a\n"
    "                           second of video and the motion model on every frame (the rows\n"
    "                           of a frame are the CNN's when it ran, else the motion model's)\n"
    "  --model FILE             the CNN's ONNX file (default: the one scripts/setup installs,\n"
    "                           or $CAMPOS_MODEL)\n"
    "  --cnn-hz HZ              the hybrid's CNN runs a second (default 2.5)\n"
    "  --detect-fps F           frames analysed a second of video: the hybrid's CNN runs\n"
    "                           (default 2.5), the motion and cnn kinds' frames (default 0:\n"
    "                           every frame); the frames between have no rows\n"
    "  --analysis-long-side N   analyse the frames scaled down by a whole factor until their\n"
    "                           longer side is at most N pixels (default 800; 0: as they come);\n"
    "                           the rows are in the video's own pixels\n"
    "  --min-score S            the CNN's boxes scoring under S are dropped (default 0.1)\n"
    "  --classes LIST           only the boxes of these classes, joined by ',' (person,car)\n"
    "  --class-column           end each row with the box's class\n"
    "  --background ours|mog2   background model (default ours: the sample-based model)\n"
    "  --shadow band|colour|texture|both|none, or tests joined by '+' (band+texture)\n"
    "                           shadow test (default both: the paper's border-band test on\n"
    "                           blobs, then the colour test on pixels; on a grey model the\n"
    "                           texture test takes the colour test's place)\n"
    "  --grey                   run our model on grey frames: twice as fast, less accurate\n"
    "  --threads N              rows of our model in parallel (default 1)\n"
    "  --seed N                 seed of our model's random tables (default 1)\n"
    "  --max-frames N           stop after N frames\n"
    "  --out FILE               write the rows to FILE (default: standard output)\n"
    "  -h, --help               show this help\n";

}  // namespace

int RunDetect(const std::vector<std::string>& args) {
  std::vector<std::string> videos;
  std::string model_name = "ours";
  DetectorFlags chosen;
  engine::detect::CnnOptions cnn;
  std::string shadow_name = "both";
  std::string out_path;
  engine::detect::VibeOptions vibe;
  engine::detect::Mog2Options mog2;
  long max_frames = -1;
  long seed = vibe.seed;
  bool grey = false;
  Flags flags("detect", kUsage);
  flags.Text("--background", "needs a value", &model_name);
  chosen.AddTo(&flags);
  double min_score = cnn.min_score;
  flags.Number("--min-score", "needs a score in (0, 1]", &min_score,
               [](double v) { return v > 0 && v <= 1; });
  flags.Text("--shadow", "needs a value", &shadow_name);
  flags.Text("--out", "needs a value", &out_path);
  flags.Switch("--grey,--gray", &grey);
  flags.Number("--threads", "needs 1 to 64", &vibe.threads,
               [](int n) { return n >= 1 && n <= 64; });
  flags.Number("--seed", "needs a number", &seed,
               [](long n) { return n >= 0 && n <= 4294967295L; });
  flags.Number("--max-frames", "needs a number", &max_frames,
               [](long n) { return n >= 1 && n <= (1L << 40); });
  flags.Positionals("VIDEO", &videos);
  if (auto exit = flags.ParseOrExit(args)) return *exit;
  if (videos.size() > 1) return flags.UsageError("one video at a time");
  if (videos.empty()) return flags.UsageError("no video given");
  const std::string& video = videos.front();
  vibe.colour = !grey;
  cnn.min_score = static_cast<float>(min_score);
  vibe.seed = static_cast<std::uint32_t>(seed);

  auto row_classes = ParseRowClasses(chosen.classes, chosen.class_column);
  if (!row_classes.ok()) return flags.UsageError(row_classes.status().message());
  auto choice = ChooseDetector(chosen.kind, chosen.model_path);
  if (!choice.ok()) {
    std::fprintf(stderr, "campos detect: %s\n", choice.status().message().c_str());
    return 1;
  }
  if (!choice->note.empty()) std::fprintf(stderr, "campos detect: %s\n", choice->note.c_str());
  engine::pipeline::FrameDetectorOptions options;
  options.kind = choice->kind;
  options.model = model_name;
  options.shadow = shadow_name;
  options.vibe = vibe;
  options.mog2 = mog2;
  options.cnn_model = choice->model;
  options.cnn = cnn;
  options.hybrid = chosen.hybrid;
  options.detect_hz = chosen.detect_fps;
  options.analysis_long_side = chosen.analysis_long_side;
  auto detector = engine::pipeline::FrameDetector::Create(options);
  if (!detector.ok()) return flags.UsageError(detector.status().message());

  OfflineRun io;
  if (engine::Status s = OpenOfflineRun(video, out_path, max_frames, &io); !s.ok()) {
    std::fprintf(stderr, "campos detect: %s\n", s.message().c_str());
    return 1;
  }
  cv::VideoCapture& capture = io.capture;
  std::ostream* out = &io.output.stream();
  Progress progress("detect", io.expected_frames);
  std::vector<double> ms;
  cv::Mat frame;
  long frames = 0;
  long rows = 0;
  cv::Size size;
  char line[160];
  while ((max_frames < 0 || frames < max_frames) && capture.read(frame) && !frame.empty()) {
    ++frames;
    size = frame.size();
    auto t0 = std::chrono::steady_clock::now();
    auto detections = (*detector)->Process(frame, io.TimeOf(frames - 1));
    ms.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    if (!detections.ok()) {
      std::fprintf(stderr, "\ncampos detect: frame %ld: %s\n", frames,
                   detections.status().message().c_str());
      return 1;
    }
    for (const auto& d : detections->shown) {
      if (!row_classes->Keeps(d.cls)) continue;
      std::snprintf(line, sizeof line, "%ld,-1,%.1f,%.1f,%.1f,%.1f,%.3f,-1,-1,-1%s\n", frames,
                    d.box_px.x, d.box_px.y, d.box_px.width, d.box_px.height, d.score,
                    row_classes->Tail(d.cls).c_str());
      *out << line;
      ++rows;
    }
    progress.Update(frames);
  }
  progress.Finish(frames);
  out->flush();
  if (!*out) {
    std::fprintf(stderr, "campos detect: writing the rows failed\n");
    return 1;
  }
  std::vector<double> sorted = ms;
  std::sort(sorted.begin(), sorted.end());
  double median = sorted.empty() ? 0 : sorted[sorted.size() / 2];
  double mean = 0;
  for (double v2 : ms) mean += v2;
  mean = ms.empty() ? 0 : mean / static_cast<double>(ms.size());
  std::fprintf(stderr,
               "campos detect: %ld frames (%dx%d), %ld detections, %.2f ms per frame (median), "
               "%.2f (mean); detector %s",
               frames, size.width, size.height, rows, median, mean,
               std::string(engine::pipeline::DetectorKindName(choice->kind)).c_str());
  if (const engine::detect::Detector* motion = (*detector)->motion()) {
    const auto& st = motion->stats();
    std::fprintf(stderr,
                 "; model %s, shadow test %s; blobs %ld, too small %ld, shadows removed %ld "
                 "blobs and %ld pixels",
                 motion->model().Name().c_str(), shadow_name.c_str(), st.blobs_found,
                 st.removed_small, st.removed_shadow, st.shadow_pixels);
  }
  if (choice->kind != engine::pipeline::DetectorKind::kMotion) {
    std::fprintf(stderr, "; the CNN ran on %ld frames", (*detector)->stats().cnn_runs);
  }
  std::fprintf(stderr, "\n");
  return 0;
}

}  // namespace campos::server::cli
