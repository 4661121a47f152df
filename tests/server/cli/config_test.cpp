#include "server/cli/config.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace campos::server::cli {
namespace {

using ::testing::HasSubstr;

engine::Result<ServeCommandLine> Resolve(std::vector<std::string> args,
                                         std::map<std::string, std::string> env = {},
                                         std::map<std::string, std::string> files = {}) {
  ConfigInputs in;
  in.args = std::move(args);
  in.env = std::move(env);
  in.read_file = [files](const std::string& path) -> engine::Result<std::string> {
    auto it = files.find(path);
    if (it == files.end()) return engine::NotFound("cannot read '" + path + "'");
    return it->second;
  };
  return ResolveServeConfig(in);
}

TEST(ServeConfig, Defaults) {
  auto r = Resolve({});
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->config.listen_host, "0.0.0.0");
  EXPECT_EQ(r->config.listen_port, 8080);
  EXPECT_EQ(r->config.db_path, "campos.db");
  EXPECT_GE(r->config.threads, 1);
  EXPECT_EQ(r->config.api_token, "");
  EXPECT_EQ(r->config.log_level, LogLevel::kInfo);
  EXPECT_EQ(r->config.max_connections, 1000);
  EXPECT_EQ(r->config.rate_limit, 100);
  EXPECT_EQ(r->config.rate_burst, 200);
  EXPECT_FALSE(r->config.ListensOnLoopbackOnly());
}

TEST(ServeConfig, ConnectionAndRateLimits) {
  auto r = Resolve({"--max-connections", "50", "--rate-limit=2.5"}, {{"CAMPOS_RATE_BURST", "10"}});
  ASSERT_TRUE(r.ok()) << r.status().message();
  EXPECT_EQ(r->config.max_connections, 50);
  EXPECT_EQ(r->config.rate_limit, 2.5);
  EXPECT_EQ(r->config.rate_burst, 10);
  EXPECT_EQ(Resolve({"--rate-limit", "0"})->config.rate_limit, 0);  // no limit
  EXPECT_THAT(Resolve({"--max-connections", "0"}).status().message(),
              HasSubstr("--max-connections: max-connections must be a number from 1 to 1000000"));
  EXPECT_THAT(Resolve({"--rate-limit", "-1"}).status().message(),
              HasSubstr("rate-limit must be a number from 0 to 1000000 (per second)"));
  EXPECT_THAT(Resolve({"--rate-limit", "fast"}).status().message(), HasSubstr("'fast'"));
  EXPECT_THAT(Resolve({"--rate-burst", "0.5"}).status().message(),
              HasSubstr("rate-burst must be a number from 1"));
  EXPECT_THAT(Resolve({"--workers", "300"}).status().message(),
              HasSubstr("workers must be a number from 1 to 256"));
  EXPECT_THAT(Resolve({"--stream-rate", "0"}).status().message(),
              HasSubstr("stream-rate must be a number from 0.1 to 100 (per second)"));
}

TEST(ServeConfig, LiveMjpegLimits) {
  auto defaults = Resolve({});
  ASSERT_TRUE(defaults.ok());
  EXPECT_EQ(defaults->config.mjpeg_clients, 32);
  EXPECT_EQ(defaults->config.mjpeg_rate, 2e6);
  auto r = Resolve({"--mjpeg-clients", "3"}, {{"CAMPOS_MJPEG_RATE", "500000"}});
  ASSERT_TRUE(r.ok()) << r.status().message();
  EXPECT_EQ(r->config.mjpeg_clients, 3);
  EXPECT_EQ(r->config.mjpeg_rate, 500000);
  EXPECT_THAT(Resolve({"--mjpeg-clients", "0"}).status().message(),
              HasSubstr("mjpeg-clients must be a number from 1 to 10000"));
  EXPECT_THAT(Resolve({"--mjpeg-rate", "10"}).status().message(),
              HasSubstr("mjpeg-rate must be a number from 1000 to 1000000000 (bytes per second)"));
}

TEST(ServeConfig, FlagsInBothForms) {
  auto r = Resolve({"--listen", "127.0.0.1:9000", "--db=/tmp/x.db", "--threads", "3",
                    "--api-token=abc", "--log-level", "debug"});
  ASSERT_TRUE(r.ok()) << r.status().message();
  EXPECT_EQ(r->config.listen_host, "127.0.0.1");
  EXPECT_EQ(r->config.listen_port, 9000);
  EXPECT_EQ(r->config.db_path, "/tmp/x.db");
  EXPECT_EQ(r->config.threads, 3);
  EXPECT_EQ(r->config.api_token, "abc");
  EXPECT_EQ(r->config.log_level, LogLevel::kDebug);
  EXPECT_TRUE(r->config.ListensOnLoopbackOnly());
}

