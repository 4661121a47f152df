// The campos executable: see server/cli/cli.cpp for its commands.
#include <string>
#include <vector>

#include "server/cli/cli.hpp"

int main(int argc, char** argv) {
  return campos::server::cli::RunCli(std::vector<std::string>(argv + 1, argv + argc));
}
