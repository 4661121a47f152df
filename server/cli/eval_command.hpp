// `campos eval mot`: scores a tracker's MOT output against ground truth and prints one JSON
// object. (Later issues add `campos eval ground` for world positions.)
#pragma once

#include <string>
#include <vector>

namespace campos::server::cli {

int RunEval(const std::vector<std::string>& args);

}  // namespace campos::server::cli
