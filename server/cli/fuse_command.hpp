// `campos fuse`: a site's cameras' detections through each camera's tracker and positioning, then
// fusion into world tracks (engine/fuse), written as CSV rows.
#pragma once

#include <string>
#include <vector>

namespace campos::server::cli {

int RunFuse(const std::vector<std::string>& args);

}  // namespace campos::server::cli
