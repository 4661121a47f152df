// `campos detect VIDEO`: runs the detection stage over a video file or image sequence and writes
// MOT detection rows, for measuring the detector alone.
#pragma once

#include <string>
#include <vector>

namespace campos::server::cli {

int RunDetect(const std::vector<std::string>& args);

}  // namespace campos::server::cli
