// The `campos` command line: a table of subcommands, each with its own --help.
#pragma once

#include <string>
#include <vector>

namespace campos::server::cli {

// argv without the program name. Returns the exit code.
int RunCli(const std::vector<std::string>& args);

}  // namespace campos::server::cli
