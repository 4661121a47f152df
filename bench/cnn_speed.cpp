// The CNN detector on PETS 2009 S2L1 View_001 (vtest.avi): ms per frame on one thread at each
// input size (the median over the frames, after a warm-up; the machines are shared, so the
// ratio to the first size is printed too), and persons' detection precision, recall and F1 at
// IoU 0.5 against the ground truth of frames 1-450 at a few score thresholds. Optionally writes
// the persons' boxes in MOT det format for the tracker's tuning.
//   cnn_speed VIDEO GT.txt [model=PATH] [frames=450] [sizes=416x320,320x256] [det=FILE]
//             [det_min=0.1]
// model: default DefaultModelPath() (the installed NanoDet-G, or $CAMPOS_MODEL). det: the
// boxes of the first size, score >= det_min, as "frame(1-based),-1,left,top,w,h,score,-1,-1,-1".
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <time.h>

#include <opencv2/core/utility.hpp>

#include "bench/detect_common.hpp"
#include "engine/detect/cnn_detector.hpp"
#include "engine/eval/detection_metrics.hpp"
#include "server/live/model_file.hpp"

using namespace campos;

namespace {

std::vector<cv::Size> ParseSizes(const std::string& text) {
  std::vector<cv::Size> sizes;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) {
    int w = 0, h = 0;
    if (std::sscanf(item.c_str(), "%dx%d", &w, &h) == 2) sizes.emplace_back(w, h);
  }
  return sizes;
}

// This process's resident set in MiB (Linux), 0 when unknown.
double RssMiB() {
  std::ifstream status("/proc/self/status");
  std::string line;
  while (std::getline(status, line)) {
    if (line.rfind("VmRSS:", 0) == 0) return std::stod(line.substr(6)) / 1024.0;
  }
  return 0;
}

