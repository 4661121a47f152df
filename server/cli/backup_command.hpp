// `campos backup OUT`: a consistent copy of the database while `campos serve` runs (SQLite's
// online backup), checked with PRAGMA integrity_check before it is given its name.
#pragma once

#include <string>
#include <vector>

namespace campos::server::cli {

// 0: OUT written and checked; 1: it could not be (OUT is left as it was); 2: a usage error.
int RunBackup(const std::vector<std::string>& args);

}  // namespace campos::server::cli
