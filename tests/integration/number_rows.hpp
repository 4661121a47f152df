// Rows of comma-separated numbers, as the offline commands write them (MOT rows, world.csv), for
// the command tests to read back.
#pragma once

#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace campos::testing {

// Every line of `path` as its numbers; with `header` the first line is skipped.
inline std::vector<std::vector<double>> ReadNumberRows(const std::string& path,
                                                       bool header = false) {
  std::ifstream in(path);
  std::string line;
  std::vector<std::vector<double>> rows;
  if (header) std::getline(in, line);
  while (std::getline(in, line)) {
    std::vector<double> v;
    std::stringstream cells(line);
    std::string cell;
    while (std::getline(cells, cell, ',')) v.push_back(std::stod(cell));
    rows.push_back(v);
  }
  return rows;
}

}  // namespace campos::testing
