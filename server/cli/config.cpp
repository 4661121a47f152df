#include "server/cli/config.hpp"

#include <charconv>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <thread>
#include <tuple>

#include "server/cli/flags.hpp"
#include "server/http/origin.hpp"

extern char** environ;

namespace campos::server::cli {

using engine::InvalidArgument;
using engine::Result;
using engine::Status;

const std::vector<OptionSpec> kServeOptions = {
    {"listen", "CAMPOS_LISTEN", "HOST:PORT", "address and port to serve HTTP on", "0.0.0.0:8080"},
    {"db", "CAMPOS_DB", "PATH", "SQLite database file, created when missing", "./campos.db"},
    {"threads", "CAMPOS_THREADS", "N", "HTTP worker threads (1-256)", "one per core"},
    {"api-token", "CAMPOS_API_TOKEN", "TOKEN",
     "the operator's token: 'Authorization: Bearer TOKEN' may do everything; with any token set, "
     "every request but /healthz and /readyz needs one",
     "none"},
    {"api-token-file", "CAMPOS_API_TOKEN_FILE", "FILE",
     "read the operator's token from FILE (instead of --api-token); re-read on SIGHUP", "none"},
    {"viewer-token", "CAMPOS_VIEWER_TOKEN", "TOKEN",
     "the viewer's token: every read (the API's GETs, the stream, snapshots, live views); needs "
     "an operator's token",
     "none"},
    {"viewer-token-file", "CAMPOS_VIEWER_TOKEN_FILE", "FILE",
     "read the viewer's token from FILE (instead of --viewer-token); re-read on SIGHUP", "none"},
    {"log-level", "CAMPOS_LOG_LEVEL", "LEVEL", "debug, info, warn or error", "info"},
    {"workers", "CAMPOS_WORKERS", "N", "processing threads for the cameras (1-256)",
     "one per core"},
    {"stream-rate", "CAMPOS_STREAM_RATE", "HZ",
     "positions messages per second on /api/v1/stream, and stored points (0.1-100)", "10"},
    {"retention-days", "CAMPOS_RETENTION_DAYS", "DAYS",
     "delete stored track points older than this (0: keep them all)", "30"},
    {"max-connections", "CAMPOS_MAX_CONNECTIONS", "N",
     "open HTTP and WebSocket connections at most (1-1000000); more get 503", "1000"},
    {"rate-limit", "CAMPOS_RATE_LIMIT", "PER_S",
     "requests per second per client address, sustained (0: no limit); more get 429", "100"},
    {"rate-burst", "CAMPOS_RATE_BURST", "N", "requests a client may make at once (1-1000000)",
     "200"},
    {"mjpeg-clients", "CAMPOS_MJPEG_CLIENTS", "N",
     "live MJPEG views streamed at once (1-10000); more get 503", "32"},
    {"mjpeg-rate", "CAMPOS_MJPEG_RATE", "BYTES_PER_S",
     "bytes per second at most to each live MJPEG view (1000-1000000000); frames beyond are "
     "skipped",
     "2000000"},
    {"tls-cert", "CAMPOS_TLS_CERT", "FILE",
     "serve HTTPS and WSS with this PEM certificate and its chain (e.g. fullchain.pem); needs "
     "--tls-key; read again on SIGHUP",
     "none: plain HTTP"},
    {"tls-key", "CAMPOS_TLS_KEY", "FILE",
     "the unencrypted PEM private key of --tls-cert (e.g. privkey.pem)", "none"},
    {"tls-plain-http", "CAMPOS_TLS_PLAIN_HTTP", "redirect|refuse",
     "with TLS, a plain HTTP request on the port gets a 308 to https:// (redirect) or its "
     "connection closed unanswered (refuse)",
     "redirect"},
    {"cors-origin", "CAMPOS_CORS_ORIGIN", "ORIGINS",
     "comma-separated scheme://host[:port] origins whose pages may call the API (CORS)",
     "none: no cross-origin access"},
    {"demo", "CAMPOS_DEMO", "true|false",
     "when the database has no cameras, register the demo site (simulated cameras, and PETS "
     "2009 View_001 when its video is found)",
     "false"},
    {"demo-video", "CAMPOS_DEMO_VIDEO", "PATH", "the PETS 2009 View_001 video for the demo",
     "build/data/vtest.avi beside the binary's build"},
    {"map-tiles", "CAMPOS_MAP_TILES", "URL_TEMPLATE",
     "the dashboard's street map tiles, an http:// or https:// URL with {z}, {x} and {y} (and "
     "{s} for a subdomain); the page may load images from that host and no other",
     api::kDefaultMapTiles.data()},
    {"model", "CAMPOS_MODEL", "FILE",
     "the person and vehicle detector's ONNX model (NanoDet's outputs), checked against "
     "FILE.sha256 when that exists; the cameras whose detector is cnn or hybrid use it, and run "
     "the motion model when it cannot be loaded",
     "/usr/local/share/campos/models/nanodet-g.onnx, as scripts/setup installs it"},
    {"config", "CAMPOS_CONFIG", "FILE",
     "config file of 'key = value' lines (keys: the long options)", "none"},
};

namespace {

std::string Trim(std::string_view s) {
  std::size_t b = s.find_first_not_of(" \t\r");
  if (b == std::string_view::npos) return "";
  std::size_t e = s.find_last_not_of(" \t\r");
  return std::string(s.substr(b, e - b + 1));
}

const OptionSpec* FindOption(std::string_view flag) {
  for (const OptionSpec& o : kServeOptions) {
    if (flag == o.flag) return &o;
  }
  return nullptr;
}

// Applies one option's value. `where` says where it came from, for the error message.
Status Apply(const OptionSpec& option, const std::string& value, const std::string& where,
             ServeConfig* config) {
  std::string_view flag = option.flag;
  auto bad = [&](const std::string& why) { return InvalidArgument(where + ": " + why); };
  if (flag == "listen") {
    if (Status s = ParseListen(value, &config->listen_host, &config->listen_port); !s.ok()) {
      return bad(s.message());
    }
  } else if (flag == "db") {
    if (value.empty()) return bad("the database path must not be empty");
    config->db_path = value;
  } else if (flag == "threads" || flag == "workers" || flag == "max-connections" ||
             flag == "mjpeg-clients") {
    const int max = flag == "max-connections" ? 1000000 : flag == "mjpeg-clients" ? 10000 : 256;
    int n = 0;
    auto [end, ec] = std::from_chars(value.data(), value.data() + value.size(), n);
    if (ec != std::errc() || end != value.data() + value.size() || n < 1 || n > max) {
      return bad(std::string(flag) + " must be a number from 1 to " + std::to_string(max) +
                 ", not '" + value + "'");
    }
    (flag == "threads"         ? config->threads
     : flag == "workers"       ? config->workers
     : flag == "mjpeg-clients" ? config->mjpeg_clients
                               : config->max_connections) = n;
  } else if (flag == "api-token" || flag == "viewer-token") {
    api::Tokens one;
    (flag == "api-token" ? one.operator_token : one.viewer_token) = value;
    if (flag == "viewer-token") one.operator_token = "x";  // checks the viewer's alone
    if (std::optional<std::string> problem = one.Problem()) return bad(*problem);
    (flag == "api-token" ? config->api_token : config->viewer_token) = value;
  } else if (flag == "api-token-file" || flag == "viewer-token-file") {
    if (value.empty()) return bad(std::string(flag) + " must not be empty");
    (flag == "api-token-file" ? config->api_token_file : config->viewer_token_file) = value;
  } else if (flag == "stream-rate" || flag == "retention-days" || flag == "rate-limit" ||
             flag == "rate-burst" || flag == "mjpeg-rate") {
    struct Range {
      double min, max;
      const char* unit;
      double* target;
    };
    const Range range =
        flag == "stream-rate"      ? Range{0.1, 100, " (per second)", &config->stream_rate_hz}
        : flag == "retention-days" ? Range{0, 36500, "", &config->retention_days}
        : flag == "rate-limit"     ? Range{0, 1e6, " (per second)", &config->rate_limit}
        : flag == "mjpeg-rate"     ? Range{1000, 1e9, " (bytes per second)", &config->mjpeg_rate}
                                   : Range{1, 1e6, "", &config->rate_burst};
    char* end = nullptr;
    double v = std::strtod(value.c_str(), &end);
    bool number = !value.empty() && end == value.c_str() + value.size();
    if (!number || !(v >= range.min && v <= range.max)) {
      std::ostringstream why;
      why.precision(12);  // 1000000, not 1e+06
      why << flag << " must be a number from " << range.min << " to " << range.max << range.unit
          << ", not '" << value << "'";
      return bad(why.str());
    }
    *range.target = v;
  } else if (flag == "demo") {
    if (value == "true" || value == "1" || value == "yes" || value == "on") {
      config->demo = true;
    } else if (value == "false" || value == "0" || value == "no" || value == "off") {
      config->demo = false;
    } else {
      return bad("demo must be true or false, not '" + value + "'");
    }
  } else if (flag == "tls-cert" || flag == "tls-key") {
    if (value.empty()) return bad(std::string(flag) + " must name a PEM file");
    (flag == "tls-cert" ? config->tls_cert : config->tls_key) = value;
  } else if (flag == "tls-plain-http") {
    if (value != "redirect" && value != "refuse") {
      return bad("tls-plain-http must be redirect or refuse, not '" + value + "'");
    }
    config->tls_redirect_plain_http = value == "redirect";
  } else if (flag == "cors-origin") {
    engine::Result<std::vector<std::string>> origins = ParseOriginList(value);
    if (!origins.ok()) return bad(origins.status().message());
    config->cors_origins = std::move(origins).value();
  } else if (flag == "demo-video") {
    config->demo_video = value;
  } else if (flag == "model") {
    config->model_path = value;
  } else if (flag == "map-tiles") {
    engine::Result<std::string> source = MapTilesSource(value);
    if (!source.ok()) return bad(source.status().message());
    config->map_tiles = value;
  } else if (flag == "log-level") {
    auto level = ParseLogLevel(value);
    if (!level) return bad("log level must be debug, info, warn or error, not '" + value + "'");
    config->log_level = *level;
  }
  return Status::Ok();
}

}  // namespace

Result<api::Tokens> LoadTokens(const ServeConfig& config,
                               const std::function<Result<std::string>(const std::string&)>& read) {
  api::Tokens tokens{config.api_token, config.viewer_token};
  for (auto [path, token, name] :
       {std::tuple{&config.api_token_file, &tokens.operator_token, "--api-token-file"},
        std::tuple{&config.viewer_token_file, &tokens.viewer_token, "--viewer-token-file"}}) {
    if (path->empty()) continue;
    Result<std::string> text = read(*path);
    if (!text.ok()) return InvalidArgument(std::string(name) + ": " + text.status().message());
    const std::size_t b = text->find_first_not_of(" \t\r\n");
    const std::size_t e = text->find_last_not_of(" \t\r\n");
    *token = b == std::string::npos ? "" : text->substr(b, e - b + 1);
    if (std::size_t nl = token->find('\n'); nl != std::string::npos) {
      return InvalidArgument(std::string(name) + ": '" + *path + "' must hold one line, the token");
    }
    if (token->empty()) {
      return InvalidArgument(std::string(name) + ": '" + *path + "' is empty");
    }
  }
  if (std::optional<std::string> problem = tokens.Problem()) return InvalidArgument(*problem);
  return tokens;
}

bool ServeConfig::ListensOnLoopbackOnly() const {
  return listen_host == "localhost" || listen_host == "::1" || listen_host.rfind("127.", 0) == 0;
}

Status ParseListen(std::string_view text, std::string* host, std::uint16_t* port) {
  std::size_t colon = text.rfind(':');
  if (colon == std::string_view::npos) {
    return InvalidArgument("listen address must be HOST:PORT, not '" + std::string(text) + "'");
  }
  std::string_view h = text.substr(0, colon);
  std::string_view p = text.substr(colon + 1);
  if (!h.empty() && h.front() == '[') {
    if (h.back() != ']') return InvalidArgument("IPv6 listen address must be [ADDRESS]:PORT");
    h = h.substr(1, h.size() - 2);
  } else if (h.find(':') != std::string_view::npos) {
    return InvalidArgument("write an IPv6 listen address in brackets: [ADDRESS]:PORT");
  }
  int value = -1;
  auto [end, ec] = std::from_chars(p.data(), p.data() + p.size(), value);
  if (p.empty() || ec != std::errc() || end != p.data() + p.size() || value < 0 || value > 65535) {
    return InvalidArgument("port must be a number from 0 to 65535, not '" + std::string(p) + "'");
  }
  *host = h.empty() ? "0.0.0.0" : std::string(h);
  *port = static_cast<std::uint16_t>(value);
  return Status::Ok();
}

Result<ServeCommandLine> ResolveServeConfig(const ConfigInputs& inputs) {
  ServeCommandLine result;
  // Flags first, into a map, so that precedence is applied in one place below.
  std::map<std::string, std::string> flags;
  Flags parser("serve", ServeUsage());
  for (const OptionSpec& o : kServeOptions) {
    auto keep = [&flags, name = std::string(o.flag)](const std::string& value) {
      flags[name] = value;
      return true;
    };
    const std::string names = std::string("--") + o.flag;
    if (std::string_view(o.flag) == "demo") {
      parser.OptionalValue(names, "needs a value", "true", keep);  // --demo alone: --demo=true
    } else {
      parser.Value(names, "needs a value", keep);
    }
  }
  engine::Result<bool> help = parser.Parse(inputs.args);
  if (!help.ok()) return help.status();
  if (*help) {
    result.help = true;
    return result;
  }

  // The config file, named by flag or environment.
  std::map<std::string, std::pair<std::string, std::string>> file_values;  // key -> (value, where)
  std::string config_path;
  if (auto it = flags.find("config"); it != flags.end()) {
    config_path = it->second;
  } else if (auto env = inputs.env.find("CAMPOS_CONFIG"); env != inputs.env.end()) {
    config_path = env->second;
  }
  if (!config_path.empty()) {
    if (!inputs.read_file) return engine::Internal("no way to read the config file");
    Result<std::string> text = inputs.read_file(config_path);
    if (!text.ok()) return InvalidArgument("config file: " + text.status().message());
    std::istringstream lines(*text);
    std::string line;
    int number = 0;
    while (std::getline(lines, line)) {
      ++number;
      std::string where = config_path + ":" + std::to_string(number);
      std::string content = Trim(line.substr(0, line.find('#')));
      if (content.empty()) continue;
      std::size_t eq = content.find('=');
      if (eq == std::string::npos) return InvalidArgument(where + ": expected 'key = value'");
      std::string key = Trim(content.substr(0, eq));
      const OptionSpec* option = FindOption(key);
      if (option == nullptr || key == "config") {
        return InvalidArgument(where + ": unknown key '" + key + "'");
      }
      file_values[key] = {Trim(content.substr(eq + 1)), where};
    }
  }

  for (const OptionSpec& option : kServeOptions) {
    if (std::string_view(option.flag) == "config") continue;
    if (auto it = flags.find(option.flag); it != flags.end()) {
      if (Status s = Apply(option, it->second, std::string("--") + option.flag, &result.config);
          !s.ok()) {
        return s;
      }
    } else if (auto env = inputs.env.find(option.env); env != inputs.env.end()) {
      if (Status s = Apply(option, env->second, option.env, &result.config); !s.ok()) return s;
    } else if (auto file = file_values.find(option.flag); file != file_values.end()) {
      if (Status s = Apply(option, file->second.first, file->second.second, &result.config);
          !s.ok()) {
        return s;
      }
    }
  }
  const ServeConfig& c = result.config;
  if (!c.api_token.empty() && !c.api_token_file.empty()) {
    return InvalidArgument("give the operator's token once: --api-token or --api-token-file");
  }
  if (!c.viewer_token.empty() && !c.viewer_token_file.empty()) {
    return InvalidArgument("give the viewer's token once: --viewer-token or --viewer-token-file");
  }
  if (result.config.tls_cert.empty() != result.config.tls_key.empty()) {
    return InvalidArgument(result.config.tls_cert.empty()
                               ? "--tls-key (CAMPOS_TLS_KEY) is set but not --tls-cert "
                                 "(CAMPOS_TLS_CERT): give both files, or neither"
                               : "--tls-cert (CAMPOS_TLS_CERT) is set but not --tls-key "
                                 "(CAMPOS_TLS_KEY): give both files, or neither");
  }
  if (result.config.threads == 0) {
    result.config.threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  }
  return result;
}

std::string ServeUsage() {
  std::ostringstream out;
  out << "Usage: campos serve [OPTIONS]\n\n"
         "Serves the REST API on HTTP, keeping cameras in a SQLite database.\n"
         "Each option can also be set by its environment variable or in the config file;\n"
         "a flag wins over the environment, which wins over the file.\n\nOptions:\n";
  for (const OptionSpec& o : kServeOptions) {
    std::string left = std::string("  --") + o.flag + " " + o.metavar;
    out << left << std::string(left.size() < 26 ? 26 - left.size() : 1, ' ') << o.help << "\n"
        << std::string(26, ' ') << "env " << o.env << "; default: " << o.fallback << "\n";
  }
  out << "  -h, --help                show this help\n";
  return out.str();
}

std::map<std::string, std::string> ProcessEnvironment() {
  std::map<std::string, std::string> env;
  for (char** e = environ; e != nullptr && *e != nullptr; ++e) {
    std::string entry = *e;
    std::size_t eq = entry.find('=');
    if (eq != std::string::npos) env[entry.substr(0, eq)] = entry.substr(eq + 1);
  }
  return env;
}

Result<std::string> ReadTextFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return engine::NotFound("cannot read '" + path + "'");
  std::ostringstream content;
  content << in.rdbuf();
  if (in.bad()) return engine::Unavailable("error reading '" + path + "'");
  return content.str();
}

}  // namespace campos::server::cli
