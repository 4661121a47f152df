// The dashboard's files and the headers they carry: the tile template's CSP source, and the
// policy on what the embedded build serves (the page and its hashed assets).
#include "server/http/web_assets.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <map>
#include <string>
#include <string_view>

namespace campos::server {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;
using ::testing::StartsWith;

std::string SourceOf(std::string_view url_template) {
  engine::Result<std::string> source = MapTilesSource(url_template);
  EXPECT_TRUE(source.ok()) << url_template << ": " << source.status().message();
  return source.ok() ? *source : std::string();
}

std::string WhyNot(std::string_view url_template) {
  engine::Result<std::string> source = MapTilesSource(url_template);
  EXPECT_FALSE(source.ok()) << url_template << " gave " << (source.ok() ? *source : "");
  return source.ok() ? std::string() : source.status().message();
}

// The policy's directives by name: "img-src" -> "'self' data: blob: https://...".
std::map<std::string, std::string> Directives(std::string_view policy) {
  std::map<std::string, std::string> out;
  while (!policy.empty()) {
    std::size_t end = policy.find(';');
    std::string_view one = policy.substr(0, end);
    while (!one.empty() && one.front() == ' ') one.remove_prefix(1);
    std::size_t space = one.find(' ');
    out[std::string(one.substr(0, space))] =
        space == std::string_view::npos ? "" : std::string(one.substr(space + 1));
    if (end == std::string_view::npos) break;
    policy.remove_prefix(end + 1);
  }
  return out;
}

std::string HeaderOf(const api::Response& response, std::string_view name) {
  for (const auto& [key, value] : response.headers) {
    if (api::EqualsIgnoreCase(key, name)) return value;
  }
  return "";
}

api::Request Get(std::string target) {
  api::Request request;
  request.method = "GET";
  request.target = std::move(target);
  return request;
}

TEST(MapTilesSource, IsTheTemplatesOrigin) {
  EXPECT_EQ(SourceOf(api::kDefaultMapTiles), "https://tile.openstreetmap.org");
  EXPECT_EQ(SourceOf("http://10.0.0.5:8080/tiles/{z}/{x}/{y}.png?style=dark"),
            "http://10.0.0.5:8080");
  EXPECT_EQ(SourceOf("https://tiles.example.org/{z}/{y}/{x}@2x.webp"), "https://tiles.example.org");
  // Leaflet's {s} subdomains (a, b, c) need a wildcard: no other host gets through.
  EXPECT_EQ(SourceOf("https://{s}.tile.example.org/{z}/{x}/{y}.png"), "https://*.tile.example.org");
}

TEST(MapTilesSource, RefusesWhatIsNotATileUrlOfOneHost) {
  EXPECT_THAT(WhyNot("ftp://tiles.example.org/{z}/{x}/{y}.png"),
              HasSubstr("must start with https:// or http://"));
  EXPECT_THAT(WhyNot("//tiles.example.org/{z}/{x}/{y}.png"), HasSubstr("https:// or http://"));
  EXPECT_THAT(WhyNot("https://tiles.example.org/{z}/{x}.png"), HasSubstr("has no {y}"));
  EXPECT_THAT(WhyNot("https://tiles.example.org"), HasSubstr("no path with {z}, {x} and {y}"));
  EXPECT_THAT(WhyNot("https://{z}.example.org/{x}/{y}.png"), HasSubstr("has no {z}"));
  // What would widen the policy or break out of its header: another source list, a wildcard
  // host, quotes, spaces.
  EXPECT_THAT(WhyNot("https://a.example.org;script-src:1/{z}/{x}/{y}"),
              HasSubstr("is not a host name"));
  EXPECT_THAT(WhyNot("https://*/{z}/{x}/{y}.png"), HasSubstr("is not a host name"));
  EXPECT_THAT(WhyNot("https://tiles{s}.example.org/{z}/{x}/{y}.png"),
              HasSubstr("{s} only as its first label"));
  EXPECT_THAT(WhyNot("https://a.example.org/{z}/{x}/{y}.png 'unsafe-inline'"),
              HasSubstr("without spaces, quotes"));
  EXPECT_THAT(WhyNot("https://a.example.org/{z}/{x}/{y}.png\"onload"), HasSubstr("quotes"));
  EXPECT_THAT(WhyNot("https://user:pw@a.example.org/{z}/{x}/{y}.png"),
              HasSubstr("user name or password"));
  EXPECT_THAT(WhyNot("https://a.example.org:0/{z}/{x}/{y}.png"), HasSubstr("port must be"));
  EXPECT_THAT(WhyNot("https://a.example.org:99999/{z}/{x}/{y}.png"), HasSubstr("'99999'"));
  EXPECT_THAT(WhyNot("https://a.example.org:/{z}/{x}/{y}.png"), HasSubstr("port must be"));
  EXPECT_THAT(WhyNot("https://a..example.org/{z}/{x}/{y}.png"), HasSubstr("is not a host name"));
  EXPECT_THAT(WhyNot("https://-a.example.org/{z}/{x}/{y}.png"), HasSubstr("is not a host name"));
  EXPECT_THAT(WhyNot("https:///{z}/{x}/{y}.png"), HasSubstr("no host"));
  EXPECT_THAT(WhyNot("https://[::1]:8080/{z}/{x}/{y}.png"), HasSubstr("is not a host name"));

  std::string error;
  EXPECT_FALSE(WebAssetOptions{"https://a.example.org/{z}.png"}.IsValid(&error));
  EXPECT_THAT(error, HasSubstr("has no {x}"));
  EXPECT_TRUE(WebAssetOptions{}.IsValid(&error));
}

TEST(WebAssets, ThePolicyAllowsTheServerAndTheTileHostOnly) {
  const WebAssets web(WebAssetOptions{"https://{s}.tiles.example.org/{z}/{x}/{y}.png"});
  std::map<std::string, std::string> d = Directives(web.content_security_policy());
  EXPECT_EQ(d["default-src"], "'none'");
  EXPECT_EQ(d["script-src"], "'self'");  // no inline script, no eval
  EXPECT_EQ(d["style-src"], "'self'");   // no inline style, no style attributes
  EXPECT_EQ(d["img-src"], "'self' data: blob: https://*.tiles.example.org");
  EXPECT_EQ(d["connect-src"], "'self'");
  EXPECT_EQ(d["font-src"], "'self'");
  EXPECT_EQ(d["object-src"], "'none'");
  EXPECT_EQ(d["base-uri"], "'none'");
  EXPECT_EQ(d["form-action"], "'self'");
  EXPECT_EQ(d["frame-ancestors"], "'none'");
  EXPECT_THAT(web.content_security_policy(), Not(HasSubstr("unsafe")));

  // Options that are not valid allow no tile host at all, rather than a malformed policy.
  const WebAssets bad(WebAssetOptions{"https://a.example.org/{z}.png; img-src *"});
  EXPECT_EQ(Directives(bad.content_security_policy())["img-src"], "'self' data: blob:");
}

TEST(WebAssets, ThePageAndItsFilesCarryThePolicy) {
  const WebAssets web(WebAssetOptions{});
  std::optional<api::Response> page = web.Serve(Get("/"));
  ASSERT_TRUE(page.has_value());
  EXPECT_EQ(page->status, 200);
  EXPECT_THAT(page->content_type, StartsWith("text/html"));
  EXPECT_THAT(page->body, HasSubstr("<html"));
  EXPECT_EQ(HeaderOf(*page, "Content-Security-Policy"), web.content_security_policy());
  EXPECT_THAT(HeaderOf(*page, "Content-Security-Policy"),
              HasSubstr("img-src 'self' data: blob: https://tile.openstreetmap.org;"));
  EXPECT_EQ(HeaderOf(*page, "X-Frame-Options"), "DENY");
  EXPECT_EQ(HeaderOf(*page, "Cache-Control"), "no-cache");
  EXPECT_EQ(web.Serve(Get("/index.html?token=x"))->body, page->body);

  // Every script or stylesheet the page names is served, with the same headers.
  std::size_t at = 0;
  int assets = 0;
  while ((at = page->body.find("/assets/", at)) != std::string::npos) {
    std::size_t end = page->body.find('"', at);
    ASSERT_NE(end, std::string::npos);
    std::string target = page->body.substr(at, end - at);
    at = end;
    std::optional<api::Response> file = web.Serve(Get(target));
    ASSERT_TRUE(file.has_value()) << target;
    EXPECT_EQ(HeaderOf(*file, "Content-Security-Policy"), web.content_security_policy()) << target;
    EXPECT_EQ(HeaderOf(*file, "X-Frame-Options"), "DENY") << target;
    EXPECT_THAT(HeaderOf(*file, "Cache-Control"), HasSubstr("immutable")) << target;
    ++assets;
  }
  // A build without the dashboard (CAMPOS_BUILD_WEB=OFF) has a one-line page and no assets.
  if (page->body.find("built without its dashboard") == std::string::npos) {
    EXPECT_GE(assets, 2) << "the page names its script and its stylesheet";
  }
}

TEST(WebAssets, LeavesTheApiAndOtherMethodsAlone) {
  const WebAssets web(WebAssetOptions{});
  EXPECT_FALSE(web.Serve(Get("/api/v1/cameras")).has_value());
  EXPECT_FALSE(web.Serve(Get("/api/")).has_value());
  EXPECT_FALSE(web.Serve(Get("/no-such-file.js")).has_value());
  EXPECT_FALSE(web.Serve(Get("/assets/../index.html")).has_value());
  api::Request post = Get("/");
  post.method = "POST";
  EXPECT_FALSE(web.Serve(post).has_value());
}

}  // namespace
}  // namespace campos::server
