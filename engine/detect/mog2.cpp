#include "engine/detect/mog2.hpp"

#include <opencv2/imgproc.hpp>
#include <opencv2/video/background_segm.hpp>

namespace campos::engine::detect {
namespace {

class Mog2 final : public BackgroundModel {
 public:
  explicit Mog2(const Mog2Options& options) : options_(options) { Reset(); }

  Status Apply(const cv::Mat& frame, cv::Mat* foreground) override {
    if (frame.empty()) return InvalidArgument("empty frame");
    if (frame.depth() != CV_8U || (frame.channels() != 1 && frame.channels() != 3)) {
      return InvalidArgument("frames must be 8-bit grey or BGR");
    }
    if (started_ && (frame.size() != size_ || frame.type() != type_)) {
      return InvalidArgument("frame size or type changed; Reset() the model first");
    }
    const cv::Mat* input = &frame;
    if (options_.grey && frame.channels() == 3) {
      cv::cvtColor(frame, grey_, cv::COLOR_BGR2GRAY);
      input = &grey_;
    }
    model_->apply(*input, raw_, options_.learning_rate);
    background_current_ = false;
    // 255 foreground, 127 shadow (with detect_shadows), 0 background: shadows are background.
    cv::threshold(raw_, *foreground, 200, 255, cv::THRESH_BINARY);
    if (!started_) {
      foreground->setTo(0);  // like ours: the first frame only initialises
      started_ = true;
      size_ = frame.size();
      type_ = frame.type();
    }
    return Status::Ok();
  }

  void BackgroundRegion(const cv::Rect& region, cv::Mat* background) const override {
    // OpenCV computes the whole image in any case: once per frame applied.
    if (!started_) {
      background->release();
      return;
    }
    if (!background_current_) {
      model_->getBackgroundImage(background_);
      background_current_ = true;
    }
    background->create(background_.size(), background_.type());
    const cv::Rect r = region & cv::Rect(0, 0, background_.cols, background_.rows);
    cv::Mat out = (*background)(r);
    background_(r).copyTo(out);
  }

  void Reset() override {
    model_ = cv::createBackgroundSubtractorMOG2(options_.history, options_.var_threshold,
                                                options_.detect_shadows);
    started_ = false;
    background_current_ = false;
  }

  std::string Name() const override { return options_.grey ? "mog2-grey" : "mog2"; }
  int Channels() const override { return options_.grey ? 1 : 3; }

 private:
  Mog2Options options_;
  cv::Ptr<cv::BackgroundSubtractorMOG2> model_;
  cv::Mat grey_;
  cv::Mat raw_;
  mutable cv::Mat background_;  // OpenCV's background image of the last frame applied
  mutable bool background_current_ = false;
  bool started_ = false;
  cv::Size size_;
  int type_ = -1;
};

}  // namespace

bool Mog2Options::IsValid(std::string* error) const {
  if (history < 1) {
    *error = "history must be at least 1";
    return false;
  }
  if (!(var_threshold > 0)) {
    *error = "var_threshold must be positive";
    return false;
  }
  if (!(learning_rate == -1.0 || (learning_rate >= 0 && learning_rate <= 1))) {
    *error = "learning_rate must be -1 (automatic) or from 0 to 1";
    return false;
  }
  return true;
}

Result<std::unique_ptr<BackgroundModel>> CreateMog2(const Mog2Options& options) {
  std::string error;
  if (!options.IsValid(&error)) return InvalidArgument("mog2: " + error);
  return std::unique_ptr<BackgroundModel>(new Mog2(options));
}

}  // namespace campos::engine::detect
