#include "server/cli/detector_choice.hpp"

#include "server/live/model_file.hpp"

namespace campos::server::cli {

engine::Result<DetectorChoice> ChooseDetector(const std::string& kind_name,
                                              const std::string& model_path) {
  using engine::pipeline::DetectorKind;
  DetectorChoice choice;
  const bool defaulted = kind_name.empty();
  auto kind = engine::pipeline::ParseDetectorKind(defaulted ? "hybrid" : kind_name);
  if (!kind.ok()) return kind.status();
  choice.kind = *kind;
  if (choice.kind == DetectorKind::kMotion) return choice;
  const std::string path = model_path.empty() ? DefaultModelPath() : model_path;
  auto model = LoadModelFile(path);
  if (model.ok()) {
    choice.model = std::move(*model);
    return choice;
  }
  if (!defaulted) {
    return engine::Status(
        model.status().code(),
        "the " + kind_name + " detector needs its model: " + model.status().message());
  }
  choice.kind = DetectorKind::kMotion;
  choice.note = "the hybrid detector's model is not usable (" + model.status().message() +
                "): detecting with the motion model";
  return choice;
}

void DetectorFlags::AddTo(Flags* flags) {
  flags->Text("--detector", "needs motion, cnn or hybrid", &kind);
  flags->Text("--model", "needs a file", &model_path);
  flags->Text("--classes", "needs class names joined by ','", &classes);
  flags->Switch("--class-column", &class_column);
  flags->Number("--cnn-hz", "needs a number of runs a second", &hybrid.cnn_hz);
  flags->Number("--detect-fps", "needs a number of runs a second (0: the kind's default)",
                &detect_fps, [](double v) { return v >= 0 && v <= 1000; });
  flags->Number("--analysis-long-side", "needs 0 (the video's size) or 64 to 8192 pixels",
                &analysis_long_side, [](int v) { return v == 0 || (v >= 64 && v <= 8192); });
}

std::string RowClasses::Tail(engine::ObjectClass cls) const {
  return column ? "," + std::string(engine::ClassName(cls)) : std::string();
}

engine::Result<RowClasses> ParseRowClasses(const std::string& list, bool column) {
  RowClasses rows;
  rows.column = column;
  if (list.empty()) {
    rows.keep.fill(true);
    return rows;
  }
  std::size_t start = 0;
  while (start <= list.size()) {
    std::size_t end = list.find(',', start);
    if (end == std::string::npos) end = list.size();
    const std::string name = list.substr(start, end - start);
    auto cls = engine::ParseClass(name);
    if (!cls) {
      return engine::InvalidArgument("class '" + name +
                                     "' is not one of person, bicycle, car, motorcycle, bus, "
                                     "truck and unknown");
    }
    rows.keep[static_cast<std::size_t>(*cls)] = true;
    start = end + 1;
  }
  return rows;
}

}  // namespace campos::server::cli