// The calling thread's CPU time in ms: with cv::setNumThreads(1) the net runs on the calling
// thread, so this is the detector's cost without the time other processes take the core.
double ThreadCpuMs() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) * 1e3 + static_cast<double>(t.tv_nsec) / 1e6;
}

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v.size() % 2 ? v[v.size() / 2] : (v[v.size() / 2 - 1] + v[v.size() / 2]) / 2;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr,
                 "usage: cnn_speed VIDEO GT.txt [model=PATH] [frames=450] "
                 "[sizes=416x320,320x256] [det=FILE] [det_min=0.1]\n");
    return 2;
  }
  std::string model_path = server::DefaultModelPath();
  int count = 450;
  std::vector<cv::Size> sizes = {{416, 320}, {320, 256}};
  std::string det_path;
  float det_min = 0.1f;
  for (int i = 3; i < argc; ++i) {
    const std::string kv = argv[i];
    const std::size_t eq = kv.find('=');
    if (eq == std::string::npos) continue;
    const std::string k = kv.substr(0, eq), v = kv.substr(eq + 1);
    if (k == "model") model_path = v;
    if (k == "frames") count = std::stoi(v);
    if (k == "sizes") sizes = ParseSizes(v);
    if (k == "det") det_path = v;
    if (k == "det_min") det_min = std::stof(v);
  }
  // One thread: the figure a camera scheduler's worker sees.
  cv::setNumThreads(1);
  const double rss_start = RssMiB();
  auto model = server::LoadModelFile(model_path);
  if (!model.ok()) {
    std::fprintf(stderr, "%s\n", model.status().ToString().c_str());
    return 1;
  }
  const double rss_loaded = RssMiB();  // the bytes, and the loading thread's net at 416x320
  const std::vector<cv::Mat> frames = bench::ReadFrames(argv[1], count);
  if (frames.empty()) {
    std::fprintf(stderr, "cannot read %s\n", argv[1]);
    return 1;
  }
  auto truth = bench::ReadMotBoxes(argv[2], 1, static_cast<long>(frames.size()));
  for (long f = 1; f <= static_cast<long>(frames.size()); ++f) truth[f];  // every frame annotated
  std::printf("model %s (sha256 %s), %zu frames %dx%d, one thread\n", model_path.c_str(),
              (*model)->sha256().c_str(), frames.size(), frames[0].cols, frames[0].rows);
  std::printf(
      "RSS %.0f MiB before the model, %.0f MiB with it loaded (+%.0f: its bytes and the "
      "trial's net at 416x320)\n",
      rss_start, rss_loaded, rss_loaded - rss_start);

  const std::vector<float> thresholds = {0.3f, 0.4f, 0.5f, 0.6f};
  double first_ms = 0;
  for (std::size_t s = 0; s < sizes.size(); ++s) {
    engine::detect::CnnOptions options;
    options.input_width = sizes[s].width;
    options.input_height = sizes[s].height;
    options.min_score = std::min(det_min, thresholds.front());
    // Warm-up: the first call builds the net for this size.
    const double rss_before = RssMiB();
    for (int w = 0; w < 3; ++w) (void)(*model)->Detect(frames[0], options);
    const double rss_net = RssMiB() - rss_before;
    std::vector<double> ms, cpu_ms;
    std::vector<std::vector<engine::detect::Detection>> found;
    for (const cv::Mat& frame : frames) {
      const auto t0 = std::chrono::steady_clock::now();
      const double c0 = ThreadCpuMs();
      auto d = (*model)->Detect(frame, options);
      cpu_ms.push_back(ThreadCpuMs() - c0);
      const auto t1 = std::chrono::steady_clock::now();
      if (!d.ok()) {
        std::fprintf(stderr, "%s\n", d.status().ToString().c_str());
        return 1;
      }
      ms.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
      found.push_back(std::move(d).value());
    }
    const double median = Median(ms);
    if (s == 0) first_ms = median;
    std::printf(
        "\n%dx%d: +%.0f MiB RSS for this size's net; median %.1f ms a frame (%.2fx the first "
        "size), p10 %.1f, p90 %.1f\n",
        sizes[s].width, sizes[s].height, rss_net, median, median / first_ms,
        [&] {
          auto v = ms;
          std::sort(v.begin(), v.end());
          return v[v.size() / 10];
        }(),
        [&] {
          auto v = ms;
          std::sort(v.begin(), v.end());
          return v[v.size() * 9 / 10];
        }());
    std::printf("  CPU time of the calling thread: median %.1f ms a frame\n", Median(cpu_ms));
    std::printf("  persons, IoU 0.5, frames 1-%zu: score   P      R      F1     boxes/frame\n",
                frames.size());
    for (float t : thresholds) {
      std::map<long, std::vector<cv::Rect2f>> detected;
      long boxes = 0;
      for (std::size_t f = 0; f < found.size(); ++f) {
        auto& row = detected[static_cast<long>(f) + 1];
        for (const auto& d : found[f]) {
          if (d.cls == engine::ObjectClass::kPerson && d.score >= t) {
            row.push_back(d.box_px);
            ++boxes;
          }
        }
      }
      const auto c = engine::eval::MatchSequence(truth, detected, 0.5);
      std::printf("                                   >= %.1f  %.3f  %.3f  %.3f  %.2f\n", t,
                  c.Precision(), c.Recall(), c.F1(),
                  static_cast<double>(boxes) / static_cast<double>(found.size()));
    }
    if (s == 0 && !det_path.empty()) {
      std::ofstream out(det_path);
      for (std::size_t f = 0; f < found.size(); ++f) {
        for (const auto& d : found[f]) {
          if (d.cls != engine::ObjectClass::kPerson || d.score < det_min) continue;
          char line[160];
          std::snprintf(line, sizeof line, "%zu,-1,%.2f,%.2f,%.2f,%.2f,%.4f,-1,-1,-1\n", f + 1,
                        d.box_px.x, d.box_px.y, d.box_px.width, d.box_px.height, d.score);
          out << line;
        }
      }
      std::printf("  wrote %s (persons, score >= %.2f)\n", det_path.c_str(), det_min);
    }
  }
  return 0;
}
