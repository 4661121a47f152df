#include "server/cli/offline_io.hpp"

#include <cstdio>

#include "api/source_url.hpp"

namespace campos::server::cli {

engine::Status OpenVideo(const std::string& video, cv::VideoCapture* capture) {
  std::string path = video.rfind("file://", 0) == 0 ? video.substr(7) : video;
  const int backend = path.find('%') != std::string::npos ? cv::CAP_IMAGES : cv::CAP_FFMPEG;
  if (!capture->open(path, backend) || !capture->isOpened()) {
    return engine::NotFound("cannot open '" + api::MaskCredentials(video) +
                            "' as a video or image sequence");
  }
  return engine::Status::Ok();
}

long ExpectedFrames(cv::VideoCapture& capture, long max_frames) {
  long total = static_cast<long>(capture.get(cv::CAP_PROP_FRAME_COUNT));
  if (max_frames > 0 && (total <= 0 || total > max_frames)) total = max_frames;
  return total;
}

engine::Status RowOutput::Open(const std::string& path) {
  if (path.empty()) return engine::Status::Ok();
  file_.open(path);
  if (!file_) return engine::Unavailable("cannot write '" + path + "'");
  return engine::Status::Ok();
}

engine::Status OpenOfflineRun(const std::string& video, const std::string& out_path,
                              long max_frames, OfflineRun* run) {
  if (engine::Status s = OpenVideo(video, &run->capture); !s.ok()) return s;
  if (engine::Status s = run->output.Open(out_path); !s.ok()) return s;
  run->expected_frames = ExpectedFrames(run->capture, max_frames);
  const double fps = run->capture.get(cv::CAP_PROP_FPS);
  if (fps > 0) run->fps = fps;
  return engine::Status::Ok();
}

}  // namespace campos::server::cli
