#pragma once

// Text helpers shared by the calibration importers (import.cpp, import_tsai.cpp). Internal to
// engine/calib.

#include <string_view>

namespace campos::engine::calib::import_internal {

// XML's and YAML's whitespace.
inline bool IsSpace(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\f'; }

// `s` without leading and trailing whitespace.
inline std::string_view Trim(std::string_view s) {
  while (!s.empty() && IsSpace(s.front())) s.remove_prefix(1);
  while (!s.empty() && IsSpace(s.back())) s.remove_suffix(1);
  return s;
}

}  // namespace campos::engine::calib::import_internal
