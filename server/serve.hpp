// `campos serve`: opens and migrates the database, then serves the API until SIGINT or SIGTERM.
#pragma once

#include <string>
#include <vector>

namespace campos::server {

// Returns the process exit code: 0 after a clean stop, 1 when it cannot start (bad database,
// address in use), 2 for a usage error.
int RunServe(const std::vector<std::string>& args);

}  // namespace campos::server
