#include "server/cli/track_command.hpp"

#include <chrono>
#include <cstdio>
#include <map>

#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "engine/calib/import.hpp"
#include "engine/detect/detector.hpp"
#include "engine/eval/mot_metrics.hpp"
#include "engine/pipeline/camera_pipeline.hpp"
#include "engine/track/tracker.hpp"
#include "server/cli/calibration_files.hpp"
#include "server/cli/config.hpp"  // ReadTextFile
#include "server/cli/detector_choice.hpp"
#include "server/cli/flags.hpp"
#include "server/cli/offline_io.hpp"
#include "server/cli/progress.hpp"

namespace campos::server::cli {
namespace {

constexpr const char* kUsage =
    "Usage: campos track VIDEO [OPTIONS]\n\n"
    "Detects and tracks moving targets in a video file or image sequence and writes MOT rows\n"
    "  frame,id,left,top,width,height,conf,-1,-1,-1   (frames from 1)\n"
    "and, with --class-column, the track's class after them.\n"
    "With --detections the detector is skipped: the tracker takes MOT detection rows\n"
    "(frame,-1,left,top,width,height,score,...) and still reads VIDEO for its optical flow.\n\n"
    "Options:\n"
    "  --detector motion|cnn|hybrid\n"
    "                           as campos detect takes it (default hybrid when the model is\n"
    "                           installed, else motion); cnn and hybrid track as a camera of the\n"
    "                           live service does (engine/pipeline), with the settings below\n"
    "  --model FILE             the CNN's ONNX file (default: the installed one)\n"
    "  --cnn-hz HZ              the hybrid's CNN runs a second of video (default 2.5)\n"
    "  --detect-fps F           frames analysed a second, as campos detect takes it\n"
    "  --analysis-long-side N   the working size's longer side, as campos detect takes it\n"
    "  --calibration FILE       the camera's calibration (cnn, hybrid): the tracker then knows\n"
    "                           a person's height in pixels at each foot position\n"
    "  --classes LIST           only the tracks of these classes, joined by ',' (person,car;\n"
    "                           unknown: the motion model's)\n"
    "  --class-column           end each row with the track's class\n"
    "  --background ours|mog2   background model (default ours)\n"
    "  --shadow TEST                    shadow test, as campos detect takes it (default both)\n"
    "  --detections FILE        use these detections instead of the detector\n"
    "  --min-score S            ignore given detections scoring under S (default 0)\n"
    "  --flow                   carry tracks through missed detections with optical flow\n"
    "  --min-hits N             hits that confirm a track (default 3 for motion and given\n"
    "                           detections; 2 for cnn and hybrid, as ByteTrack confirms a\n"
    "                           track on its second match, within a window of detector runs)\n"
    "  --max-coast N            frames a track lives without detection or flow (default 8)\n"
    "  --max-flow N             frames in a row a track may live on flow alone (default 40)\n"
    "  --max-standing N         frames a stopped, undetected target keeps its track (default\n"
    "                           600; 0: off)\n"
    "  --report-coasting N      report a missed track's predicted box for N frames (default 0)\n"
    "  --max-frames N           stop after N frames\n"
    "  --out FILE               write the rows to FILE (default: standard output)\n"
    "  -h, --help               show this help\n";

// Detections given as MOT rows (frame,-1,left,top,width,height,score,...), by frame; rows scoring
// under min_score are left out.
using GivenDetections = std::map<long, std::vector<std::pair<cv::Rect2f, double>>>;

engine::Result<GivenDetections> ReadGivenDetections(const std::string& path, double min_score) {
  auto text = ReadTextFile(path);
  if (!text.ok()) return text.status();
  GivenDetections given;
  // MOT rows; the score is the 7th column.
  std::size_t start = 0;
  long line = 0;
  while (start < text->size()) {
    std::size_t end = text->find('\n', start);
    if (end == std::string::npos) end = text->size();
    std::string row = text->substr(start, end - start);
    start = end + 1;
    ++line;
    if (row.find_first_not_of(" \r") == std::string::npos) continue;
    double f[7] = {0, 0, 0, 0, 0, 0, 1};
    int got = std::sscanf(row.c_str(), "%lf,%lf,%lf,%lf,%lf,%lf,%lf", &f[0], &f[1], &f[2], &f[3],
                          &f[4], &f[5], &f[6]);
    if (got < 6 || f[4] < 0 || f[5] < 0) {
      return engine::InvalidArgument(path + " line " + std::to_string(line) +
                                     ": expected frame,id,left,top,width,height,score");
    }
    if (f[6] < min_score) continue;
    given[static_cast<long>(f[0])].push_back(
        {cv::Rect2f(static_cast<float>(f[2]), static_cast<float>(f[3]), static_cast<float>(f[4]),
                    static_cast<float>(f[5])),
         f[6]});
  }
  return given;
}

}  // namespace

int RunTrack(const std::vector<std::string>& args) {
  std::vector<std::string> videos;
  std::string model_name = "ours";
  std::string calibration_path;
  DetectorFlags chosen;
  std::string shadow_name = "both";
  std::string detections_path;
  std::string out_path;
  double min_score = 0;
  long max_frames = -1;
  engine::track::TrackerOptions tracker_options;
  Flags flags("track", kUsage);
  flags.Text("--background", "needs a value", &model_name);
  chosen.AddTo(&flags);
  flags.Text("--calibration", "needs a file", &calibration_path);
  flags.Text("--shadow", "needs a value", &shadow_name);
  flags.Text("--detections", "needs a file", &detections_path);
  flags.Text("--out", "needs a file", &out_path);
  flags.Number("--min-score", "needs a number", &min_score);
  flags.Switch("--flow", &tracker_options.optical_flow);
  int min_hits = 0;  // 0: the kind's default
  flags.Number("--min-hits", "needs a number from 1", &min_hits, [](int n) { return n >= 1; });
  flags.Number("--max-coast", "needs a number", &tracker_options.max_coast_frames);
  flags.Number("--max-flow", "needs a number", &tracker_options.max_flow_frames);
  flags.Number("--max-standing", "needs a number", &tracker_options.max_standing_frames);
  flags.Number("--report-coasting", "needs a number", &tracker_options.report_coasting_frames);
  flags.Number("--max-frames", "needs a positive number", &max_frames,
               [](long n) { return n >= 1; });
  flags.Positionals("VIDEO", &videos);
  if (auto exit = flags.ParseOrExit(args)) return *exit;
  if (videos.size() > 1) return flags.UsageError("one video at a time");
  if (videos.empty()) return flags.UsageError("no video given");
  const std::string& video = videos.front();

  if (min_hits != 0) tracker_options.min_hits = min_hits;
  auto row_classes = ParseRowClasses(chosen.classes, chosen.class_column);
  if (!row_classes.ok()) return flags.UsageError(row_classes.status().message());
  GivenDetections given;
  if (!detections_path.empty()) {
    auto read = ReadGivenDetections(detections_path, min_score);
    if (!read.ok()) {
      std::fprintf(stderr, "campos track: %s\n", read.status().message().c_str());
      return 1;
    }
    given = std::move(read).value();
  }

  std::unique_ptr<engine::detect::Detector> detector;
  // The motion kind's rate and working size (the pipeline kinds' are the pipeline's).
  double motion_hz = 0;
  int motion_long_side = 0;
  std::unique_ptr<engine::pipeline::CameraPipeline> pipeline;
  if (detections_path.empty()) {
    auto choice = ChooseDetector(chosen.kind, chosen.model_path);
    if (!choice.ok()) {
      std::fprintf(stderr, "campos track: %s\n", choice.status().message().c_str());
      return 1;
    }
    if (!choice->note.empty()) std::fprintf(stderr, "campos track: %s\n", choice->note.c_str());
    if (choice->kind == engine::pipeline::DetectorKind::kMotion) {
      auto made = engine::detect::CreateDetector(model_name, shadow_name, {}, {});
      if (!made.ok()) return flags.UsageError(made.status().message());
      detector = std::move(*made);
      motion_hz = chosen.detect_fps;
      motion_long_side = chosen.analysis_long_side;
    } else {
      std::optional<engine::calib::Calibration> calibration;
      if (!calibration_path.empty()) {
        // Our calibration JSON, or a Tsai XML (as PETS 2009 publishes its cameras').
        engine::Result<engine::calib::Calibration> read = engine::InvalidArgument("unread");
        if (calibration_path.size() > 4 &&
            calibration_path.compare(calibration_path.size() - 4, 4, ".xml") == 0) {
          auto text = ReadTextFile(calibration_path);
          read = text.ok() ? engine::calib::ImportTsaiXml(*text, calibration_path)
                           : engine::Result<engine::calib::Calibration>(text.status());
        } else {
          read = ReadCalibration(calibration_path);
        }
        if (!read.ok()) {
          std::fprintf(stderr, "campos track: %s\n", read.status().message().c_str());
          return 1;
        }
        calibration = std::move(*read);
      }
      engine::pipeline::PipelineOptions options;
      options.detector = choice->kind;
      options.model = model_name;
      options.shadow = shadow_name;
      options.cnn_model = choice->model;
      options.hybrid = chosen.hybrid;
      options.detect_hz = chosen.detect_fps;
      options.analysis_long_side = chosen.analysis_long_side;
      options.tracker = tracker_options;
      if (min_hits == 0) options.tracker.min_hits = 2;
      auto made = engine::pipeline::CameraPipeline::Create(0, options, calibration);
      if (!made.ok()) return flags.UsageError(made.status().message());
      pipeline = std::move(*made);
    }
  }
  std::string error;
  if (!tracker_options.IsValid(&error)) return flags.UsageError(error);
  engine::track::Tracker tracker(tracker_options);

  OfflineRun io;
  if (engine::Status s = OpenOfflineRun(video, out_path, max_frames, &io); !s.ok()) {
    std::fprintf(stderr, "campos track: %s\n", s.message().c_str());
    return 1;
  }
  cv::VideoCapture& capture = io.capture;
  std::ostream* out = &io.output.stream();
  Progress progress("track", io.expected_frames);
  cv::Mat frame;
  cv::Mat working;
  engine::pipeline::AnalysisScale scale;
  engine::pipeline::CnnSchedule motion_rate(motion_hz);
  long frames = 0;
  long rows = 0;
  double ms = 0;
  char line[160];
  while ((max_frames < 0 || frames < max_frames) && capture.read(frame) && !frame.empty()) {
    ++frames;
    auto t0 = std::chrono::steady_clock::now();
    std::vector<cv::Rect2f> boxes;
    std::vector<double> scores;
    if (pipeline) {
      auto result = pipeline->Process(frame, io.TimeOf(frames - 1));
      if (!result.ok()) {
        std::fprintf(stderr, "\ncampos track: frame %ld: %s\n", frames,
                     result.status().message().c_str());
        return 1;
      }
      ms +=
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      for (const auto& t : result->tracks) {
        if (!row_classes->Keeps(t.cls)) continue;
        std::snprintf(line, sizeof line, "%ld,%ld,%.1f,%.1f,%.1f,%.1f,%.3f,-1,-1,-1%s\n", frames,
                      t.id, t.box_px.x, t.box_px.y, t.box_px.width, t.box_px.height,
                      t.detection >= 0 ? 1.0 : 0.5, row_classes->Tail(t.cls).c_str());
        *out << line;
        ++rows;
      }
      progress.Update(frames);
      continue;
    }
    if (detector) {
      if (!motion_rate.Due(io.TimeOf(frames - 1))) {  // passed over: no rows, the tracks wait
        progress.Update(frames);
        continue;
      }
      if (frames == 1)
        scale = engine::pipeline::ChooseAnalysisScale(frame.size(), motion_long_side);
      if (scale.factor > 1) cv::resize(frame, working, scale.working, 0, 0, cv::INTER_AREA);
      auto found = detector->Process(scale.factor > 1 ? working : frame);
      if (!found.ok()) {
        std::fprintf(stderr, "\ncampos track: frame %ld: %s\n", frames,
                     found.status().message().c_str());
        return 1;
      }
      for (const auto& d : *found) {
        boxes.push_back(engine::pipeline::ToStreamPixels(d, scale).box_px);
        scores.push_back(d.score);
      }
    } else if (auto it = given.find(frames); it != given.end()) {
      for (const auto& [box, score] : it->second) {
        boxes.push_back(box);
        scores.push_back(score);
      }
    }
    auto tracks = tracker.Update(boxes, frame);
    ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    for (const auto& t : tracks) {
      double conf = t.detection >= 0 ? scores[static_cast<std::size_t>(t.detection)] : 0.5;
      if (!row_classes->Keeps(t.cls)) continue;
      std::snprintf(line, sizeof line, "%ld,%ld,%.1f,%.1f,%.1f,%.1f,%.3f,-1,-1,-1%s\n", frames,
                    t.id, t.box_px.x, t.box_px.y, t.box_px.width, t.box_px.height, conf,
                    row_classes->Tail(t.cls).c_str());
      *out << line;
      ++rows;
    }
    progress.Update(frames);
  }
  progress.Finish(frames);
  out->flush();
  const auto& st = pipeline ? pipeline->tracker_stats() : tracker.stats();
  std::fprintf(stderr,
               "campos track: %ld frames, %ld rows, %ld tracks, %.2f ms per frame (mean, detection "
               "and tracking); %ld optical-flow updates, %ld split fragments",
               frames, rows, st.tracks_started, frames ? ms / frames : 0.0, st.flow_updates,
               st.split_fragments);
  if (pipeline) {
    std::fprintf(stderr,
                 "; detector %s, the CNN on %ld frames; %ld low-score and %ld motion-box updates, "
                 "%ld boxes off a person's size, %ld blobs split%s\n",
                 std::string(engine::pipeline::DetectorKindName(pipeline->detector_kind())).c_str(),
                 pipeline->detector_stats().cnn_runs, st.low_score_updates, st.continuation_updates,
                 st.size_rejected, st.blobs_split,
                 pipeline->positioning() ? "" : " (no calibration: no size gate)");
  } else {
    std::fprintf(stderr, "\n");
  }
  return *out ? 0 : 1;
}

}  // namespace campos::server::cli
