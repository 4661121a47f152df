// `campos track VIDEO`: detection (or given detections) and tracking over a video; MOT rows out.
#pragma once

#include <string>
#include <vector>

namespace campos::server::cli {

int RunTrack(const std::vector<std::string>& args);

}  // namespace campos::server::cli
