#include "server/cli/eval_command.hpp"

#include <charconv>
#include <cstdio>

#include <nlohmann/json.hpp>

#include "engine/eval/ground_metrics.hpp"
#include "engine/eval/mot_metrics.hpp"
#include "server/cli/config.hpp"  // ReadTextFile
#include "server/cli/offline_io.hpp"

namespace campos::server {
namespace {

constexpr const char* kUsage =
    "Usage: campos eval mot --gt FILE --pred FILE [--frames A-B] [--iou T]\n\n"
    "Scores tracks (MOT rows frame,id,left,top,width,height,...) against ground truth and prints\n"
    "one JSON object: mota motp idf1 idp idr recall precision num_false_positives num_misses\n"
    "num_switches num_fragmentations mostly_tracked partially_tracked mostly_lost hota deta assa\n"
    "loca. CLEAR MOT and the identity metrics match at IoU >= T (default 0.5) as py-motmetrics\n"
    "does; motp is the mean 1 - IoU of the matches (py-motmetrics' convention: lower is better).\n"
    "HOTA, DetA, AssA and LocA are TrackEval's, averaged over alpha 0.05..0.95.\n\n"
    "Options:\n"
    "  --gt FILE        ground truth\n"
    "  --pred FILE      the tracker's output\n"
    "  --frames A-B     score frames A to B only (both included)\n"
    "  --iou T          matching threshold, 0 < T <= 1 (default 0.5)\n"
    "  -h, --help       show this help\n";

constexpr const char* kGroundUsage =
    "Usage: campos eval ground --gt GT.csv --pred WORLD.csv [--frames A-B] [--radius R]\n\n"
    "Scores positions on the ground (rows frame,id,x,y[,...] in metres; a header row is skipped)\n"
    "as the WILDTRACK/MVDet evaluation does: per frame, predictions are matched one-to-one to\n"
    "the truth within R metres (default 0.5). Prints one JSON object: moda modp precision recall\n"
    "median_error_m p90_error_m rmse_m idf1 num_switches (and the counts). MODP is the mean of\n"
    "1 - d / R over the matches. --frames A-B scores frames A to B only (both included).\n";

int UsageError(const std::string& message) {
  return CommandUsageError("eval", "eval mot", message);
}

// "A-B" with A <= B into *first and *last.
bool ParseFrameRange(const std::string& v, long* first, long* last) {
  const std::size_t dash = v.find('-');
  auto parse = [](std::string_view s, long* out) {
    auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), *out);
    return ec == std::errc() && end == s.data() + s.size();
  };
  return dash != std::string::npos && parse(std::string_view(v).substr(0, dash), first) &&
         parse(std::string_view(v).substr(dash + 1), last) && *first <= *last;
}

int RunEvalGround(const std::vector<std::string>& args) {
  std::string gt_path;
  std::string pred_path;
  double radius = 0.5;
  long first = 0;
  long last = -1;  // all frames
  for (std::size_t i = 1; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "-h" || a == "--help") {
      std::fputs(kGroundUsage, stdout);
      return 0;
    }
    if (i + 1 >= args.size()) return UsageError("option '" + a + "' needs a value");
    const std::string& v = args[++i];
    if (a == "--gt") {
      gt_path = v;
    } else if (a == "--pred") {
      pred_path = v;
    } else if (a == "--frames") {
      if (!ParseFrameRange(v, &first, &last)) {
        return UsageError("--frames must be A-B with A <= B, not '" + v + "'");
      }
    } else if (a == "--radius") {
      char* end = nullptr;
      radius = std::strtod(v.c_str(), &end);
      if (end == v.c_str() || *end != '\0' || !(radius > 0 && radius < 1000)) {
        return UsageError("--radius must be a positive number of metres");
      }
    } else {
      return UsageError("unknown option '" + a + "'");
    }
  }
  if (gt_path.empty() || pred_path.empty()) return UsageError("both --gt and --pred are needed");
  auto load =
      [&](const std::string& path) -> engine::Result<std::vector<engine::eval::GroundPoint>> {
    auto text = ReadTextFile(path);
    if (!text.ok()) return text.status();
    auto points = engine::eval::ParseGroundCsv(*text);
    if (!points.ok()) return engine::InvalidArgument(path + ": " + points.status().message());
    if (last < first) return points;
    std::vector<engine::eval::GroundPoint> kept;
    for (const auto& p : *points) {
      if (p.frame >= first && p.frame <= last) kept.push_back(p);
    }
    return kept;
  };
  auto gt = load(gt_path);
  auto pred = gt.ok() ? load(pred_path) : gt;
  if (!gt.ok() || !pred.ok()) {
    std::fprintf(stderr, "campos eval: %s\n",
                 (!gt.ok() ? gt.status() : pred.status()).message().c_str());
    return 1;
  }
  engine::eval::GroundMetrics m = engine::eval::EvaluateGround(*gt, *pred, radius);
  nlohmann::ordered_json out = {
      {"moda", m.moda},
      {"modp", m.modp},
      {"precision", m.precision},
      {"recall", m.recall},
      {"median_error_m", m.median_error_m},
      {"p90_error_m", m.p90_error_m},
      {"rmse_m", m.rmse_m},
      {"idf1", m.idf1},
      {"num_switches", m.num_switches},
      {"num_truth", m.num_truth},
      {"num_predicted", m.num_predicted},
      {"num_matches", m.num_matches},
      {"num_false_positives", m.num_false_positives},
      {"num_misses", m.num_misses},
  };
  std::printf("%s\n", out.dump().c_str());
  return 0;
}

}  // namespace

