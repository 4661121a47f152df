// The campos executable: see server/cli.cpp for its commands.
#include <string>
#include <vector>

#include "server/cli/cli.hpp"

int main(int argc, char** argv) {
  return campos::server::RunCli(std::vector<std::string>(argv + 1, argv + argc));
}
