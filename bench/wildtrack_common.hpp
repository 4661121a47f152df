// What the WILDTRACK benchmarks share: the seven views' names, reading a file, and importing a
// view's calibration (undistorted intrinsics, extrinsics in centimetres) from the data folder.
#pragma once

#include <fstream>
#include <sstream>
#include <string>

#include "engine/calib/import.hpp"

namespace campos::bench {

inline const char* const kWildtrackViews[] = {"CVLab1", "CVLab2", "CVLab3", "CVLab4",
                                              "IDIAP1", "IDIAP2", "IDIAP3"};

inline std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// `dir` is the WILDTRACK folder; `view` one of kWildtrackViews.
inline engine::Result<engine::calib::Calibration> ImportWildtrackView(const std::string& dir,
                                                                      const std::string& view) {
  engine::calib::OpenCvImportOptions o;
  o.translation_unit_m = 0.01;
  o.image_size = {1920, 1080};
  o.intrinsics_name = "intr_" + view + ".xml";
  o.extrinsics_name = "extr_" + view + ".xml";
  return engine::calib::ImportOpenCv(
      ReadFile(dir + "/calibrations/intrinsic_zero/intr_" + view + ".xml"),
      ReadFile(dir + "/calibrations/extrinsic/extr_" + view + ".xml"), o);
}

}  // namespace campos::bench