TEST(ServeConfig, FlagBeatsEnvironmentBeatsFile) {
  std::map<std::string, std::string> files = {
      {"/etc/campos.conf",
       "# campos\nlisten = 10.0.0.1:7000\ndb = file.db\nthreads = 2\n"
       "log-level = warn   # quiet\n"}};
  std::map<std::string, std::string> env = {
      {"CAMPOS_CONFIG", "/etc/campos.conf"}, {"CAMPOS_DB", "env.db"}, {"CAMPOS_THREADS", "5"}};
  auto r = Resolve({"--threads", "7"}, env, files);
  ASSERT_TRUE(r.ok()) << r.status().message();
  EXPECT_EQ(r->config.listen_host, "10.0.0.1");  // file
  EXPECT_EQ(r->config.listen_port, 7000);
  EXPECT_EQ(r->config.db_path, "env.db");  // environment over file
  EXPECT_EQ(r->config.threads, 7);         // flag over environment
  EXPECT_EQ(r->config.log_level, LogLevel::kWarn);
}

TEST(ServeConfig, ListenForms) {
  std::string host;
  std::uint16_t port = 1;
  ASSERT_TRUE(ParseListen("[::1]:8081", &host, &port).ok());
  EXPECT_EQ(host, "::1");
  EXPECT_EQ(port, 8081);
  ASSERT_TRUE(ParseListen(":0", &host, &port).ok());
  EXPECT_EQ(host, "0.0.0.0");
  EXPECT_EQ(port, 0);
  for (const char* bad :
       {"8080", "host:", "host:65536", "host:-1", "host:80x", "::1:80", "[::1:80"}) {
    EXPECT_FALSE(ParseListen(bad, &host, &port).ok()) << bad;
  }
}

TEST(ServeConfig, ErrorsNameTheirSource) {
  EXPECT_THAT(Resolve({"--threads", "0"}).status().message(), HasSubstr("--threads"));
  EXPECT_THAT(Resolve({"--threads"}).status().message(), HasSubstr("needs a value"));
  EXPECT_THAT(Resolve({"--port", "1"}).status().message(), HasSubstr("unknown option '--port'"));
  EXPECT_THAT(Resolve({"serve"}).status().message(), HasSubstr("unexpected argument"));
  EXPECT_THAT(Resolve({}, {{"CAMPOS_LISTEN", "nope"}}).status().message(),
              HasSubstr("CAMPOS_LISTEN"));
  EXPECT_THAT(Resolve({"--log-level", "loud"}).status().message(), HasSubstr("log level"));
  EXPECT_THAT(Resolve({"--api-token", "has space"}).status().message(), HasSubstr("printable"));
  EXPECT_THAT(Resolve({"--config", "/missing"}).status().message(), HasSubstr("cannot read"));
  EXPECT_THAT(Resolve({"--config", "c"}, {}, {{"c", "\n\ncolour = red\n"}}).status().message(),
              HasSubstr("c:3: unknown key 'colour'"));
  EXPECT_THAT(Resolve({"--config", "c"}, {}, {{"c", "listen\n"}}).status().message(),
              HasSubstr("c:1: expected 'key = value'"));
  EXPECT_THAT(Resolve({"--config", "c"}, {}, {{"c", "threads = many\n"}}).status().message(),
              HasSubstr("c:1: threads must be"));
}

TEST(ServeConfig, MapTiles) {
  EXPECT_EQ(Resolve({})->config.map_tiles, "https://tile.openstreetmap.org/{z}/{x}/{y}.png");
  const std::string local = "http://127.0.0.1:8081/{z}/{x}/{y}.png";
  EXPECT_EQ(Resolve({"--map-tiles", local})->config.map_tiles, local);
  EXPECT_EQ(Resolve({}, {{"CAMPOS_MAP_TILES", local}})->config.map_tiles, local);
  EXPECT_EQ(
      Resolve({"--config", "c"}, {}, {{"c", "map-tiles = " + local + "\n"}})->config.map_tiles,
      local);
  EXPECT_THAT(Resolve({"--map-tiles", "https://tiles.example.org/{z}/{x}.png"}).status().message(),
              HasSubstr("--map-tiles: the URL template's path must contain {z}, {x} and {y}"));
  EXPECT_THAT(
      Resolve({}, {{"CAMPOS_MAP_TILES", "file:///tiles/{z}/{x}/{y}.png"}}).status().message(),
      HasSubstr("CAMPOS_MAP_TILES: the URL template must start with https:// or http://"));
}

TEST(ServeConfig, HelpStopsParsing) {
  auto r = Resolve({"--help", "--nonsense"});
  ASSERT_TRUE(r.ok());
  EXPECT_TRUE(r->help);
  std::string usage = ServeUsage();
  for (const OptionSpec& o : kServeOptions) {
    EXPECT_THAT(usage, HasSubstr(std::string("--") + o.flag));
    EXPECT_THAT(usage, HasSubstr(o.env));
  }
}

}  // namespace
}  // namespace campos::server::cli
