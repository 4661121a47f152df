// The transport's origin rules without a socket: what --cors-origin accepts and how it is
// written, the CORS answers of a policy, and where a plain request on the TLS port is sent.
#include "server/http/origin.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace campos::server {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;
using ::testing::IsEmpty;
using ::testing::Pair;

std::optional<std::string> Origin(std::string_view text) {
  std::string error;
  std::optional<std::string> origin = NormaliseOrigin(text, &error);
  EXPECT_EQ(origin.has_value(), error.empty()) << error;
  return origin;
}

std::string OriginError(std::string_view text) {
  std::string error;
  EXPECT_FALSE(NormaliseOrigin(text, &error).has_value()) << text;
  return error;
}

TEST(NormaliseOrigin, WritesOriginsAsBrowsersSendThem) {
  EXPECT_EQ(Origin("https://site.example"), "https://site.example");
  EXPECT_EQ(Origin("HTTPS://Site.Example"), "https://site.example");
  EXPECT_EQ(Origin("https://site.example:443"), "https://site.example");
  EXPECT_EQ(Origin("http://site.example:80"), "http://site.example");
  EXPECT_EQ(Origin("http://site.example:443"), "http://site.example:443");
  EXPECT_EQ(Origin("https://10.0.0.7:8443"), "https://10.0.0.7:8443");
  EXPECT_EQ(Origin("http://[::1]:5173"), "http://[::1]:5173");
  EXPECT_EQ(Origin("http://[FE80::1]"), "http://[fe80::1]");
}

TEST(NormaliseOrigin, RefusesWhatIsNotAnOrigin) {
  EXPECT_THAT(OriginError("site.example"), HasSubstr("write scheme://host[:port]"));
  EXPECT_THAT(OriginError("*"), HasSubstr("write scheme://host[:port]"));
  EXPECT_THAT(OriginError("null"), HasSubstr("write scheme://host[:port]"));
  EXPECT_THAT(OriginError("ftp://site.example"), HasSubstr("scheme must be http or https"));
  EXPECT_THAT(OriginError("https://site.example/"), HasSubstr("no path"));
  EXPECT_THAT(OriginError("https://site.example/app"), HasSubstr("no path"));
  EXPECT_THAT(OriginError("https://site.example?x=1"), HasSubstr("no path, query"));
  EXPECT_THAT(OriginError("https://user:pw@site.example"), HasSubstr("no user name"));
  for (const char* bad : {"https://", "https://:8443", "https://site.example:", "https://a..b",
                          "https://site.example:0", "https://site.example:65536",
                          "https://site.example:8x", "https://*.site.example", "https://[::1",
                          "https://[nothex]:80", "https://[127.0.0.1]", "https://site example"}) {
    EXPECT_THAT(OriginError(bad), HasSubstr("the host must be")) << bad;
  }
}

TEST(ParseOriginList, SplitsNormalisesAndDropsDuplicates) {
  auto list = ParseOriginList(" https://a.example , http://B.example:8080,https://a.example:443");
  ASSERT_TRUE(list.ok()) << list.status().message();
  EXPECT_THAT(*list, ElementsAre("https://a.example", "http://b.example:8080"));
  EXPECT_THAT(ParseOriginList("https://a.example,,https://b.example").status().message(),
              HasSubstr("empty item"));
  EXPECT_THAT(ParseOriginList("").status().message(), HasSubstr("empty item"));
  EXPECT_THAT(ParseOriginList("https://a.example,b.example").status().message(),
              HasSubstr("'b.example' is not an origin"));
}

api::Request Req(std::string method, std::vector<std::pair<std::string, std::string>> headers) {
  api::Request r;
  r.method = std::move(method);
  r.target = "/api/v1/cameras";
  r.headers = std::move(headers);
  return r;
}

TEST(CorsPolicy, OffByDefault) {
  CorsPolicy off;
  EXPECT_FALSE(off.enabled());
  EXPECT_FALSE(off.Allows("https://a.example"));
  EXPECT_THAT(off.ResponseHeaders("https://a.example"), IsEmpty());
  EXPECT_FALSE(off.Preflight(Req(
      "OPTIONS", {{"Origin", "https://a.example"}, {"Access-Control-Request-Method", "POST"}})));
}

