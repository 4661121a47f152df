// The TLS and CORS options of `campos serve`: from flags, the environment and the config file,
// and the usage errors (one file without the other, a bad plain-HTTP policy, an origin that is
// not one).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "server/cli/config.hpp"

namespace campos::server::cli {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;
using ::testing::IsEmpty;

engine::Result<ServeCommandLine> ResolveWith(std::vector<std::string> args,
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

std::string Error(std::vector<std::string> args, std::map<std::string, std::string> env = {}) {
  auto r = ResolveWith(std::move(args), std::move(env));
  EXPECT_FALSE(r.ok());
  return r.ok() ? "" : r.status().message();
}

TEST(ServeTlsConfig, OffByDefault) {
  auto r = ResolveWith({});
  ASSERT_TRUE(r.ok()) << r.status().message();
  EXPECT_EQ(r->config.tls_cert, "");
  EXPECT_EQ(r->config.tls_key, "");
  EXPECT_TRUE(r->config.tls_redirect_plain_http);
  EXPECT_THAT(r->config.cors_origins, IsEmpty());
}

TEST(ServeTlsConfig, FromFlagsEnvironmentAndFile) {
  auto flags = ResolveWith({"--tls-cert", "/etc/campos/fullchain.pem", "--tls-key=/etc/k.pem",
                            "--tls-plain-http", "refuse"});
  ASSERT_TRUE(flags.ok()) << flags.status().message();
  EXPECT_EQ(flags->config.tls_cert, "/etc/campos/fullchain.pem");
  EXPECT_EQ(flags->config.tls_key, "/etc/k.pem");
  EXPECT_FALSE(flags->config.tls_redirect_plain_http);

  auto env = ResolveWith({}, {{"CAMPOS_TLS_CERT", "c.pem"},
                              {"CAMPOS_TLS_KEY", "k.pem"},
                              {"CAMPOS_TLS_PLAIN_HTTP", "redirect"},
                              {"CAMPOS_CORS_ORIGIN", "https://ops.example"}});
  ASSERT_TRUE(env.ok()) << env.status().message();
  EXPECT_EQ(env->config.tls_cert, "c.pem");
  EXPECT_EQ(env->config.tls_key, "k.pem");
  EXPECT_TRUE(env->config.tls_redirect_plain_http);
  EXPECT_THAT(env->config.cors_origins, ElementsAre("https://ops.example"));

  auto file = ResolveWith({"--config", "campos.conf"}, {},
                          {{"campos.conf",
                            "tls-cert = /c.pem\ntls-key = /k.pem\ntls-plain-http = refuse\n"
                            "cors-origin = https://a.example, http://localhost:5173\n"}});
  ASSERT_TRUE(file.ok()) << file.status().message();
  EXPECT_EQ(file->config.tls_cert, "/c.pem");
  EXPECT_EQ(file->config.tls_key, "/k.pem");
  EXPECT_FALSE(file->config.tls_redirect_plain_http);
  EXPECT_THAT(file->config.cors_origins, ElementsAre("https://a.example", "http://localhost:5173"));

  // A flag wins over the environment.
  auto both = ResolveWith({"--tls-cert", "flag.pem"},
                          {{"CAMPOS_TLS_CERT", "env.pem"}, {"CAMPOS_TLS_KEY", "k.pem"}});
  ASSERT_TRUE(both.ok()) << both.status().message();
  EXPECT_EQ(both->config.tls_cert, "flag.pem");
}

TEST(ServeTlsConfig, OneFileWithoutTheOtherIsAUsageError) {
  EXPECT_THAT(Error({"--tls-cert", "c.pem"}),
              HasSubstr("--tls-cert (CAMPOS_TLS_CERT) is set but not --tls-key"));
  EXPECT_THAT(Error({"--tls-key", "k.pem"}),
              HasSubstr("--tls-key (CAMPOS_TLS_KEY) is set but not --tls-cert"));
  EXPECT_THAT(Error({}, {{"CAMPOS_TLS_KEY", "k.pem"}}), HasSubstr("give both files, or neither"));
  EXPECT_THAT(Error({"--tls-cert", "", "--tls-key", "k.pem"}),
              HasSubstr("--tls-cert: tls-cert must name a PEM file"));
}

TEST(ServeTlsConfig, BadPlainHttpPolicy) {
  EXPECT_THAT(
      Error({"--tls-plain-http", "allow"}),
      HasSubstr("--tls-plain-http: tls-plain-http must be redirect or refuse, not 'allow'"));
  EXPECT_THAT(Error({}, {{"CAMPOS_TLS_PLAIN_HTTP", "Redirect"}}),
              HasSubstr("CAMPOS_TLS_PLAIN_HTTP: tls-plain-http must be redirect or refuse"));
}

TEST(ServeTlsConfig, MalformedCorsOrigins) {
  EXPECT_THAT(Error({"--cors-origin", "*"}), HasSubstr("--cors-origin: '*' is not an origin"));
  EXPECT_THAT(Error({"--cors-origin", "https://a.example/"}), HasSubstr("no path"));
  EXPECT_THAT(Error({"--cors-origin", "https://a.example,ops.example"}),
              HasSubstr("'ops.example' is not an origin"));
  EXPECT_THAT(Error({"--cors-origin", "ftp://a.example"}), HasSubstr("scheme must be http"));
  EXPECT_THAT(Error({"--cors-origin", "https://a.example,"}), HasSubstr("empty item"));
  EXPECT_THAT(Error({}, {{"CAMPOS_CORS_ORIGIN", "https://a.example:99999"}}),
              HasSubstr("CAMPOS_CORS_ORIGIN: 'https://a.example:99999' is not an origin"));
  // Written as a browser sends it.
  auto r = ResolveWith({"--cors-origin", "HTTPS://Ops.Example:443,http://10.1.2.3:8080"});
  ASSERT_TRUE(r.ok()) << r.status().message();
  EXPECT_THAT(r->config.cors_origins, ElementsAre("https://ops.example", "http://10.1.2.3:8080"));
}

TEST(ServeTlsConfig, HelpListsTheOptions) {
  const std::string usage = ServeUsage();
  for (const char* option :
       {"--tls-cert FILE", "--tls-key FILE", "--tls-plain-http redirect|refuse",
        "--cors-origin ORIGINS", "CAMPOS_TLS_CERT", "CAMPOS_CORS_ORIGIN"}) {
    EXPECT_THAT(usage, HasSubstr(option));
  }
}

}  // namespace
}  // namespace campos::server::cli
