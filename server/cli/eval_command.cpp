#include "server/cli/eval_command.hpp"

#include <charconv>
#include <cstdio>
#include <optional>
#include <utility>

#include <nlohmann/json.hpp>

#include "engine/eval/ground_metrics.hpp"
#include "engine/eval/mot_metrics.hpp"
#include "server/cli/config.hpp"  // ReadTextFile
#include "server/cli/flags.hpp"

namespace campos::server::cli {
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

// The flags both evaluations take: --gt, --pred and --frames A-B (both included).
struct EvalInputs {
  std::string gt_path;
  std::string pred_path;
  long first = 0;
  long last = -1;  // last < first: all frames

  void Declare(Flags* flags) {
    flags->Text("--gt", "needs a value", &gt_path);
    flags->Text("--pred", "needs a value", &pred_path);
    flags->Value("--frames", "must be A-B with A <= B",
                 [this](const std::string& v) { return ParseFrameRange(v, &first, &last); });
  }

  // Parses the command line (after the flags of the evaluation's own); nullopt: run.
  std::optional<int> Parse(Flags* flags, const std::vector<std::string>& args) {
    if (auto exit = flags->ParseOrExit(args)) return exit;
    if (gt_path.empty() || pred_path.empty()) {
      return flags->UsageError("both --gt and --pred are needed");
    }
    return std::nullopt;
  }

  // Parses a file's rows with `parse`, keeping the frames asked for.
  template <typename Row, typename Parse>
  engine::Result<std::vector<Row>> Load(const std::string& path, Parse parse) const {
    auto text = ReadTextFile(path);
    if (!text.ok()) return text.status();
    engine::Result<std::vector<Row>> rows = parse(*text);
    if (!rows.ok()) return engine::InvalidArgument(path + ": " + rows.status().message());
    if (last < first) return rows;
    std::vector<Row> kept;
    for (const Row& r : *rows) {
      if (r.frame >= first && r.frame <= last) kept.push_back(r);
    }
    return kept;
  }

  // Both files, or the first failure (said on stderr) as an exit code.
  template <typename Row, typename Parse>
  std::optional<int> LoadBoth(Parse parse, std::vector<Row>* gt, std::vector<Row>* pred) const {
    for (auto [path, into] : {std::pair{&gt_path, gt}, std::pair{&pred_path, pred}}) {
      auto rows = Load<Row>(*path, parse);
      if (!rows.ok()) {
        std::fprintf(stderr, "campos eval: %s\n", rows.status().message().c_str());
        return 1;
      }
      *into = std::move(rows).value();
    }
    return std::nullopt;
  }
};

int RunEvalGround(const std::vector<std::string>& args) {
  EvalInputs in;
  double radius = 0.5;
  Flags flags("eval ground", kGroundUsage);
  in.Declare(&flags);
  flags.Number("--radius", "must be a positive number of metres", &radius,
               [](double r) { return r > 0 && r < 1000; });
  if (auto exit = in.Parse(&flags, args)) return *exit;
  std::vector<engine::eval::GroundPoint> gt, pred;
  if (auto failed = in.LoadBoth(engine::eval::ParseGroundCsv, &gt, &pred)) return *failed;
  engine::eval::GroundMetrics m = engine::eval::EvaluateGround(gt, pred, radius);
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
  const std::vector<std::string> rest(args.begin() + 1, args.end());
  if (args[0] == "ground") return RunEvalGround(rest);
  if (args[0] != "mot") {
    return UsageError("eval", "unknown evaluation '" + args[0] + "'; try 'mot' or 'ground'");
  }
  EvalInputs in;
  double iou = 0.5;
  Flags flags("eval mot", kUsage);
  in.Declare(&flags);
  flags.Number("--iou", "must be a number above 0 and at most 1", &iou,
               [](double t) { return t > 0 && t <= 1; });
  if (auto exit = in.Parse(&flags, rest)) return *exit;
  std::vector<engine::eval::MotBox> gt, pred;
  if (auto failed = in.LoadBoth(engine::eval::ParseMot, &gt, &pred)) return *failed;
  engine::eval::MotMetrics m = engine::eval::EvaluateMot(gt, pred, iou);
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

}  // namespace campos::server::cli
