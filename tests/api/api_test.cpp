// The API's behaviour without sockets: routing, token, content type, the error model, and the
// OpenAPI document's agreement with the router.
#include "api/api.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <set>

#include "tests/support/fake_live_view.hpp"
#include "tests/support/memory_audit_log.hpp"
#include "tests/support/memory_calibration_repository.hpp"
#include "tests/support/memory_camera_repository.hpp"
#include "tests/support/memory_site_repository.hpp"
#include "tests/support/memory_track_repository.hpp"

namespace campos::api {
namespace {

using ::testing::HasSubstr;

class ApiTest : public ::testing::Test {
 protected:
  Response Call(std::string method, std::string target, std::string body = "",
                std::string content_type = "application/json", std::string auth = "") {
    Request r;
    r.method = std::move(method);
    r.target = std::move(target);
    r.body = std::move(body);
    if (!content_type.empty()) r.headers.emplace_back("content-type", content_type);
    if (!auth.empty()) r.headers.emplace_back("Authorization", auth);
    return api_->Handle(r);
  }

  static nlohmann::json Json(const Response& r) { return nlohmann::json::parse(r.body); }

  // Checks the RFC 9457 shape and returns the body.
  static nlohmann::json ExpectProblem(const Response& r, int status, std::string_view slug) {
    EXPECT_EQ(r.status, status) << r.body;
    EXPECT_EQ(r.content_type, "application/problem+json");
    nlohmann::json j = Json(r);
    EXPECT_EQ(j["type"], "urn:campos:problem:" + std::string(slug)) << r.body;
    EXPECT_EQ(j["status"], status);
    EXPECT_TRUE(j["title"].is_string());
    EXPECT_TRUE(j["detail"].is_string());
    return j;
  }

  void UseToken(std::string token) {
    api_ = std::make_unique<Api>(&repo_, nullptr, ApiOptions::WithTokens({std::move(token), ""}));
  }

