// Small videos and image sequences for the ingestion tests, written with OpenCV into a temp dir.
#pragma once

#include <string>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

namespace campos::server::ingest::testing {

// The frame i of a test clip: a flat grey level that tells frames apart.
inline cv::Mat TestImage(int i, cv::Size size = {64, 48}) {
  return cv::Mat(size, CV_8UC3, cv::Scalar::all((i * 20) % 250 + 5));
}

// An MJPG .avi of `frames` frames at `fps`; false when OpenCV cannot write one.
inline bool WriteTestVideo(const std::string& path, int frames, double fps,
                           cv::Size size = {64, 48}) {
  cv::VideoWriter writer(path, cv::CAP_FFMPEG, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), fps,
                         size);
  if (!writer.isOpened()) return false;
  for (int i = 0; i < frames; ++i) writer.write(TestImage(i, size));
  return true;
}

}  // namespace campos::server::ingest::testing
