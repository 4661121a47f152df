#include "server/cli/cli.hpp"

#include <cstdio>
#include <functional>

#include "engine/version.hpp"
#include "server/cli/backup_command.hpp"
#include "server/cli/calibrate_command.hpp"
#include "server/cli/detect_command.hpp"
#include "server/cli/eval_command.hpp"
#include "server/cli/fuse_command.hpp"
#include "server/cli/health_command.hpp"
#include "server/cli/simulate_command.hpp"
#include "server/cli/track_command.hpp"
#include "server/serve.hpp"

namespace campos::server::cli {
namespace {

struct Command {
  const char* name;
  const char* summary;
  std::function<int(const std::vector<std::string>&)> run;
};

const std::vector<Command>& Commands() {
  static const std::vector<Command> commands = {
      {"serve", "serve the REST API, keeping cameras in a SQLite database", RunServe},
      {"detect", "detect moving targets in a video; write MOT detection rows", RunDetect},
      {"track", "detect and track targets in a video; write MOT rows", RunTrack},
      {"eval", "score tracks against ground truth (eval mot, eval ground)", RunEval},
      {"fuse", "fuse the cameras of a site into world tracks on the ground", RunFuse},
      {"calibrate", "solve a camera: points, vanishing lines or a chessboard", RunCalibrate},
      {"calibration", "import a calibration made elsewhere (calibration import)",
       RunCalibrationImport},
      {"project", "map pixels to ground metres through a calibration, or back", RunProject},
      {"simulate", "render a simulated camera network with exact ground truth", RunSimulate},
      {"health", "ask a running 'campos serve' whether it is ready (GET /readyz)", RunHealth},
      {"backup", "copy the database while campos serves, checked (SQLite's online backup)",
       RunBackup},
  };
  return commands;
}

std::string Usage() {
  std::string out =
      "Usage: campos COMMAND [OPTIONS]\n"
      "       campos --version\n\n"
      "campos turns the video of static cameras into the positions of moving targets.\n\n"
      "Commands:\n";
  for (const Command& c : Commands()) {
    std::string name = c.name;
    out +=
        "  " + name + std::string(name.size() < 12 ? 12 - name.size() : 1, ' ') + c.summary + "\n";
  }
  out += "\nRun 'campos COMMAND --help' for a command's options.\n";
  return out;
}

}  // namespace

int RunCli(const std::vector<std::string>& args) {
  if (args.empty()) {
    std::fputs(Usage().c_str(), stderr);
    return 2;
  }
  const std::string& first = args.front();
  if (first == "--version" || first == "version") {
    std::printf("campos %s\n", engine::kVersion);
    return 0;
  }
  if (first == "-h" || first == "--help" || first == "help") {
    if (args.size() > 1 && first == "help") return RunCli({args[1], "--help"});
    std::fputs(Usage().c_str(), stdout);
    return 0;
  }
  for (const Command& c : Commands()) {
    if (first == c.name) return c.run(std::vector<std::string>(args.begin() + 1, args.end()));
  }
  std::fprintf(stderr, "campos: unknown command '%s'\n\n%s", first.c_str(), Usage().c_str());
  return 2;
}

}  // namespace campos::server::cli