TEST(CorsPolicy, AllowsListedOriginsOnly) {
  CorsPolicy cors({"https://a.example", "http://localhost:5173"});
  EXPECT_TRUE(cors.Allows("https://a.example"));
  EXPECT_TRUE(cors.Allows("HTTPS://A.EXAMPLE"));
  EXPECT_FALSE(cors.Allows("https://a.example:8443"));
  EXPECT_FALSE(cors.Allows("https://b.example"));
  EXPECT_FALSE(cors.Allows(""));
  EXPECT_THAT(cors.ResponseHeaders("http://localhost:5173"),
              ElementsAre(Pair("Access-Control-Allow-Origin", "http://localhost:5173"),
                          Pair("Vary", "Origin")));
  // Another origin's answer varies by Origin too, and allows nothing.
  EXPECT_THAT(cors.ResponseHeaders("https://evil.example"), ElementsAre(Pair("Vary", "Origin")));
  EXPECT_THAT(cors.ResponseHeaders(""), ElementsAre(Pair("Vary", "Origin")));
}

TEST(CorsPolicy, AnswersPreflightsOfListedOrigins) {
  CorsPolicy cors({"https://a.example"});
  auto answer =
      cors.Preflight(Req("OPTIONS", {{"Origin", "https://a.example"},
                                     {"Access-Control-Request-Method", "DELETE"},
                                     {"Access-Control-Request-Headers", "authorization"}}));
  ASSERT_TRUE(answer);
  EXPECT_EQ(answer->status, 204);
  EXPECT_TRUE(answer->body.empty());
  std::map<std::string, std::string> headers(answer->headers.begin(), answer->headers.end());
  EXPECT_EQ(headers["Access-Control-Allow-Origin"], "https://a.example");
  EXPECT_EQ(headers["Access-Control-Allow-Methods"], "GET, HEAD, POST, PUT, PATCH, DELETE");
  EXPECT_EQ(headers["Access-Control-Allow-Headers"], "Authorization, Content-Type");
  EXPECT_EQ(headers["Vary"], "Origin");
  EXPECT_EQ(headers.count("Access-Control-Allow-Credentials"), 0u);
  // Not a preflight: an OPTIONS without the request method, or another origin's.
  EXPECT_FALSE(cors.Preflight(Req("OPTIONS", {{"Origin", "https://a.example"}})));
  EXPECT_FALSE(cors.Preflight(Req(
      "OPTIONS", {{"Origin", "https://b.example"}, {"Access-Control-Request-Method", "POST"}})));
  EXPECT_FALSE(cors.Preflight(
      Req("GET", {{"Origin", "https://a.example"}, {"Access-Control-Request-Method", "POST"}})));
}

std::optional<std::string> Location(std::optional<std::string_view> host, std::string_view target,
                                    std::string* error) {
  return HttpsRedirectLocation(host, "127.0.0.1:8443", target, error);
}

TEST(HttpsRedirectLocation, KeepsTheHostAndTarget) {
  std::string error;
  EXPECT_EQ(Location("cams.example:8443", "/api/v1/cameras?limit=2", &error),
            "https://cams.example:8443/api/v1/cameras?limit=2");
  EXPECT_EQ(Location("cams.example", "/", &error), "https://cams.example/");
  EXPECT_EQ(Location("[::1]:8443", "/x", &error), "https://[::1]:8443/x");
  // A path that starts with two slashes stays a path of this host.
  EXPECT_EQ(Location("cams.example", "//evil.example/x", &error),
            "https://cams.example//evil.example/x");
  // No Host header (HTTP/1.0): the address the connection came in on.
  EXPECT_EQ(Location(std::nullopt, "/readyz", &error), "https://127.0.0.1:8443/readyz");
}

TEST(HttpsRedirectLocation, RefusesHostsAndTargetsItCannotTrust) {
  for (const char* host : {"", "evil.example/x", "evil.example:99999", "a@b",
                           "evil.example:", "[::1", "bad host", "evil.example\\x"}) {
    std::string error;
    EXPECT_FALSE(Location(host, "/", &error)) << host;
    EXPECT_THAT(error, HasSubstr("is not a host name")) << host;
  }
  std::string error;
  EXPECT_FALSE(Location("cams.example", "http://evil.example/", &error));
  EXPECT_THAT(error, HasSubstr("must be a path"));
  EXPECT_FALSE(Location("cams.example", "*", &error));
}

}  // namespace
}  // namespace campos::server
