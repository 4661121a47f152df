// Turns WILDTRACK's annotations into what `campos fuse` and `campos eval ground` take:
//   OUT/site.json              the 7 cameras with their calibrations (campos calibration JSON)
//   OUT/detections/<cam>.txt   the annotated boxes of each view as MOT detection rows
//   OUT/gt.csv                 frame,id,x,y: every annotated person's true ground position
// Frame k is annotation file 5 (k - 1) (WILDTRACK annotates every 5th frame: 2 frames/s).
// With --jitter, --miss and --false the boxes are perturbed, seeded: each box edge moves by a
// Gaussian of jitter times the box's size, a box is dropped with probability miss, and false
// boxes (the size of a random true box of that view, anywhere in the lower two thirds of the
// image) are added, false times as many as the view's true boxes.
//
// Usage: wildtrack_export WILDTRACK_DIR OUT_DIR [--files A-B] [--jitter J] [--miss M]
//                         [--false F] [--seed S]
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "api/calibration_json.hpp"
#include "bench/wildtrack_common.hpp"
#include "engine/calib/import.hpp"

namespace {

struct Box {
  double l, t, r, b;
};

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr,
                 "usage: wildtrack_export WILDTRACK_DIR OUT_DIR [--files A-B] [--jitter J] "
                 "[--miss M] [--false F] [--seed S]\n");
    return 2;
  }
  const std::string dir = argv[1];
  const std::filesystem::path out = argv[2];
  int first_file = 0;
  int last_file = 995;
  double jitter = 0;
  double miss = 0;
  double false_rate = 0;
  unsigned seed = 1;
  for (int i = 3; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    const char* v = argv[i + 1];
    if (a == "--files") {
      if (std::sscanf(v, "%d-%d", &first_file, &last_file) != 2) return 2;
    } else if (a == "--jitter") {
      jitter = std::atof(v);
    } else if (a == "--miss") {
      miss = std::atof(v);
    } else if (a == "--false") {
      false_rate = std::atof(v);
    } else if (a == "--seed") {
      seed = static_cast<unsigned>(std::atoi(v));
    } else {
      std::fprintf(stderr, "wildtrack_export: unknown option %s\n", a.c_str());
      return 2;
    }
  }
  std::filesystem::create_directories(out / "detections");
  nlohmann::ordered_json site;
  site["source"] =
      "WILDTRACK, files " + std::to_string(first_file) + "-" + std::to_string(last_file);
  site["fps"] = 2;
  // The annotated ground: positionID's grid of 480 x 1440 cells of 2.5 cm.
  site["bounds"] = {{"x", {-3.0, 9.0}}, {"y", {-9.0, 27.0}}};
  site["cameras"] = nlohmann::ordered_json::array();
  for (const char* v : campos::bench::kWildtrackViews) {
    auto c = campos::bench::ImportWildtrackView(dir, v);
    if (!c.ok()) {
      std::fprintf(stderr, "wildtrack_export: %s: %s\n", v, c.status().message().c_str());
      return 1;
    }
    site["cameras"].push_back({{"name", v}, {"calibration", campos::api::CalibrationToJson(*c)}});
  }
  std::ofstream(out / "site.json") << site.dump(2) << "\n";

  std::mt19937 rng(seed);
  std::normal_distribution<double> gauss(0, 1);
  std::uniform_real_distribution<double> uniform(0, 1);
  std::vector<std::vector<Box>> truth_sizes(7);
  std::vector<std::ofstream> det;
  for (const char* v : campos::bench::kWildtrackViews)
    det.emplace_back(out / "detections" / (std::string(v) + ".txt"));
  std::ofstream gt(out / "gt.csv");
  gt << "frame,id,x,y\n";
  long boxes = 0;
  long dropped = 0;
  long added = 0;
  for (int f = first_file; f <= last_file; f += 5) {
    char name[64];
    std::snprintf(name, sizeof name, "/annotations_positions/%08d.json", f);
    nlohmann::json people =
        nlohmann::json::parse(campos::bench::ReadFile(dir + name), nullptr, false);
    if (!people.is_array()) continue;
    const long frame = f / 5 + 1;
    std::vector<int> per_view(7, 0);
    for (const auto& p : people) {
      const int pos = p["positionID"].get<int>();
      gt << frame << "," << p["personID"].get<int>() << "," << -3.0 + 0.025 * (pos % 480) << ","
         << -9.0 + 0.025 * (pos / 480) << "\n";
      for (const auto& view : p["views"]) {
        const int v = view["viewNum"].get<int>();
        Box b{view["xmin"].get<double>(), view["ymin"].get<double>(), view["xmax"].get<double>(),
              view["ymax"].get<double>()};
        if (v < 0 || v > 6 || b.l < 0 || b.r <= b.l || b.b <= b.t) continue;
        truth_sizes[static_cast<std::size_t>(v)].push_back(b);
        ++per_view[static_cast<std::size_t>(v)];
        ++boxes;
        if (miss > 0 && uniform(rng) < miss) {
          ++dropped;
          continue;
        }
        if (jitter > 0) {
          const double w = b.r - b.l;
          const double h = b.b - b.t;
          b.l += jitter * w * gauss(rng);
          b.r += jitter * w * gauss(rng);
          b.t += jitter * h * gauss(rng);
          b.b += jitter * h * gauss(rng);
          if (b.r <= b.l + 1 || b.b <= b.t + 1) continue;
        }
        det[static_cast<std::size_t>(v)] << frame << ",-1," << b.l << "," << b.t << "," << b.r - b.l
                                         << "," << b.b - b.t << ",1,-1,-1,-1\n";
      }
    }
    if (false_rate > 0) {
      for (int v = 0; v < 7; ++v) {
        const auto& sizes = truth_sizes[static_cast<std::size_t>(v)];
        if (sizes.empty()) continue;
        // Poisson-like: each true box of this frame brings a false one with probability F.
        for (int k = 0; k < per_view[static_cast<std::size_t>(v)]; ++k) {
          if (uniform(rng) >= false_rate) continue;
          const Box& like =
              sizes[static_cast<std::size_t>(uniform(rng) * sizes.size()) % sizes.size()];
          const double w = like.r - like.l;
          const double h = like.b - like.t;
          const double bottom = 360 + uniform(rng) * 720;
          const double left = uniform(rng) * (1920 - w);
          det[static_cast<std::size_t>(v)] << frame << ",-1," << left << "," << bottom - h << ","
                                           << w << "," << h << ",1,-1,-1,-1\n";
          ++added;
        }
      }
    }
  }
  std::fprintf(stderr, "wildtrack_export: %ld boxes, %ld dropped, %ld false added -> %s\n", boxes,
               dropped, added, out.string().c_str());
  return 0;
}