  testing::MemoryCameraRepository repo_;
  engine::Status readiness_ = engine::Status::Ok();
  std::unique_ptr<Api> api_ = std::make_unique<Api>(
      &repo_, [this] { return readiness_; }, ApiOptions{});
};

TEST_F(ApiTest, CreateGetListPatchDelete) {
  Response created = Call("POST", "/api/v1/cameras", R"({"name":"lobby","url":"sim://demo"})");
  ASSERT_EQ(created.status, 201) << created.body;
  nlohmann::json camera = Json(created);
  EXPECT_EQ(camera["name"], "lobby");
  EXPECT_EQ(camera["enabled"], true);
  std::string id = std::to_string(camera["id"].get<int>());
  EXPECT_THAT(created.headers, ::testing::Contains(std::pair<std::string, std::string>(
                                   "Location", "/api/v1/cameras/" + id)));

  Response got = Call("GET", "/api/v1/cameras/" + id);
  EXPECT_EQ(got.status, 200);
  EXPECT_EQ(Json(got), camera);

  Response list = Call("GET", "/api/v1/cameras/");  // trailing slash is the same path
  ASSERT_EQ(list.status, 200);
  EXPECT_EQ(Json(list)["cameras"].size(), 1u);

  Response patched = Call("PATCH", "/api/v1/cameras/" + id, R"({"enabled":false})",
                          "application/merge-patch+json");
  ASSERT_EQ(patched.status, 200) << patched.body;
  EXPECT_EQ(Json(patched)["enabled"], false);
  EXPECT_EQ(Json(patched)["name"], "lobby");

  EXPECT_EQ(Call("DELETE", "/api/v1/cameras/" + id).status, 204);
  ExpectProblem(Call("GET", "/api/v1/cameras/" + id), 404, "not-found");
  ExpectProblem(Call("DELETE", "/api/v1/cameras/" + id), 404, "not-found");
}

TEST_F(ApiTest, MalformedJsonIs400AndChangesNothing) {
  for (const char* body : {"", "{", "{\"name\":", "not json", "{\"name\":\"a\",}", "\xff\xfe"}) {
    nlohmann::json p = ExpectProblem(Call("POST", "/api/v1/cameras", body), 400, "malformed-json");
    EXPECT_THAT(p["detail"].get<std::string>(),
                ::testing::AnyOf(HasSubstr("not valid JSON"), HasSubstr("empty")));
  }
  EXPECT_TRUE(repo_.List()->empty());
}

TEST_F(ApiTest, DeepNestingIsRefusedBeforeParsing) {
  std::string deep(100000, '[');
  nlohmann::json p = ExpectProblem(Call("POST", "/api/v1/cameras", deep), 400, "malformed-json");
  EXPECT_THAT(p["detail"].get<std::string>(), HasSubstr("deeper than 64"));
  // Brackets inside strings do not count.
  Response ok =
      Call("POST", "/api/v1/cameras",
           R"({"name":"[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[",)"
           R"("url":"sim://demo"})");
  EXPECT_EQ(ok.status, 201) << ok.body;
}

TEST_F(ApiTest, InvalidFieldsNameTheField) {
  nlohmann::json p = ExpectProblem(
      Call("POST", "/api/v1/cameras", R"({"name":"a","url":"ftp://x"})"), 400, "invalid-field");
  EXPECT_EQ(p["field"], "/url");
  ASSERT_EQ(p["errors"].size(), 1u);
  EXPECT_EQ(p["errors"][0]["field"], "/url");

  p = ExpectProblem(Call("POST", "/api/v1/cameras", R"({"name":"a","url":"sim://d","x":1})"), 400,
                    "invalid-field");
  EXPECT_EQ(p["field"], "/x");
  EXPECT_TRUE(repo_.List()->empty());
}

// The detector option over REST: hybrid by default, kept as sent, a bad one a 400 naming
// /options/detector that changes nothing.
TEST_F(ApiTest, TheDetectorOptionRoundTripsAndIsChecked) {
  Response plain = Call("POST", "/api/v1/cameras", R"({"name":"a","url":"sim://d"})");
  ASSERT_EQ(plain.status, 201) << plain.body;
  EXPECT_EQ(Json(plain)["options"]["detector"], "hybrid");
  Response created = Call("POST", "/api/v1/cameras",
                          R"({"name":"b","url":"sim://d","options":{"detector":"motion"}})");
  ASSERT_EQ(created.status, 201) << created.body;
  const std::string id = std::to_string(Json(created)["id"].get<std::int64_t>());
  EXPECT_EQ(Json(Call("GET", "/api/v1/cameras/" + id))["options"]["detector"], "motion");
  Response patched =
      Call("PATCH", "/api/v1/cameras/" + id, R"({"options":{"detector":"cnn","grey":true}})");
  ASSERT_EQ(patched.status, 200) << patched.body;
  nlohmann::json got = Json(Call("GET", "/api/v1/cameras/" + id));
  EXPECT_EQ(got["options"]["detector"], "cnn");
  EXPECT_EQ(got["options"]["grey"], true);

  for (const char* bad : {R"({"options":{"detector":"yolo"}})", R"({"options":{"detector":2}})",
                          R"({"options":{"detector":""}})"}) {
    nlohmann::json p =
        ExpectProblem(Call("PATCH", "/api/v1/cameras/" + id, bad), 400, "invalid-field");
    EXPECT_EQ(p["field"], "/options/detector") << bad;
    EXPECT_THAT(p["detail"].get<std::string>(), HasSubstr("\"motion\", \"cnn\" or \"hybrid\""));
  }
  ExpectProblem(Call("POST", "/api/v1/cameras",
                     R"({"name":"c","url":"sim://d","options":{"detector":"gpu"}})"),
                400, "invalid-field");
  EXPECT_EQ(Json(Call("GET", "/api/v1/cameras/" + id))["options"], got["options"]);
  EXPECT_EQ(repo_.List()->size(), 2u);
}

TEST_F(ApiTest, DuplicateNameIs409CaseInsensitive) {
  ASSERT_EQ(Call("POST", "/api/v1/cameras", R"({"name":"Lobby","url":"sim://a"})").status, 201);
  ExpectProblem(Call("POST", "/api/v1/cameras", R"({"name":"lobby","url":"sim://b"})"), 409,
                "conflict");
  ASSERT_EQ(Call("POST", "/api/v1/cameras", R"({"name":"Gate","url":"sim://c"})").status, 201);
  ExpectProblem(Call("PATCH", "/api/v1/cameras/2", R"({"name":"LOBBY","url":"sim://z"})"), 409,
                "conflict");
  // The failed patch changed nothing, not even the url it also carried.
  EXPECT_EQ(repo_.Get(2)->url, "sim://c");
  EXPECT_EQ(repo_.Get(2)->name, "Gate");
}

TEST_F(ApiTest, UnknownPathsAndIdsAre404) {
  ExpectProblem(Call("GET", "/api/v1/nothing"), 404, "not-found");
  ExpectProblem(Call("GET", "/"), 404, "not-found");
  for (const char* id : {"0", "-1", "abc", "1.5", "99999999999999999999999", "7"}) {
    ExpectProblem(Call("GET", std::string("/api/v1/cameras/") + id), 404, "not-found");
    ExpectProblem(Call("PATCH", std::string("/api/v1/cameras/") + id, R"({"enabled":true})"), 404,
                  "not-found");
  }
}

TEST_F(ApiTest, WrongMethodIs405WithAllow) {
  Response r = Call("PUT", "/api/v1/cameras", "{}");
  ExpectProblem(r, 405, "method-not-allowed");
  EXPECT_THAT(r.headers,
              ::testing::Contains(std::pair<std::string, std::string>("Allow", "GET, HEAD, POST")));
  ExpectProblem(Call("POST", "/healthz", "{}"), 405, "method-not-allowed");
}

TEST_F(ApiTest, WrongContentTypeIs415) {
  for (const char* type :
       {"", "text/plain", "application/x-www-form-urlencoded", "application/jsonx"}) {
    ExpectProblem(Call("POST", "/api/v1/cameras", R"({"name":"a","url":"sim://d"})", type), 415,
                  "unsupported-media-type");
  }
  EXPECT_EQ(Call("POST", "/api/v1/cameras", R"({"name":"a","url":"sim://d"})",
                 "Application/JSON; charset=utf-8")
                .status,
            201);
}

TEST_F(ApiTest, TokenGuardsEveryRequestButHealth) {
  UseToken("s3cret-token");
  const std::string body = R"({"name":"a","url":"sim://d"})";
  Response missing = Call("POST", "/api/v1/cameras", body);
  ExpectProblem(missing, 401, "unauthorized");
  EXPECT_THAT(missing.headers, ::testing::Contains(::testing::Key("WWW-Authenticate")));
  ExpectProblem(Call("POST", "/api/v1/cameras", body, "application/json", "Bearer wrong"), 401,
                "unauthorized");
  ExpectProblem(Call("POST", "/api/v1/cameras", body, "application/json", "Bearer s3cret-toke"),
                401, "unauthorized");
  ExpectProblem(Call("POST", "/api/v1/cameras", body, "application/json", "s3cret-token"), 401,
                "unauthorized");
  EXPECT_TRUE(repo_.List()->empty());
  EXPECT_EQ(Call("POST", "/api/v1/cameras", body, "application/json", "Bearer s3cret-token").status,
            201);
  // With a token configured, reads need one too (the viewer's or the operator's); health not.
  ExpectProblem(Call("GET", "/api/v1/cameras", "", ""), 401, "unauthorized");
  EXPECT_EQ(Call("GET", "/api/v1/cameras", "", "", "Bearer s3cret-token").status, 200);
  EXPECT_EQ(Call("GET", "/healthz", "", "").status, 200);
  EXPECT_EQ(Call("GET", "/readyz", "", "").status, 200);
  // A plain GET of the stream's URL needs the token as its WebSocket does: a browser whose upgrade
  // was refused asks it why. With the token it is the usual "use a WebSocket".
  ExpectProblem(Call("GET", "/api/v1/stream", "", ""), 401, "unauthorized");
  ExpectProblem(Call("GET", "/api/v1/stream", "", "", "Bearer s3cret-token"), 400, "bad-request");
  ExpectProblem(Call("DELETE", "/api/v1/cameras/1"), 401, "unauthorized");
  ExpectProblem(Call("PATCH", "/api/v1/cameras/1", "{}"), 401, "unauthorized");
  EXPECT_EQ(repo_.List()->size(), 1u);
}

TEST_F(ApiTest, TheCameraListIsCachedPerRevisionWithItsETag) {
  auto header = [](const Response& r, std::string_view name) {
    for (const auto& [k, v] : r.headers) {
      if (k == name) return v;
    }
    return std::string();
  };
  auto list = [&](std::string if_none_match = "") {
    Request r;
    r.method = "GET";
    r.target = "/api/v1/cameras";
    if (!if_none_match.empty()) r.headers.emplace_back("If-None-Match", if_none_match);
    return api_->Handle(r);
  };
  ASSERT_EQ(Call("POST", "/api/v1/cameras", R"({"name":"a","url":"sim://demo"})").status, 201);
  Response first = list();
  ASSERT_EQ(first.status, 200);
  const std::string etag = header(first, "ETag");
  EXPECT_THAT(etag, ::testing::MatchesRegex(R"(W/"cameras-[0-9]+-[0-9]+")"));
  EXPECT_EQ(list().body, first.body);
  Response same = list(etag);
  EXPECT_EQ(same.status, 304);
  EXPECT_TRUE(same.body.empty());
  EXPECT_EQ(header(same, "ETag"), etag);
  EXPECT_EQ(list("\"other\", " + etag.substr(2)).status, 304);  // a list; weak comparison
  EXPECT_EQ(list("*").status, 304);
  EXPECT_EQ(list("\"other\"").status, 200);
  // Every change moves the revision on: the list is built again, with a new tag.
  ASSERT_EQ(Call("POST", "/api/v1/cameras", R"({"name":"b","url":"sim://demo"})").status, 201);
  Response second = list(etag);
  ASSERT_EQ(second.status, 200);
  EXPECT_NE(header(second, "ETag"), etag);
  EXPECT_EQ(Json(second)["cameras"].size(), 2u);
  ASSERT_EQ(Call("PATCH", "/api/v1/cameras/1", R"({"name":"a2"})").status, 200);
  EXPECT_EQ(Json(list())["cameras"][0]["name"], "a2");
  ASSERT_EQ(Call("DELETE", "/api/v1/cameras/2").status, 204);
  EXPECT_EQ(Json(list())["cameras"].size(), 1u);
  // A failed change leaves the cameras as they were, and the answer says so.
  EXPECT_EQ(Call("POST", "/api/v1/cameras", R"({"name":"A2","url":"sim://demo"})").status, 409);
  EXPECT_EQ(Json(list())["cameras"].size(), 1u);
}

TEST(RedactTokens, OnlyTheTokensValueGoes) {
  EXPECT_EQ(RedactTokens("/api/v1/stream"), "/api/v1/stream");
  EXPECT_EQ(RedactTokens("/api/v1/stream?token=s3cret"), "/api/v1/stream?token=redacted");
  EXPECT_EQ(RedactTokens("/api/v1/stream?camera=1&token=s3cret&bbox=0,0,1,1"),
            "/api/v1/stream?camera=1&token=redacted&bbox=0,0,1,1");
  EXPECT_EQ(RedactTokens("/x?token=a&token=b"), "/x?token=redacted&token=redacted");
  EXPECT_EQ(RedactTokens("/x?tokens=a&token"), "/x?tokens=a&token");
}

TEST(TokenMatches, OnlyTheWholeTokenMatches) {
  EXPECT_TRUE(TokenMatches("abc123", "abc123"));
  EXPECT_FALSE(TokenMatches("abc12", "abc123"));
  EXPECT_FALSE(TokenMatches("abc1234", "abc123"));
  EXPECT_FALSE(TokenMatches("abc124", "abc123"));
  EXPECT_FALSE(TokenMatches("", "abc123"));
  EXPECT_FALSE(TokenMatches("", ""));  // no token configured never means "any token"
  EXPECT_FALSE(TokenMatches(std::string("abc\0"
                                        "23",
                                        6),
                            "abc123"));
  EXPECT_TRUE(BearerMatches("Bearer abc123", "abc123"));
  EXPECT_TRUE(BearerMatches("BEARER abc123", "abc123"));
  EXPECT_FALSE(BearerMatches("Basic abc123", "abc123"));
  EXPECT_FALSE(BearerMatches("Bearer  abc123", "abc123"));
  EXPECT_FALSE(BearerMatches("Bearer", "abc123"));
  EXPECT_FALSE(BearerMatches("abc123", "abc123"));
}

TEST_F(ApiTest, HealthAndReadiness) {
  Response health = Call("GET", "/healthz");
  EXPECT_EQ(health.status, 200);
  EXPECT_EQ(Json(health)["status"], "ok");
  EXPECT_EQ(Call("GET", "/readyz").status, 200);
  readiness_ = engine::Unavailable("database is locked");
  nlohmann::json p = ExpectProblem(Call("GET", "/readyz"), 503, "unavailable");
  EXPECT_THAT(p["detail"].get<std::string>(), HasSubstr("database is locked"));
}

// The OpenAPI document describes exactly the routes the router serves, and every reference in it
// resolves.
TEST_F(ApiTest, OpenApiMatchesRoutes) {
  Response r = Call("GET", "/api/v1/openapi.json");
  ASSERT_EQ(r.status, 200);
  nlohmann::json doc = Json(r);
  EXPECT_EQ(doc["openapi"], "3.1.0");

  std::set<std::string> documented;
  for (const auto& [path, item] : doc["paths"].items()) {
    for (const auto& [method, op] : item.items()) {
      if (method == "parameters") continue;
      std::string upper = method;
      for (char& c : upper) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
      documented.insert(upper + " " + path);
      EXPECT_TRUE(op.contains("responses")) << method << " " << path;
      EXPECT_TRUE(op.contains("operationId")) << method << " " << path;
    }
  }
  // Every service present, so that every resource adds its routes.
  testing::MemoryCalibrationRepository calibrations(&repo_);
  ApiServices services;
  services.cameras = &repo_;
  services.calibrations = &calibrations;
  testing::MemoryTrackRepository tracks;
  services.tracks = &tracks;
  testing::FakeLiveView live;
  services.live = &live;
  testing::MemorySiteRepository site;
  services.site = &site;
  testing::MemoryAuditLog audit;
  ApiOptions options;
  options.audit = &audit;
  const Api full(services, std::move(options));
  std::set<std::string> served;
  for (const RouteInfo& route : full.Routes()) {
    for (const std::string& method : route.methods) served.insert(method + " " + route.path);
  }
  EXPECT_EQ(documented, served);

  // Each route's Access is its operation's "x-role", and its "security" follows: none for an
  // open route; the bearer token (or none, when the server has no token); and ?token= for
  // kViewerOrQuery. The 401 answer is documented wherever a token is asked for, 403 wherever
  // the viewer's is not enough.
  for (const RouteInfo& route : full.Routes()) {
    ASSERT_EQ(route.access.size(), route.methods.size()) << route.path;
    for (std::size_t i = 0; i < route.methods.size(); ++i) {
      std::string method = route.methods[i];
      for (char& c : method) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
      const nlohmann::json& op = doc["paths"][route.path][method];
      const std::string where = route.methods[i] + " " + route.path;
      const Access access = route.access[i];
      const char* role = access == Access::kOpen            ? "open"
                         : access == Access::kViewer        ? "viewer"
                         : access == Access::kViewerOrQuery ? "viewer-or-query"
                                                            : "operator";
      EXPECT_EQ(op.value("x-role", ""), role) << where;
      nlohmann::json want = nullptr;
      if (access == Access::kViewer || access == Access::kOperator) {
        want = nlohmann::json::parse(R"([{"bearer": []}, {}])");
      } else if (access == Access::kViewerOrQuery) {
        want = nlohmann::json::parse(R"([{"bearer": []}, {"token": []}, {}])");
      }
      EXPECT_EQ(op.contains("security") ? op["security"] : nlohmann::json(nullptr), want) << where;
      EXPECT_EQ(op["responses"].contains("401"), access != Access::kOpen) << where;
      EXPECT_EQ(op["responses"].contains("403"), access == Access::kOperator) << where;
    }
  }

  // Every "$ref" points at something that exists.
  std::function<void(const nlohmann::json&)> check = [&](const nlohmann::json& node) {
    if (node.is_object()) {
      if (node.contains("$ref")) {
        std::string ref = node["$ref"];
        ASSERT_EQ(ref.rfind("#/", 0), 0u) << ref;
        EXPECT_NO_THROW((void)doc.at(nlohmann::json::json_pointer(ref.substr(1)))) << ref;
      }
      for (const auto& [k, v] : node.items()) check(v);
    } else if (node.is_array()) {
      for (const auto& v : node) check(v);
    }
  };
  check(doc);
}

// A camera answer of a server that has its calibrations (as campos serve does) carries exactly
// the properties its schema lists.
TEST_F(ApiTest, CameraAnswersMatchTheSchema) {
  nlohmann::json schema = OpenApiDocument()["components"]["schemas"]["Camera"];
  testing::MemoryCalibrationRepository calibrations(&repo_);
  ApiServices services;
  services.cameras = &repo_;
  services.calibrations = &calibrations;
  api_ = std::make_unique<Api>(services, ApiOptions{});
  Response created = Call("POST", "/api/v1/cameras", R"({"name":"a","url":"sim://d"})");
  nlohmann::json camera = Json(created);
  std::set<std::string> got;
  std::set<std::string> want;
  for (const auto& [k, v] : camera.items()) got.insert(k);
  for (const auto& [k, v] : schema["properties"].items()) want.insert(k);
  EXPECT_EQ(got, want);
  std::set<std::string> required(schema["required"].begin(), schema["required"].end());
  EXPECT_EQ(required, want);
}

}  // namespace
}  // namespace campos::api
