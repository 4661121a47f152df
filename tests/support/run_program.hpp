// Runs a program other than campos for a test (`openssl s_client`, `curl`), found on the PATH,
// to completion: its stdout and stderr together, and its exit code. Thread-safe (no state).
#pragma once

#include <chrono>
#include <string>
#include <vector>

#include "tests/support/campos_process.hpp"

namespace campos::testing {

// `argv[0]` looked up on the PATH; stdin is /dev/null. Killed after `limit` (exit code 128 + 9).
// exit_code 127 when the program cannot be run.
RunResult RunProgram(const std::vector<std::string>& argv,
                     std::chrono::seconds limit = std::chrono::seconds(60));

}  // namespace campos::testing
