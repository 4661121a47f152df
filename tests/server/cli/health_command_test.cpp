#include "server/cli/health_command.hpp"

#include <gtest/gtest.h>

namespace campos::server::cli {
namespace {

TEST(ParseHealthUrl, HostPortAndPath) {
  auto t = ParseHealthUrl("http://10.0.0.5:8080/readyz");
  ASSERT_TRUE(t.ok()) << t.status().message();
  EXPECT_EQ(t->host, "10.0.0.5");
  EXPECT_EQ(t->port, "8080");
  EXPECT_EQ(t->path, "/readyz");

  auto bare = ParseHealthUrl("http://campos");
  ASSERT_TRUE(bare.ok());
  EXPECT_EQ(bare->port, "80");
  EXPECT_EQ(bare->path, "/readyz");

  auto v6 = ParseHealthUrl("http://[::1]:9000/healthz");
  ASSERT_TRUE(v6.ok()) << v6.status().message();
  EXPECT_EQ(v6->host, "::1");
  EXPECT_EQ(v6->port, "9000");
  EXPECT_EQ(v6->path, "/healthz");
  EXPECT_FALSE(v6->tls);

  auto secure = ParseHealthUrl("https://campos.example");
  ASSERT_TRUE(secure.ok());
  EXPECT_TRUE(secure->tls);
  EXPECT_EQ(secure->port, "443");
}

TEST(ParseHealthUrl, RefusesWhatItCannotAsk) {
  for (const char* bad : {"ftp://campos/readyz", "campos:8080", "http://:8080/", "http://h:0/",
                          "http://h:65536/", "http://h:80x/", "http://[::1/", "http://[::1]x/"}) {
    auto t = ParseHealthUrl(bad);
    EXPECT_FALSE(t.ok()) << bad;
    EXPECT_EQ(t.status().code(), engine::StatusCode::kInvalidArgument) << bad;
  }
}

TEST(LocalHealthTarget, WildcardsAreAskedOnLoopback) {
  EXPECT_EQ(LocalHealthTarget("0.0.0.0", 8080)->host, "127.0.0.1");
  EXPECT_EQ(LocalHealthTarget("", 8080)->host, "127.0.0.1");
  EXPECT_EQ(LocalHealthTarget("::", 8080)->host, "::1");
  auto named = LocalHealthTarget("192.168.1.4", 9000);
  ASSERT_TRUE(named.ok());
  EXPECT_EQ(named->host, "192.168.1.4");
  EXPECT_EQ(named->port, "9000");
  EXPECT_FALSE(LocalHealthTarget("127.0.0.1", 0).ok());
  EXPECT_FALSE(LocalHealthTarget("0.0.0.0", 8080)->tls);
  EXPECT_TRUE(LocalHealthTarget("0.0.0.0", 8443, /*tls=*/true)->tls);
}

}  // namespace
}  // namespace campos::server::cli
