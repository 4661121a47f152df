// The detector kind of an offline command (campos detect, campos track): --detector
// motion|cnn|hybrid and --model FILE, as the camera option `detector` and `campos serve --model`
// take them for the live service.
#pragma once

#include <array>
#include <memory>
#include <string>

#include "engine/detect/cnn_detector.hpp"
#include "engine/object_class.hpp"
#include "engine/pipeline/frame_detector.hpp"
#include "engine/status.hpp"
#include "server/cli/flags.hpp"

namespace campos::server::cli {

struct DetectorChoice {
  engine::pipeline::DetectorKind kind = engine::pipeline::DetectorKind::kMotion;
  std::shared_ptr<const engine::detect::CnnModel> model;  // for cnn and hybrid
  // Why the kind differs from the one asked for (empty when it does not): the default, hybrid,
  // falls back to motion when the model cannot be loaded.
  std::string note;
};

// `kind_name` as given ("" for the default, hybrid) and the model file (`model_path`, "" for
// the installed one). An explicit cnn or hybrid whose model does not load is an error; the
// default then falls back to motion and says why in `note`.
engine::Result<DetectorChoice> ChooseDetector(const std::string& kind_name,
                                              const std::string& model_path);

// The flags both offline commands take for their detector and their rows: --detector, --model,
// --cnn-hz, --detect-fps, --analysis-long-side, --classes, --class-column.
struct DetectorFlags {
  std::string kind;        // "" : the default (ChooseDetector)
  std::string model_path;  // "" : the installed model
  engine::pipeline::HybridOptions hybrid;
  // As the camera options detect_fps and analysis_long_side take them (FrameDetectorOptions'
  // detect_hz and analysis_long_side): how often the detector runs (0: the kind's default), the
  // working size's longer side (0: the video's own).
  double detect_fps = 0;
  int analysis_long_side = engine::pipeline::FrameDetectorOptions::kDefaultAnalysisLongSide;
  std::string classes;
  bool class_column = false;

  void AddTo(Flags* flags);
};

// Which rows an offline command writes, by class (--classes person,car; "unknown" is the motion
// model's), and whether a row ends with its class's name (--class-column; off by default, so
// that the rows stay MOTChallenge's ten numbers).
struct RowClasses {
  std::array<bool, engine::kObjectClassCount> keep{};
  bool column = false;

  bool Keeps(engine::ObjectClass cls) const { return keep[static_cast<std::size_t>(cls)]; }
  // ",person" with the column, else nothing.
  std::string Tail(engine::ObjectClass cls) const;
};

// `list`: class names joined by ',' ("" keeps every class). An unknown name is an error that
// lists the valid ones.
engine::Result<RowClasses> ParseRowClasses(const std::string& list, bool column);

}  // namespace campos::server::cli
