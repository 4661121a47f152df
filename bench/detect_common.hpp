// Shared by the detection benchmarks: reading MOT files and the video's frames.
#pragma once

#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

namespace campos::bench {

// One MOT row "frame,id,left,top,width,height[,score,...]"; the score is 1 without a 7th column.
struct MotRow {
  long frame = 0;
  cv::Rect2f box;
  double score = 1;
};

// Every row of a MOT file with at least six columns (none for a file that cannot be read).
inline std::vector<MotRow> ReadMotRows(const std::string& path) {
  std::vector<MotRow> rows;
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    std::stringstream row(line);
    std::string cell;
    std::vector<double> v;
    while (std::getline(row, cell, ',')) v.push_back(std::stod(cell));
    if (v.size() < 6) continue;
    rows.push_back({static_cast<long>(v[0]),
                    cv::Rect2f(static_cast<float>(v[2]), static_cast<float>(v[3]),
                               static_cast<float>(v[4]), static_cast<float>(v[5])),
                    v.size() > 6 ? v[6] : 1.0});
  }
  return rows;
}

// MOT boxes by frame, frames in [first, last], rows whose score (the 7th column, when there is
// one) is at least `min_score`.
inline std::map<long, std::vector<cv::Rect2f>> ReadMotBoxes(const std::string& path, long first,
                                                            long last, double min_score = 0) {
  std::map<long, std::vector<cv::Rect2f>> boxes;
  for (const MotRow& r : ReadMotRows(path)) {
    if (r.frame < first || r.frame > last || r.score < min_score) continue;
    boxes[r.frame].push_back(r.box);
  }
  return boxes;
}

// Up to `count` frames of a video, resized to `size` when it is not empty.
inline std::vector<cv::Mat> ReadFrames(const std::string& path, int count, cv::Size size = {}) {
  std::vector<cv::Mat> frames;
  cv::VideoCapture capture(path);
  cv::Mat frame;
  while (static_cast<int>(frames.size()) < count && capture.read(frame)) {
    if (size.area() > 0 && frame.size() != size) {
      cv::Mat resized;
      cv::resize(frame, resized, size, 0, 0, cv::INTER_AREA);
      frames.push_back(resized);
    } else {
      frames.push_back(frame.clone());
    }
  }
  return frames;
}

}  // namespace campos::bench
