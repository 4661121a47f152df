// The simulator's render speed on one core: ms per frame at 320x240, 640x480 and 1280x720 with 5
// and 20 people (the default scene: a wall, two posts, a swaying tree, shadows, noise), the
// median of several runs of consecutive frames, with and without the per-pixel mask; against a
// baseline measured in the same run (a 5x5 Gaussian blur of a frame of the same size: these
// machines are shared and noisy, ratios travel better than milliseconds). Prints one table.
//   sim_render [RUNS [FRAMES]]      defaults: 5 runs of 100 frames
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include "engine/sim/live_scene.hpp"

using namespace campos::engine;

namespace {

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[v.size() / 2];
}

double Now() {
  return std::chrono::duration<double, std::milli>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

}  // namespace

int main(int argc, char** argv) {
  const int runs = argc > 1 ? std::max(1, std::atoi(argv[1])) : 5;
  const int frames = argc > 2 ? std::max(1, std::atoi(argv[2])) : 100;
  cv::setNumThreads(1);  // one core, as one camera's capture thread would have
  std::printf("simulator render speed, one thread: median of %d runs of %d frames\n", runs, frames);
  std::printf(
      "| size | people | ms/frame | with mask | x real time at 25 fps | blur 5x5 ms | ratio to "
      "blur | create ms |\n");
  std::printf("|---|---|---|---|---|---|---|---|\n");
  for (const cv::Size size : {cv::Size(320, 240), cv::Size(640, 480), cv::Size(1280, 720)}) {
    for (int people : {5, 20}) {
      sim::Scene scene = sim::DefaultScene(1, people, 60, 25, size, 1);
      const double t0 = Now();
      auto live = sim::LiveScene::Create(scene);
      const double create = Now() - t0;
      if (!live.ok()) {
        std::fprintf(stderr, "%s\n", live.status().ToString().c_str());
        return 1;
      }
      // Start where everyone is on the site and walking.
      const long start = 100;
      (void)live->Render(0, start);
      std::vector<double> plain, masked, blur;
      cv::Mat blurred;
      for (int r = 0; r < runs; ++r) {
        double t = Now();
        for (int k = 0; k < frames; ++k) (void)live->Render(0, start + k);
        plain.push_back((Now() - t) / frames);
        t = Now();
        for (int k = 0; k < frames; ++k) (void)live->Render(0, start + k, {true});
        masked.push_back((Now() - t) / frames);
        const cv::Mat image = live->Render(0, start)->image;
        t = Now();
        for (int k = 0; k < frames; ++k) cv::GaussianBlur(image, blurred, cv::Size(5, 5), 0);
        blur.push_back((Now() - t) / frames);
      }
      const double ms = Median(plain);
      std::printf("| %dx%d | %d | %.2f | %.2f | %.0f | %.2f | %.1f | %.0f |\n", size.width,
                  size.height, people, ms, Median(masked), 40.0 / ms, Median(blur),
                  ms / Median(blur), create);
    }
  }
  return 0;
}
