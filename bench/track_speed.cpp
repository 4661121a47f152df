// The tracker's own cost, ms per frame, with 20 targets walking (synthetic boxes, no image: the
// Kalman filters and the assignment), and with colour frames (plus the appearance histograms).
//   track_speed [benchmark flags]
#include <benchmark/benchmark.h>

#include <opencv2/imgproc.hpp>

#include "engine/track/tracker.hpp"

namespace {

using campos::engine::track::Tracker;
using campos::engine::track::TrackerOptions;

std::vector<cv::Rect2f> Targets(int frame, int count) {
  std::vector<cv::Rect2f> boxes;
  for (int k = 0; k < count; ++k) {
    float x = static_cast<float>((37 * k + 3 * frame) % 700);
    float y = static_cast<float>(40 + 25 * k);
    boxes.emplace_back(x, y, 30, 75);
  }
  return boxes;
}

void BoxesOnly(benchmark::State& state) {
  Tracker tracker(TrackerOptions{});
  int frame = 0;
  for (auto _ : state) benchmark::DoNotOptimize(tracker.Update(Targets(frame++, 20)));
}

void WithColourFrames(benchmark::State& state) {
  Tracker tracker(TrackerOptions{});
  cv::Mat image(576, 768, CV_8UC3, cv::Scalar(90, 100, 110));
  int frame = 0;
  for (auto _ : state) benchmark::DoNotOptimize(tracker.Update(Targets(frame++, 20), image));
}

BENCHMARK(BoxesOnly)->Unit(benchmark::kMillisecond);
BENCHMARK(WithColourFrames)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
