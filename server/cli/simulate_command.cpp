#include "server/cli/simulate_command.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>
#include <optional>
#include <set>
#include <thread>

#include <nlohmann/json.hpp>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "api/calibration_json.hpp"
#include "api/scene_json.hpp"
#include "engine/sim/live_scene.hpp"
#include "engine/sim/scene.hpp"
#include "server/cli/flags.hpp"
#include "server/cli/progress.hpp"

namespace campos::server::cli {
namespace {

namespace fs = std::filesystem;
namespace sim = engine::sim;
using engine::Result;
using engine::Status;
using nlohmann::json;
using nlohmann::ordered_json;

constexpr const char* kUsage =
    "Usage: campos simulate --out DIR [OPTIONS]\n\n"
    "Renders a simulated camera network (a paved site, walls and posts, a swaying tree, people\n"
    "walking, stopping, entering and leaving, their soft shadows, slow light changes, sensor\n"
    "noise, optional lens distortion) with its exact ground truth. Seeded: the same options give\n"
    "the same files. Writes into DIR:\n"
    "  site.json              the site's bounds and each camera's name, files and calibration\n"
    "                         (the calibration JSON of `campos calibrate`)\n"
    "  scene.json             the scene as rendered, in the format below (--scene reads it)\n"
    "  CAMERA.mp4             one H.264 video per camera (FFmpeg); if this machine cannot write\n"
    "                         H.264: MPEG-4 part 2 (.mp4), else Motion JPEG (.avi), said on "
    "stderr\n"
    "  CAMERA/%06d.png        instead of the video, with --images (frames from 000001)\n"
    "  gt/CAMERA.txt          MOT ground truth of the people each camera sees:\n"
    "                           frame,id,left,top,width,height,1,-1,-1,visibility\n"
    "                         frames from 1; pixels with (0, 0) the centre of the top-left one;\n"
    "                         the box of the whole projected body (hidden parts included), "
    "clipped\n"
    "                         to the image; visibility: the share of its pixels nothing nearer\n"
    "                         hides (people, walls, the tree)\n"
    "  gt/world.csv           frame,id,x,y,height of every person present (metres, world frame;\n"
    "                         people also walk up to 1.2 m outside the site to enter and leave)\n"
    "  gt/CAMERA-mask/%06d.png  with --masks: 255 on people's pixels (not their shadows)\n"
    "A progress bar and a summary go to stderr.\n\n"
    "Options:\n"
    "  --out DIR                where to write (made if missing)\n"
    "  --scene FILE.json        the scene (format below); without it, the default scene: a\n"
    "                           20 m x 15 m site with a wall, two posts and a tree\n"
    "  --cameras N              cameras placed around the site (default 4; not with a scene\n"
    "                           file that lists its cameras)\n"
    "  --targets M              people on the site at once (default 5)\n"
    "  --seconds S              duration (default 30)\n"
    "  --fps F                  frames per second (default 10)\n"
    "  --size WxH               image size of the placed cameras (default 640x480)\n"
    "  --seed K                 seed (default 1)\n"
    "  --masks                  also write the per-pixel masks\n"
    "  --images                 write PNG image sequences instead of videos\n"
    "  --stream CAMERA          instead of videos and ground truth, write CAMERA's frames to\n"
    "                           stdout in real time, for ever (raw BGR, 3 x width x height\n"
    "                           bytes a frame; the scene loops after --seconds): a live\n"
    "                           simulated camera for an encoder such as the compose demo's\n"
    "                           RTSP camera. DIR gets scene.json and site.json only\n"
    "  -h, --help               show this help\n"
    "The options override the scene file's values.\n\n"
    "Scene file: a JSON object; every key may be left out (its default is used; boxes and trees\n"
    "default to none); unknown keys are refused. Units: metres, seconds, degrees, colours as\n"
    "[blue, green, red] 0-255; world X, Y on the ground (Z = 0, up), the site [0, size_x_m] x\n"
    "[0, size_y_m].\n"
    "  {\"seed\": 1, \"fps\": 10, \"duration_s\": 30,\n"
    "   \"site\": {\"size_x_m\": 20, \"size_y_m\": 15},\n"
    "   \"cameras\": [                               cameras given one by one, either way:\n"
    "     {\"name\": \"gate\", \"calibration\": {...}},    a calibration JSON (ground_z_m 0)\n"
    "     {\"name\": \"pole\", \"image_size\": {\"width\": 640, \"height\": 480},\n"
    "      \"horizontal_fov_deg\": 70, \"position_m\": [10, -1, 5], \"look_at_m\": [10, 7.5, 0],\n"
    "      \"distortion\": {\"model\": \"opencv\", \"k1\": -0.2, \"k2\": 0, \"p1\": 0, \"p2\": 0,\n"
    "                     \"k3\": 0}}],\n"
    "   \"auto_cameras\": {\"count\": 4, \"image_size\": {...}, \"horizontal_fov_deg\": 70,\n"
    "     \"min_height_m\": 4, \"max_height_m\": 7, \"setback_m\": 1, \"distortion\": {...},\n"
    "     \"name_prefix\": \"cam\"},                 or placed evenly around the site, looking at\n"
    "                                              its centre (the default: 4 cameras)\n"
    "   \"boxes\": [{\"centre_m\": [6, 9.3], \"length_m\": 4, \"width_m\": 0.25, \"height_m\": "
    "1.2,\n"
    "              \"yaw_deg\": 10, \"colour_bgr\": [120, 140, 165]}],\n"
    "   \"trees\": [{\"position_m\": [17, 12], \"trunk_height_m\": 2.2, \"trunk_radius_m\": 0.15,\n"
    "              \"crown_radius_m\": 1.4, \"crown_half_height_m\": 1.1, \"sway_amplitude_m\": "
    "0.25,\n"
    "              \"sway_period_s\": 3, \"sway_direction_deg\": 20, \"crown_colour_bgr\": [...],\n"
    "              \"trunk_colour_bgr\": [...]}],\n"
    "   \"targets\": {\"count\": 5, \"min_speed_mps\": 0.8, \"max_speed_mps\": 1.6,\n"
    "     \"min_height_m\": 1.5, \"max_height_m\": 1.9, \"stop_probability\": 0.25,\n"
    "     \"min_stop_s\": 2, \"max_stop_s\": 8, \"min_waypoints\": 2, \"max_waypoints\": 5,\n"
    "     \"min_respawn_s\": 1, \"max_respawn_s\": 5, \"colours_bgr\": [[40, 40, 200], ...]},\n"
    "   \"lighting\": {\"sun_azimuth_deg\": 35, \"sun_elevation_deg\": 50, \"ambient\": 0.55,\n"
    "     \"shadow_strength\": 0.45, \"shadow_softness\": 0.02, \"illumination_amplitude\": 0.06,\n"
    "     \"illumination_period_s\": 60},\n"
    "   \"sensor\": {\"noise_sigma\": 2.5},\n"
    "   \"ground\": {\"style\": \"tiles\" | \"asphalt\" | \"grass\", \"tile_size_m\": 0.6,\n"
    "     \"texels_per_m\": 40, \"margin_m\": 10}}\n"
    "Exit codes: 0 done, 1 a file could not be read or written, 2 bad arguments or scene.\n";

int Failure(const std::string& message) {
  std::fprintf(stderr, "campos simulate: %s\n", message.c_str());
  return 1;
}

bool ParseSize(const std::string& text, cv::Size* out) {
  int w = 0, h = 0;
  char x = 0, rest = 0;
  if (std::sscanf(text.c_str(), "%d%c%d%c", &w, &x, &h, &rest) != 3 || x != 'x' || w < 16 ||
      h < 16 || w > 8192 || h > 8192) {
    return false;
  }
  *out = {w, h};
  return true;
}

// --- outputs -----------------------------------------------------------------------------------

Status WriteText(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) return engine::Unavailable("cannot write " + path.string());
  out << text;
  out.flush();
  if (!out) return engine::ResourceExhausted("cannot write " + path.string() + " (disk full?)");
  return Status::Ok();
}

// The video codecs tried, best first.
struct Codec {
  const char* fourcc;
  const char* extension;
  const char* name;
};
constexpr Codec kCodecs[] = {
    {"avc1", ".mp4", "H.264 (avc1)"},
    {"mp4v", ".mp4", "MPEG-4 part 2 (mp4v)"},
    {"MJPG", ".avi", "Motion JPEG (MJPG)"},
};

// One camera's outputs.
struct CameraOutput {
  std::string name;
  std::string video;  // file name in DIR, or the image pattern "NAME/%06d.png"
  cv::VideoWriter writer;
  fs::path frames_dir;  // with --images
  fs::path mask_dir;    // with --masks
  std::ofstream gt;
};

cv::VideoWriter OpenWriter(const fs::path& path, const Codec& codec, double fps, cv::Size size) {
  cv::VideoWriter w;
  const int fourcc =
      cv::VideoWriter::fourcc(codec.fourcc[0], codec.fourcc[1], codec.fourcc[2], codec.fourcc[3]);
  w.open(path.string(), cv::CAP_FFMPEG, fourcc, fps, size, true);
  return w;
}

std::string FramePath(const fs::path& dir, long frame) {
  char name[32];
  std::snprintf(name, sizeof name, "%06ld.png", frame);
  return (dir / name).string();
}

}  // namespace

