// Detection speed, one thread, ms per frame, at 352x288, 768x576 and 1280x720 (PETS vtest.avi
// resized), for our model (grey, colour), MOG2, the shadow tests, blob extraction and the whole
// stage; each figure's ratio to MOG2 (colour, shadows on) measured in the same run. Medians of
// repeated runs (the machines are shared).
//   detect_speed VIDEO [google-benchmark flags]
#include <benchmark/benchmark.h>

#include <cstdio>
#include <map>
#include <string>

#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include "bench/detect_common.hpp"
#include "engine/detect/detector.hpp"

using namespace campos;
using engine::detect::ShadowTest;

namespace {

constexpr int kWarmFrames = 60;
constexpr int kFrames = 160;

// Frames played forwards then backwards, so that the sequence never jumps.
class PingPong {
 public:
  explicit PingPong(const std::vector<cv::Mat>* frames) : frames_(frames) {}
  const cv::Mat& Next() {
    const cv::Mat& f = (*frames_)[static_cast<std::size_t>(i_)];
    if (i_ + step_ < kWarmFrames || i_ + step_ >= static_cast<int>(frames_->size())) step_ = -step_;
    i_ += step_;
    return f;
  }
  void Start() { i_ = kWarmFrames; }

 private:
  const std::vector<cv::Mat>* frames_;
  int i_ = kWarmFrames;
  int step_ = 1;
};

std::unique_ptr<engine::detect::BackgroundModel> Model(const std::string& name) {
  engine::detect::VibeOptions vibe;
  engine::detect::Mog2Options mog2;
  std::string base = name;
  vibe.colour = name == "ours-colour";
  if (name == "ours-grey" || name == "ours-colour") {
    base = "ours";
  } else if (name == "mog2-grey-noshadow") {
    mog2.grey = true;
    mog2.detect_shadows = false;
    base = "mog2";
  }
  return std::move(engine::detect::CreateBackgroundModel(base, vibe, mog2)).value();
}

void ModelOnly(benchmark::State& state, const std::vector<cv::Mat>* frames, std::string name) {
  auto model = Model(name);
  cv::Mat fg;
  cv::Mat grey;
  auto feed = [&](const cv::Mat& f) { (void)model->Apply(f, &fg); };
  for (int i = 0; i < kWarmFrames; ++i) feed((*frames)[static_cast<std::size_t>(i)]);
  PingPong play(frames);
  for (auto _ : state) feed(play.Next());
}

void Stage(benchmark::State& state, const std::vector<cv::Mat>* frames, std::string model_name,
           ShadowTest shadow) {
  engine::detect::DetectorOptions options;
  options.shadow = shadow;
  auto detector = std::move(engine::detect::Detector::Create(Model(model_name), options)).value();
  for (int i = 0; i < kWarmFrames; ++i)
    (void)detector->Process((*frames)[static_cast<std::size_t>(i)]);
  PingPong play(frames);
  long found = 0;
  for (auto _ : state) found += static_cast<long>(detector->Process(play.Next())->size());
  state.counters["detections/frame"] =
      benchmark::Counter(static_cast<double>(found), benchmark::Counter::kAvgIterations);
}

// Collects each benchmark's median, to print ratios at the end.
class Collector : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const Run& r : runs) {
      if (r.run_type == Run::RT_Aggregate && r.aggregate_name == "median") {
        medians_[r.run_name.function_name] = r.GetAdjustedRealTime();
      }
    }
    ConsoleReporter::ReportRuns(runs);
  }
  const std::map<std::string, double>& medians() const { return medians_; }

 private:
  std::map<std::string, double> medians_;  // ms (the benchmarks report in ms)
};

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || argv[1][0] == '-') {
    std::fprintf(stderr, "usage: detect_speed VIDEO [benchmark flags]\n");
    return 2;
  }
  cv::setNumThreads(1);
  std::string video = argv[1];
  const std::vector<std::pair<std::string, cv::Size>> sizes = {
      {"352x288", {352, 288}}, {"768x576", {768, 576}}, {"1280x720", {1280, 720}}};
  std::map<std::string, std::vector<cv::Mat>> frames;
  for (const auto& [label, size] : sizes) {
    frames[label] = bench::ReadFrames(video, kFrames, size);
    if (static_cast<int>(frames[label].size()) < kFrames) {
      std::fprintf(stderr, "cannot read %d frames of %s\n", kFrames, video.c_str());
      return 1;
    }
  }
  const std::vector<std::string> order = {"mog2-colour-shadows",
                                          "mog2-grey-noshadow",
                                          "ours-grey",
                                          "ours-colour",
                                          "stage-grey-none",
                                          "stage-grey-band",
                                          "stage-grey-band+texture",
                                          "stage-colour-none",
                                          "stage-colour-band",
                                          "stage-colour-both",
                                          "stage-mog2-band"};
  for (const auto& [label, size] : sizes) {
    const std::vector<cv::Mat>* f = &frames[label];
    auto add = [&](const std::string& name, auto fn) {
      benchmark::RegisterBenchmark((name + "@" + label).c_str(), fn)->Unit(benchmark::kMillisecond);
    };
    add("mog2-colour-shadows", [f](benchmark::State& s) { ModelOnly(s, f, "mog2"); });
    add("mog2-grey-noshadow", [f](benchmark::State& s) { ModelOnly(s, f, "mog2-grey-noshadow"); });
    add("ours-grey", [f](benchmark::State& s) { ModelOnly(s, f, "ours-grey"); });
    add("ours-colour", [f](benchmark::State& s) { ModelOnly(s, f, "ours-colour"); });
    for (const char* model : {"grey", "colour"}) {
      for (const char* shadow : {"none", "band", "both"}) {
        const ShadowTest test = *engine::detect::ParseShadowTest(shadow);
        const int channels = std::string(model) == "grey" ? 1 : 3;
        const std::string name = engine::detect::ShadowTestName(engine::detect::EffectiveShadowTest(
            test, channels));  // what runs: grey both = band+texture
        add("stage-" + std::string(model) + "-" + name, [f, model, test](benchmark::State& s) {
          Stage(s, f, std::string("ours-") + model, test);
        });
      }
    }
    add("stage-mog2-band", [f](benchmark::State& s) { Stage(s, f, "mog2", ShadowTest::kBand); });
  }
  // Defaults: 5 repetitions, medians only; flags given on the command line come after and win.
  std::vector<char*> args = {argv[0]};
  std::string reps = "--benchmark_repetitions=5";
  std::string aggregates = "--benchmark_report_aggregates_only=true";
  std::string min_time = "--benchmark_min_time=0.3";
  std::string colour = "--benchmark_color=false";
  args.push_back(colour.data());
  args.push_back(reps.data());
  args.push_back(aggregates.data());
  args.push_back(min_time.data());
  for (int i = 2; i < argc; ++i) args.push_back(argv[i]);
  int n = static_cast<int>(args.size());
  benchmark::Initialize(&n, args.data());
  Collector collector;
  benchmark::RunSpecifiedBenchmarks(&collector);

  std::printf("\nMedians, ms per frame, one thread; ratio = MOG2 (colour, shadows) / this\n");
  std::printf("| what |");
  for (const auto& [label, size] : sizes) std::printf(" %s ms | ratio |", label.c_str());
  std::printf("\n|---|");
  for (std::size_t i = 0; i < sizes.size(); ++i) std::printf("---|---|");
  std::printf("\n");
  const auto& m = collector.medians();
  for (const std::string& name : order) {
    std::printf("| %s |", name.c_str());
    for (const auto& [label, size] : sizes) {
      auto it = m.find(name + "@" + label);
      auto base = m.find("mog2-colour-shadows@" + label);
      if (it == m.end() || base == m.end()) {
        std::printf(" - | - |");
      } else {
        std::printf(" %.3f | %.2fx |", it->second, base->second / it->second);
      }
    }
    std::printf("\n");
  }
  return 0;
}
