// Configuration of `campos serve`: from command-line flags, then CAMPOS_* environment variables,
// then a config file, then defaults (the first that sets a value wins). One table of options
// (kServeOptions) drives the parsing, the environment names, the file keys and --help.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "api/auth.hpp"
#include "engine/status.hpp"
#include "server/http/web_assets.hpp"
#include "server/log.hpp"

namespace campos::server::cli {

struct ServeConfig {
  std::string listen_host = "0.0.0.0";
  std::uint16_t listen_port = 8080;  // 0: any free port (the log line "listening" names it)
  std::string db_path = "campos.db";
  int threads = 0;                // HTTP threads; 0: one per core
  std::string api_token;          // the operator's; empty: none (see api/auth.hpp)
  std::string api_token_file;     // the operator's, read from this file (and on SIGHUP)
  std::string viewer_token;       // the viewer's; needs an operator's
  std::string viewer_token_file;  // the viewer's, read from this file (and on SIGHUP)
  LogLevel log_level = LogLevel::kInfo;
  int workers = 0;             // processing threads for the cameras; 0: one per core
  double stream_rate_hz = 10;  // positions messages (and stored points) per second
  double retention_days = 30;  // track points older than this are deleted; 0: kept
  int max_connections = 1000;  // open HTTP and WebSocket connections at most
  double rate_limit = 100;     // requests per second per client address; 0: no limit
  double rate_burst = 200;     // requests a client may make at once
  int mjpeg_clients = 32;      // live MJPEG views streamed at once
  double mjpeg_rate = 2e6;     // bytes per second at most to each live MJPEG view
  // HTTPS and WSS: PEM files, both or neither (ResolveServeConfig refuses one alone).
  std::string tls_cert;
  std::string tls_key;
  bool tls_redirect_plain_http = true;    // --tls-plain-http redirect; false: refuse
  std::vector<std::string> cors_origins;  // normalised (server/http/origin.hpp); empty: no CORS
  bool demo = false;                      // register the demo site when the database has no cameras
  std::string demo_video;  // PETS 2009 View_001 for the demo; empty: look in build/data
  // The street map's tile URL template: the dashboard's tiles, and the only image host its
  // Content-Security-Policy allows (http/web_assets.hpp MapTilesSource says what is valid).
  std::string map_tiles = std::string(api::kDefaultMapTiles);
  // The CNN detector's ONNX file; empty: the installed one (live/model_file DefaultModelPath).
  std::string model_path;

  // True when listen_host can only be reached from this machine.
  bool ListensOnLoopbackOnly() const;
};

struct OptionSpec {
  const char* flag;     // "listen": --listen VALUE or --listen=VALUE; the config file's key
  const char* env;      // "CAMPOS_LISTEN"
  const char* metavar;  // "HOST:PORT"
  const char* help;
  const char* fallback;  // the default, in words
};
extern const std::vector<OptionSpec> kServeOptions;

struct ConfigInputs {
  std::vector<std::string> args;           // after "serve"
  std::map<std::string, std::string> env;  // the process environment
  // Reads the config file; a test passes a fake.
  std::function<engine::Result<std::string>(const std::string& path)> read_file;
};

struct ServeCommandLine {
  bool help = false;
  ServeConfig config;
};

// kInvalidArgument with a message naming the flag, variable or file line at fault.
engine::Result<ServeCommandLine> ResolveServeConfig(const ConfigInputs& inputs);

// The tokens `config` gives: its --api-token and --viewer-token, or the contents of their files
// (one line; surrounding white space dropped), read with `read`. kInvalidArgument naming the flag
// when a file cannot be read or the pair cannot serve (api::Tokens::Problem). Serve calls it at
// start and again on SIGHUP.
engine::Result<api::Tokens> LoadTokens(
    const ServeConfig& config,
    const std::function<engine::Result<std::string>(const std::string&)>& read);

// "host:port", "[v6]:port" or ":port".
engine::Status ParseListen(std::string_view text, std::string* host, std::uint16_t* port);

std::string ServeUsage();

// The process environment as a map.
std::map<std::string, std::string> ProcessEnvironment();
engine::Result<std::string> ReadTextFile(const std::string& path);

}  // namespace campos::server::cli