namespace {

// site.json: the site's bounds, and each camera's name, video, ground truth and calibration.
Status WriteSite(const sim::LiveScene& live, const fs::path& dir,
                 const std::vector<std::string>& videos, bool ground_truth) {
  const sim::Scene& scene = live.scene();
  ordered_json site;
  site["version"] = 1;
  site["site"] = {{"min_m", {0.0, 0.0}}, {"max_m", {scene.site.size_x_m, scene.site.size_y_m}}};
  site["fps"] = scene.fps;
  site["frames"] = live.frame_count();
  site["seed"] = scene.seed;
  if (ground_truth) site["world_truth"] = "gt/world.csv";
  site["cameras"] = ordered_json::array();
  for (int c = 0; c < live.camera_count(); ++c) {
    ordered_json camera = {{"name", live.camera(c).name},
                           {"video", videos[static_cast<std::size_t>(c)]}};
    if (ground_truth) camera["ground_truth"] = "gt/" + live.camera(c).name + ".txt";
    camera["calibration"] = api::CalibrationToJson(live.calibration(c));
    site["cameras"].push_back(std::move(camera));
  }
  return WriteText(dir / "site.json", site.dump(2) + "\n");
}

// --stream: frame floor(elapsed x fps) of one camera, raw BGR on stdout, paced in real time.
// A reader that falls behind (or is away: the pipe blocks) skips frames rather than lagging.
// Ends with 0 when stdout closes.
int StreamCamera(const sim::LiveScene& live, const fs::path& dir, const std::string& name) {
  auto index = live.CameraIndex(name);
  if (!index.ok()) return UsageError("simulate", index.status().message());
  std::vector<std::string> videos(static_cast<std::size_t>(live.camera_count()), "");
  videos[static_cast<std::size_t>(*index)] = "-";
  if (Status s = WriteSite(live, dir, videos, false); !s.ok()) return Failure(s.message());
  std::signal(SIGPIPE, SIG_IGN);
  const cv::Size size = live.camera(*index).model.image_size;
  std::fprintf(stderr,
               "campos simulate: streaming camera %s on stdout: %dx%d BGR (%d bytes a frame) at "
               "%g fps; the scene loops every %ld frames\n",
               name.c_str(), size.width, size.height, size.area() * 3, live.fps(),
               live.frame_count());
  using Clock = std::chrono::steady_clock;
  const Clock::time_point start = Clock::now();
  const double fps = live.fps();
  for (;;) {
    const double elapsed = std::chrono::duration<double>(Clock::now() - start).count();
    const long k = static_cast<long>(std::floor(elapsed * fps));
    auto f = live.Render(*index, k);
    if (!f.ok()) return Failure("frame " + std::to_string(k) + ": " + f.status().message());
    const cv::Mat& image = f->image;
    for (int row = 0; row < image.rows; ++row) {
      const std::size_t bytes = static_cast<std::size_t>(image.cols) * 3;
      if (std::fwrite(image.ptr(row), 1, bytes, stdout) != bytes) return 0;  // reader gone
    }
    if (std::fflush(stdout) != 0) return 0;
    std::this_thread::sleep_until(
        start + std::chrono::duration_cast<Clock::duration>(
                    std::chrono::duration<double>(static_cast<double>(k + 1) / fps)));
  }
}

// Everything the flags set; -1 (or an empty size): not given, the scene's value stands.
struct SimulateOptions {
  std::string out_dir;
  std::string scene_path;
  long cameras = -1, targets = -1, seed = -1;
  double seconds = -1, fps = -1;
  cv::Size size;
  bool masks = false, images = false;
  std::string stream_camera;
};

void DeclareFlags(Flags* flags, SimulateOptions* o) {
  flags->Text("--out", "needs a directory", &o->out_dir, /*empty_ok=*/false);
  flags->Text("--scene", "needs a file", &o->scene_path, /*empty_ok=*/false);
  flags->Number("--cameras", "needs 1 to 64", &o->cameras,
                [](long v) { return v >= 1 && v <= 64; });
  flags->Number("--targets", "needs 0 to 200", &o->targets,
                [](long v) { return v >= 0 && v <= 200; });
  flags->Number("--seconds", "needs a duration in (0, 86400]", &o->seconds,
                [](double v) { return v > 0 && v <= 86400; });
  flags->Number("--fps", "needs (0, 240]", &o->fps, [](double v) { return v > 0 && v <= 240; });
  flags->Value("--size", "needs WIDTHxHEIGHT, 16 to 8192 pixels a side, such as 640x480",
               [o](const std::string& v) { return ParseSize(v, &o->size); });
  flags->Number("--seed", "needs a number in [0, 4294967295]", &o->seed,
                [](long v) { return v >= 0 && v <= 4294967295L; });
  flags->Switch("--masks", &o->masks);
  flags->Switch("--images", &o->images);
  flags->Text("--stream", "needs a camera name", &o->stream_camera, /*empty_ok=*/false);
}

// The scene: the default one, or the file's, then the options over it. kInvalidArgument: the
// options or the scene are wrong (a usage error); anything else: the file could not be read.
Result<sim::Scene> MakeScene(const SimulateOptions& o) {
  sim::Scene scene;
  if (o.scene_path.empty()) {
    scene = sim::DefaultScene(o.cameras > 0 ? static_cast<int>(o.cameras) : 4,
                              o.targets >= 0 ? static_cast<int>(o.targets) : 5,
                              o.seconds > 0 ? o.seconds : 30, o.fps > 0 ? o.fps : 10,
                              o.size.area() > 0 ? o.size : cv::Size(640, 480),
                              o.seed >= 0 ? static_cast<std::uint32_t>(o.seed) : 1);
  } else {
    auto read = api::ReadSceneFile(o.scene_path, static_cast<int>(std::max(0L, o.cameras)), o.size);
    if (!read.ok()) return read.status();
    scene = std::move(read).value();
    if (o.targets >= 0) scene.targets.count = static_cast<int>(o.targets);
    if (o.seconds > 0) scene.duration_s = o.seconds;
    if (o.fps > 0) scene.fps = o.fps;
    if (o.seed >= 0) scene.seed = static_cast<std::uint32_t>(o.seed);
  }
  std::string why;
  if (!scene.IsValid(&why)) {
    return engine::InvalidArgument((o.scene_path.empty() ? "" : "scene " + o.scene_path + ": ") +
                                   why);
  }
  return scene;
}

// The directories, then scene.json: a bad --out fails before any rendering.
Status PrepareDirectory(const sim::Scene& scene, const SimulateOptions& o, const fs::path& dir) {
  std::error_code ec;
  fs::create_directories(o.stream_camera.empty() ? dir / "gt" : dir, ec);
  if (ec) return engine::Unavailable("cannot make " + (dir / "gt").string() + ": " + ec.message());
  for (const sim::SimCamera& c : scene.cameras) {
    if (o.images) fs::create_directories(dir / c.name, ec);
    if (!ec && o.masks) fs::create_directories(dir / "gt" / (c.name + "-mask"), ec);
    if (ec) {
      return engine::Unavailable("cannot make the directories of camera " + c.name + ": " +
                                 ec.message());
    }
  }
  return WriteText(dir / "scene.json", api::SceneToJson(scene).dump(2) + "\n");
}

// One output per camera; the first camera finds the best codec this machine can write (*codec;
// null with --images).
Status OpenOutputs(const sim::LiveScene& live, const SimulateOptions& o, const fs::path& dir,
                   std::vector<std::unique_ptr<CameraOutput>>* outputs, const Codec** codec) {
  for (int c = 0; c < live.camera_count(); ++c) {
    auto out = std::make_unique<CameraOutput>();
    const sim::SimCamera& cam = live.camera(c);
    out->name = cam.name;
    if (o.images) {
      out->frames_dir = dir / cam.name;
      out->video = cam.name + "/%06d.png";
    } else {
      for (const Codec& k : kCodecs) {
        if (*codec != nullptr && &k != *codec) continue;
        const fs::path path = dir / (cam.name + k.extension);
        out->writer = OpenWriter(path, k, live.fps(), cam.model.image_size);
        if (out->writer.isOpened()) {
          if (*codec == nullptr && &k != &kCodecs[0]) {
            std::fprintf(stderr,
                         "campos simulate: the H.264 (avc1) writer does not open on this "
                         "machine; writing %s\n",
                         k.name);
          }
          *codec = &k;
          out->video = cam.name + k.extension;
          break;
        }
        std::error_code ignored;
        fs::remove(path, ignored);
      }
      if (!out->writer.isOpened()) {
        return engine::Unavailable("cannot open a video writer for " + (dir / cam.name).string() +
                                   " (tried H.264, MPEG-4 and Motion JPEG through FFmpeg)");
      }
    }
    if (o.masks) out->mask_dir = dir / "gt" / (cam.name + "-mask");
    out->gt.open(dir / "gt" / (cam.name + ".txt"), std::ios::trunc);
    if (!out->gt) {
      return engine::Unavailable("cannot write " + (dir / "gt" / (cam.name + ".txt")).string());
    }
    outputs->push_back(std::move(out));
  }
  return Status::Ok();
}

// What the rendering did, for the summary line.
struct RenderStats {
  long boxes = 0;
  std::vector<double> ms;  // per frame and camera
};

// Every frame of every camera: its image (or video frame), mask, MOT ground truth, and the
// people's world positions into `world`.
Status RenderAll(const sim::LiveScene& live, const SimulateOptions& o,
                 std::vector<std::unique_ptr<CameraOutput>>& outputs, std::ostream& world,
                 RenderStats* stats) {
  const long frames = live.frame_count();
  Progress progress("simulate", frames * live.camera_count());
  stats->ms.reserve(static_cast<std::size_t>(frames * live.camera_count()));
  char line[200];
  const sim::RenderOptions options{o.masks};
  for (long k = 0; k < frames; ++k) {
    for (const sim::TargetState& p : live.People(k)) {
      std::snprintf(line, sizeof line, "%ld,%d,%.4f,%.4f,%.3f\n", k + 1, p.id, p.position_m.x(),
                    p.position_m.y(), p.height_m);
      world << line;
    }
    for (int c = 0; c < live.camera_count(); ++c) {
      CameraOutput& out = *outputs[static_cast<std::size_t>(c)];
      const auto t0 = std::chrono::steady_clock::now();
      auto f = live.Render(c, k, options);
      stats->ms.push_back(
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
      if (!f.ok()) {
        return engine::Internal("frame " + std::to_string(k + 1) + ": " + f.status().message());
      }
      if (o.images) {
        if (!cv::imwrite(FramePath(out.frames_dir, k + 1), f->image)) {
          return engine::Unavailable("cannot write " + FramePath(out.frames_dir, k + 1));
        }
      } else {
        out.writer.write(f->image);
      }
      if (o.masks && !cv::imwrite(FramePath(out.mask_dir, k + 1), f->mask)) {
        return engine::Unavailable("cannot write " + FramePath(out.mask_dir, k + 1));
      }
      for (const sim::TargetTruth& t : f->truth) {
        std::snprintf(line, sizeof line, "%ld,%d,%.2f,%.2f,%.2f,%.2f,1,-1,-1,%.3f\n", k + 1, t.id,
                      t.box_px.x, t.box_px.y, t.box_px.width, t.box_px.height, t.visibility);
        out.gt << line;
        ++stats->boxes;
      }
      progress.Update(k * live.camera_count() + c + 1);
    }
  }
  progress.Finish(frames * live.camera_count());
  for (auto& out : outputs) {
    out->writer.release();
    out->gt.flush();
    if (!out->gt) return engine::Unavailable("writing gt/" + out->name + ".txt failed");
  }
  return Status::Ok();
}

}  // namespace

int RunSimulate(const std::vector<std::string>& args) {
  SimulateOptions o;
  Flags flags("simulate", kUsage);
  DeclareFlags(&flags, &o);
  if (auto exit = flags.ParseOrExit(args)) return *exit;
  if (o.out_dir.empty()) return flags.UsageError("--out DIR is required");
  if (!o.stream_camera.empty() && (o.images || o.masks)) {
    return flags.UsageError("--stream writes frames to stdout: not with --images or --masks");
  }
  auto scene = MakeScene(o);
  if (!scene.ok()) {
    return scene.status().code() == engine::StatusCode::kInvalidArgument
               ? flags.UsageError(scene.status().message())
               : Failure(scene.status().message());
  }
  const fs::path dir(o.out_dir);
  if (Status s = PrepareDirectory(*scene, o, dir); !s.ok()) return Failure(s.message());
  auto live = sim::LiveScene::Create(*scene);
  if (!live.ok()) return flags.UsageError(live.status().message());
  if (!o.stream_camera.empty()) return StreamCamera(*live, dir, o.stream_camera);

  std::vector<std::unique_ptr<CameraOutput>> outputs;
  const Codec* codec = nullptr;
  if (Status s = OpenOutputs(*live, o, dir, &outputs, &codec); !s.ok()) return Failure(s.message());
  // site.json: what the rest of campos needs to use the output as a site.
  std::vector<std::string> videos;
  for (const auto& out : outputs) videos.push_back(out->video);
  if (Status s = WriteSite(*live, dir, videos, true); !s.ok()) return Failure(s.message());
  std::ofstream world(dir / "gt" / "world.csv", std::ios::trunc);
  if (!world) return Failure("cannot write " + (dir / "gt" / "world.csv").string());
  world << "frame,id,x,y,height\n";
  RenderStats stats;
  if (Status s = RenderAll(*live, o, outputs, world, &stats); !s.ok()) return Failure(s.message());
  world.flush();
  if (!world) return Failure("writing gt/world.csv failed");
  std::sort(stats.ms.begin(), stats.ms.end());
  const double median = stats.ms.empty() ? 0 : stats.ms[stats.ms.size() / 2];
  const cv::Size first = live->camera(0).model.image_size;
  std::fprintf(stderr,
               "campos simulate: %d cameras x %ld frames (%dx%d, %g fps) in %s: %s, %ld "
               "ground-truth boxes, %d people; rendering %.2f ms per frame (median)\n",
               live->camera_count(), live->frame_count(), first.width, first.height, scene->fps,
               dir.string().c_str(),
               o.images ? "PNG image sequences" : (std::string(codec->name) + " videos").c_str(),
               stats.boxes, live->world().people(), median);
  return 0;
}

}  // namespace campos::server::cli