int RunEval(const std::vector<std::string>& args) {
  if (args.empty() || args[0] == "-h" || args[0] == "--help") {
    std::fputs(kUsage, args.empty() ? stderr : stdout);
    return args.empty() ? 2 : 0;
  }
  if (args[0] == "ground") return RunEvalGround(args);
  if (args[0] != "mot") {
    return UsageError("unknown evaluation '" + args[0] + "'; try 'mot' or 'ground'");
  }
  std::string gt_path;
  std::string pred_path;
  long first = 0;
  long last = -1;
  double iou = 0.5;
  for (std::size_t i = 1; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "-h" || a == "--help") {
      std::fputs(kUsage, stdout);
      return 0;
    }
    if (i + 1 >= args.size()) return UsageError("option '" + a + "' needs a value");
    const std::string& v = args[++i];
    if (a == "--gt") {
      gt_path = v;
    } else if (a == "--pred") {
      pred_path = v;
    } else if (a == "--frames") {
      if (!ParseFrameRange(v, &first, &last)) {
        return UsageError("--frames must be A-B with A <= B, not '" + v + "'");
      }
    } else if (a == "--iou") {
      char* end = nullptr;
      iou = std::strtod(v.c_str(), &end);
      if (end == v.c_str() || *end != '\0' || !(iou > 0 && iou <= 1)) {
        return UsageError("--iou must be a number above 0 and at most 1");
      }
    } else {
      return UsageError("unknown option '" + a + "'");
    }
  }
  if (gt_path.empty() || pred_path.empty()) return UsageError("both --gt and --pred are needed");

  auto load = [&](const std::string& path) -> engine::Result<std::vector<engine::eval::MotBox>> {
    auto text = ReadTextFile(path);
    if (!text.ok()) return text.status();
    auto boxes = engine::eval::ParseMot(*text);
    if (!boxes.ok()) return engine::InvalidArgument(path + ": " + boxes.status().message());
    if (last >= first && last >= 0) {
      std::vector<engine::eval::MotBox> kept;
      for (const auto& b : *boxes) {
        if (b.frame >= first && b.frame <= last) kept.push_back(b);
      }
      return kept;
    }
    return boxes;
  };
  auto gt = load(gt_path);
  if (!gt.ok()) {
    std::fprintf(stderr, "campos eval: %s\n", gt.status().message().c_str());
    return 1;
  }
  auto pred = load(pred_path);
  if (!pred.ok()) {
    std::fprintf(stderr, "campos eval: %s\n", pred.status().message().c_str());
    return 1;
  }
  engine::eval::MotMetrics m = engine::eval::EvaluateMot(*gt, *pred, iou);
  nlohmann::ordered_json out = {
      {"mota", m.mota},
      {"motp", m.motp},
      {"idf1", m.idf1},
      {"idp", m.idp},
      {"idr", m.idr},
      {"recall", m.recall},
      {"precision", m.precision},
      {"num_false_positives", m.num_false_positives},
      {"num_misses", m.num_misses},
      {"num_switches", m.num_switches},
      {"num_fragmentations", m.num_fragmentations},
      {"mostly_tracked", m.mostly_tracked},
      {"partially_tracked", m.partially_tracked},
      {"mostly_lost", m.mostly_lost},
      {"hota", m.hota},
      {"deta", m.deta},
      {"assa", m.assa},
      {"loca", m.loca},
      {"num_objects", m.num_objects},
      {"num_unique_objects", m.num_unique_objects},
  };
  std::printf("%s\n", out.dump().c_str());
  return 0;
}

}  // namespace campos::server
