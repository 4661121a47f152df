// A background model for a static camera, in the spirit of OpenCV's BackgroundSubtractor: apply
// each frame in order, get its foreground mask. Implementations: the sample-based random model
// (vibe.hpp, ours, the paper's choice) and OpenCV's MOG2 (mog2.hpp, the baseline the paper
// compares with). Not thread-safe: one model per camera, fed from one thread.
#pragma once

#include <memory>
#include <string>

#include <opencv2/core.hpp>

#include "engine/status.hpp"

namespace campos::engine::detect {

class BackgroundModel {
 public:
  virtual ~BackgroundModel() = default;

  // `frame`: CV_8UC3 (BGR) or CV_8UC1, the same size and type every time until Reset().
  // `foreground`: CV_8UC1 of the frame's size, 255 for foreground, 0 for background. The first
  // frame initialises the model and has no foreground. kInvalidArgument for a frame of another
  // size or type than the model was started with, or an empty one.
  virtual Status Apply(const cv::Mat& frame, cv::Mat* foreground) = 0;

  // The model's current estimate of the background over `region` of the frame, for shadow tests:
  // `*background` is (re)allocated at the frame's size and type when it is not, and only `region`
  // (clipped to the frame) is written, so that a caller who needs a few boxes pays for those.
  // Released when no frame has been applied.
  virtual void BackgroundRegion(const cv::Rect& region, cv::Mat* background) const = 0;

  // The whole background image.
  void BackgroundImage(cv::Mat* background) const {
    BackgroundRegion(cv::Rect(0, 0, 1 << 30, 1 << 30), background);
  }

  // Forgets everything: the next frame initialises the model again.
  virtual void Reset() = 0;

  virtual std::string Name() const = 0;

  // The channels the model works on (1: grey, 3: BGR; before the first frame, the channels it
  // would use on a BGR frame): a caller that has the grey frame at hand may pass it to a grey
  // model and save the conversion.
  virtual int Channels() const = 0;
};

}  // namespace campos::engine::detect
