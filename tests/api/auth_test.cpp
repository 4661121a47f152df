// Roles and tokens (api/auth.hpp), the audit log (api/audit.hpp) as Api::Handle keeps it, and a
// table of every documented operation against each role: what a caller with no token, a wrong
// one, the viewer's and the operator's gets.
#include "api/auth.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "api/api.hpp"
#include "api/audit.hpp"
#include "tests/support/fake_live_view.hpp"
#include "tests/support/memory_audit_log.hpp"
#include "tests/support/memory_calibration_repository.hpp"
#include "tests/support/memory_camera_repository.hpp"
#include "tests/support/memory_site_repository.hpp"
#include "tests/support/memory_track_repository.hpp"

namespace campos::api {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

Request WithBearer(std::string target, std::string token, std::string method = "GET") {
  Request r;
  r.method = std::move(method);
  r.target = std::move(target);
  if (!token.empty()) r.headers.emplace_back("Authorization", "Bearer " + token);
  return r;
}

const Tokens kBoth{"op-token-1", "view-token-2"};

TEST(Tokens, RefusesPairsThatCannotServe) {
  EXPECT_FALSE(Tokens{}.Problem());
  EXPECT_FALSE(kBoth.Problem());
  EXPECT_FALSE((Tokens{"only-op", ""}).Problem());
  EXPECT_THAT(Tokens({"", "viewer"}).Problem().value_or(""), HasSubstr("needs an API"));
  EXPECT_THAT(Tokens({"same", "same"}).Problem().value_or(""), HasSubstr("must differ"));
  EXPECT_THAT(Tokens({"has space", ""}).Problem().value_or(""), HasSubstr("printable ASCII"));
  EXPECT_THAT(Tokens({"ok", "tab\there"}).Problem().value_or(""), HasSubstr("viewer token"));
}

TEST(RoleOf, NoTokensMakeEveryoneAnOperator) {
  EXPECT_EQ(RoleOf(WithBearer("/api/v1/cameras", ""), Tokens{}, false), Role::kOperator);
  EXPECT_EQ(RoleOf(WithBearer("/api/v1/cameras", "anything"), Tokens{}, false), Role::kOperator);
}

TEST(RoleOf, EachTokenItsRole) {
  EXPECT_EQ(RoleOf(WithBearer("/x", "op-token-1"), kBoth, false), Role::kOperator);
  EXPECT_EQ(RoleOf(WithBearer("/x", "view-token-2"), kBoth, false), Role::kViewer);
  EXPECT_EQ(RoleOf(WithBearer("/x", "view-token-"), kBoth, false), Role::kNone);  // a prefix
  EXPECT_EQ(RoleOf(WithBearer("/x", "op-token-12"), kBoth, false), Role::kNone);  // longer
  EXPECT_EQ(RoleOf(WithBearer("/x", ""), kBoth, false), Role::kNone);
  // Only the operator's token configured: the viewer's empty token matches nothing.
  const Tokens op_only{"op-token-1", ""};
  EXPECT_EQ(RoleOf(WithBearer("/x", "op-token-1"), op_only, false), Role::kOperator);
  Request empty_bearer;
  empty_bearer.headers.emplace_back("Authorization", "Bearer ");
  EXPECT_EQ(RoleOf(empty_bearer, op_only, false), Role::kNone);
}

TEST(RoleOf, QueryTokenOnlyWhereAllowed) {
  const Request r = WithBearer("/api/v1/stream?token=view-token-2", "");
  EXPECT_EQ(RoleOf(r, kBoth, /*query_allowed=*/true), Role::kViewer);
  EXPECT_EQ(RoleOf(r, kBoth, /*query_allowed=*/false), Role::kNone);
  EXPECT_EQ(RoleOf(WithBearer("/s?token=op-token-1", ""), kBoth, true), Role::kOperator);
  EXPECT_EQ(RoleOf(WithBearer("/s?token=op%2Dtoken%2D1", ""), kBoth, true), Role::kOperator);
}

TEST(Refusal, SaysWhichAndWhy) {
  Request none = WithBearer("/api/v1/cameras", "", "POST");
  std::optional<Response> r = Refusal(none, Access::kOperator, Role::kNone);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 401);
  EXPECT_THAT(r->body, HasSubstr("needs a token"));
  EXPECT_THAT(r->headers,
              ::testing::Contains(::testing::Pair("WWW-Authenticate", HasSubstr("Bearer"))));
  Request wrong = WithBearer("/api/v1/cameras", "nope", "POST");
  EXPECT_THAT(Refusal(wrong, Access::kOperator, Role::kNone)->body, HasSubstr("wrong"));
  std::optional<Response> viewer = Refusal(wrong, Access::kOperator, Role::kViewer);
  ASSERT_TRUE(viewer);
  EXPECT_EQ(viewer->status, 403);
  EXPECT_THAT(viewer->body, HasSubstr("operator's token"));
  EXPECT_FALSE(Refusal(wrong, Access::kViewer, Role::kViewer));
  EXPECT_FALSE(Refusal(none, Access::kOpen, Role::kNone));
  EXPECT_THAT(Refusal(none, Access::kViewerOrQuery, Role::kNone)->body, HasSubstr("?token="));
}

TEST(TokenStore, ReplacedTokensApplyToTheNextRequest) {
  auto store = std::make_shared<TokenStore>(Tokens{"old-op", ""});
  testing::MemoryCameraRepository cameras;
  ApiOptions options;
  options.tokens = store;
  Api api(&cameras, nullptr, std::move(options));
  EXPECT_EQ(api.Handle(WithBearer("/api/v1/cameras", "old-op")).status, 200);
  store->Replace(Tokens{"new-op", "new-view"});
  EXPECT_EQ(api.Handle(WithBearer("/api/v1/cameras", "old-op")).status, 401);
  EXPECT_EQ(api.Handle(WithBearer("/api/v1/cameras", "new-view")).status, 200);
  EXPECT_EQ(api.Handle(WithBearer("/api/v1/cameras", "new-view", "POST")).status, 403);
}

TEST(RedactedSummary, MasksUrlPasswordsAndSecretFields) {
  const std::string s = RedactedSummary(
      R"({"name":"gate","url":"rtsp://admin:s3cret@10.0.0.5/x","options":{"api_key":"k1",)"
      R"("Password":"p2","nested":[{"token":"t3"}]},"note":"see http://u:pw@h/ and ftp://h/"})");
  for (const char* secret : {"s3cret", "k1", "p2", "t3", ":pw@"}) {
    EXPECT_THAT(s, Not(HasSubstr(secret))) << s;
  }
  EXPECT_THAT(s, HasSubstr("rtsp://admin:***@10.0.0.5/x"));
  EXPECT_THAT(s, HasSubstr("http://u:***@h/"));
  EXPECT_THAT(s, HasSubstr("\"name\":\"gate\""));
  EXPECT_EQ(RedactedSummary(""), "");
  EXPECT_EQ(RedactedSummary("{not json"), "(9 bytes, not JSON)");
  const std::string big = RedactedSummary("{\"a\":\"" + std::string(4000, 'x') + "\"}");
  EXPECT_LE(big.size(), kAuditSummaryBytes + 3);
  EXPECT_THAT(big, ::testing::EndsWith("\xE2\x80\xA6"));
}

// An Api with every resource, tokens and an audit log.
class RolesTest : public ::testing::Test {
 protected:
  RolesTest() {
    services_.cameras = &cameras_;
    services_.calibrations = &calibrations_;
    services_.tracks = &tracks_;
    services_.live = &live_;
    services_.site = &site_;
    ApiOptions options = ApiOptions::WithTokens(kBoth);
    options.audit = &audit_;
    options.clock = [this] { return ++now_ms_; };
    api_ = std::make_unique<Api>(services_, std::move(options));
  }

  Response Call(const std::string& method, const std::string& target, const std::string& token,
                const std::string& body = "") {
    Request r = WithBearer(target, token, method);
    r.client = "192.0.2.7";
    if (!body.empty()) {
      r.body = body;
      r.headers.emplace_back("Content-Type", "application/json");
    }
    return api_->Handle(r);
  }

  testing::MemoryCameraRepository cameras_;
  testing::MemoryCalibrationRepository calibrations_{&cameras_};
  testing::MemoryTrackRepository tracks_;
  testing::FakeLiveView live_;
  testing::MemorySiteRepository site_;
  testing::MemoryAuditLog audit_;
  ApiServices services_;
  std::int64_t now_ms_ = 1'700'000'000'000;
  std::unique_ptr<Api> api_;
};

// Every operation of the OpenAPI document, with each caller: no token and a wrong one get 401
// everywhere but /healthz and /readyz; the viewer's gets 403 exactly where the document says the
// operator's is needed; the operator's is never refused. The answers past the check (404 for a
// camera that is not there, 400 for an empty body) are the resources' own.
TEST_F(RolesTest, EveryDocumentedOperationAgainstEveryRole) {
  const nlohmann::json& doc = OpenApiDocument();
  int operations = 0;
  for (const auto& [path, item] : doc["paths"].items()) {
    for (const auto& [method, op] : item.items()) {
      if (!op.is_object() || !op.contains("x-role")) continue;
      ++operations;
      std::string target = path;
      for (const char* param : {"{id}", "{version}"}) {
        if (std::size_t at = target.find(param); at != std::string::npos) {
          target.replace(at, std::string_view(param).size(), "1");
        }
      }
      std::string upper = method;
      for (char& c : upper) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
      const std::string role = op["x-role"];
      const std::string where = upper + " " + target;
      const bool open = role == "open";
      for (const char* token : {"", "wrong-token"}) {
        EXPECT_EQ(Call(upper, target, token).status == 401, !open) << where << " token=" << token;
      }
      const int as_viewer = Call(upper, target, kBoth.viewer_token).status;
      EXPECT_NE(as_viewer, 401) << where;
      EXPECT_EQ(as_viewer == 403, role == "operator") << where << " got " << as_viewer;
      const int as_operator = Call(upper, target, kBoth.operator_token).status;
      EXPECT_NE(as_operator, 401) << where;
      EXPECT_NE(as_operator, 403) << where;
    }
  }
  EXPECT_GT(operations, 20);
}

// Without a token a caller learns nothing of the routes: an unknown path is 401 as a known one.
TEST_F(RolesTest, UnknownPathsAreRefusedBeforeTheyAreLookedUp) {
  EXPECT_EQ(Call("GET", "/api/v1/nothing-here", "").status, 401);
  EXPECT_EQ(Call("DELETE", "/api/v1/cameras/1/x", "wrong").status, 401);
  EXPECT_EQ(Call("GET", "/api/v1/nothing-here", kBoth.viewer_token).status, 404);
  EXPECT_EQ(Call("PUT", "/api/v1/cameras", kBoth.viewer_token).status, 405);
  EXPECT_EQ(Call("GET", "/healthz/x", "").status, 401);
}

TEST_F(RolesTest, EveryMutatingRequestIsAudited) {
  ASSERT_EQ(Call("POST", "/api/v1/cameras", kBoth.operator_token,
                 R"({"name":"gate","url":"rtsp://admin:s3cret@10.0.0.5/x"})")
                .status,
            201);
  EXPECT_EQ(Call("DELETE", "/api/v1/cameras/1", kBoth.viewer_token).status, 403);
  EXPECT_EQ(Call("POST", "/api/v1/cameras", "", R"({"name":"x"})").status, 401);
  EXPECT_EQ(Call("POST", "/api/v1/cameras?token=op-token-1", kBoth.operator_token, "{").status,
            400);
  EXPECT_EQ(Call("GET", "/api/v1/cameras", kBoth.viewer_token).status, 200);  // a read: not kept
  const std::vector<AuditEntry> kept = audit_.entries();
  ASSERT_EQ(kept.size(), 4u);
  EXPECT_EQ(kept[0].role, "operator");
  EXPECT_EQ(kept[0].client, "192.0.2.7");
  EXPECT_EQ(kept[0].method, "POST");
  EXPECT_EQ(kept[0].target, "/api/v1/cameras");
  EXPECT_EQ(kept[0].status, 201);
  EXPECT_EQ(kept[0].detail, "");
  EXPECT_THAT(kept[0].summary, HasSubstr("admin:***@10.0.0.5"));
  EXPECT_THAT(kept[0].summary, Not(HasSubstr("s3cret")));
  EXPECT_EQ(kept[1].role, "viewer");
  EXPECT_EQ(kept[1].status, 403);
  EXPECT_THAT(kept[1].detail, HasSubstr("operator's token"));
  EXPECT_EQ(kept[2].role, "none");
  EXPECT_EQ(kept[2].status, 401);
  EXPECT_EQ(kept[3].target, "/api/v1/cameras?token=redacted");
  EXPECT_THAT(kept[3].detail, HasSubstr("not valid JSON"));
  EXPECT_LT(kept[0].t_ms, kept[3].t_ms);

  // The log, read back by the operator only, a page at a time.
  EXPECT_EQ(Call("GET", "/api/v1/audit", kBoth.viewer_token).status, 403);
  Response page = Call("GET", "/api/v1/audit?limit=3", kBoth.operator_token);
  ASSERT_EQ(page.status, 200) << page.body;
  nlohmann::json first = nlohmann::json::parse(page.body);
  ASSERT_EQ(first["entries"].size(), 3u);
  EXPECT_EQ(first["entries"][0]["role"], "operator");
  EXPECT_EQ(first["entries"][1]["status"], 403);
  ASSERT_TRUE(first["next_cursor"].is_string());
  EXPECT_THAT(page.headers,
              ::testing::Contains(::testing::Pair(
                  "Link", HasSubstr("cursor=" + first["next_cursor"].get<std::string>()))));
  nlohmann::json rest = nlohmann::json::parse(
      Call("GET", "/api/v1/audit?limit=3&cursor=" + first["next_cursor"].get<std::string>(),
           kBoth.operator_token)
          .body);
  ASSERT_EQ(rest["entries"].size(), 1u);
  EXPECT_TRUE(rest["next_cursor"].is_null());
  // The window: only the first entry's time.
  nlohmann::json window =
      nlohmann::json::parse(Call("GET",
                                 "/api/v1/audit?from=" + std::to_string(kept[0].t_ms) +
                                     "&to=" + std::to_string(kept[0].t_ms),
                                 kBoth.operator_token)
                                .body);
  EXPECT_EQ(window["entries"].size(), 1u);
  EXPECT_EQ(Call("GET", "/api/v1/audit?limit=0", kBoth.operator_token).status, 400);
  EXPECT_EQ(Call("GET", "/api/v1/audit?cursor=abc", kBoth.operator_token).status, 400);
  EXPECT_EQ(Call("GET", "/api/v1/audit?form=1", kBoth.operator_token).status, 400);
}

TEST_F(RolesTest, AFailedAppendIsToldAndTheAnswerStands) {
  std::vector<std::string> told;
  ApiOptions options = ApiOptions::WithTokens(kBoth);
  options.audit = &audit_;
  options.on_audit_failure = [&told](const engine::Status& s) { told.push_back(s.message()); };
  Api api(services_, std::move(options));
  audit_.FailWith(engine::Unavailable("disk full"));
  Request r = WithBearer("/api/v1/cameras", kBoth.operator_token, "POST");
  r.body = R"({"name":"gate","url":"sim://demo"})";
  r.headers.emplace_back("Content-Type", "application/json");
  EXPECT_EQ(api.Handle(r).status, 201);
  EXPECT_EQ(told, std::vector<std::string>{"disk full"});
}

TEST_F(RolesTest, TheSessionSaysTheRole) {
  nlohmann::json viewer =
      nlohmann::json::parse(Call("GET", "/api/v1/session", kBoth.viewer_token).body);
  EXPECT_EQ(viewer["role"], "viewer");
  EXPECT_EQ(viewer["token_required"], true);
  EXPECT_EQ(viewer["map_tiles"], std::string(kDefaultMapTiles));
  EXPECT_EQ(
      nlohmann::json::parse(Call("GET", "/api/v1/session", kBoth.operator_token).body)["role"],
      "operator");
  EXPECT_EQ(Call("GET", "/api/v1/session", "").status, 401);
  testing::MemoryCameraRepository cameras;
  Api open(&cameras, nullptr, ApiOptions{});
  nlohmann::json anyone =
      nlohmann::json::parse(open.Handle(WithBearer("/api/v1/session", "")).body);
  EXPECT_EQ(anyone["role"], "operator");
  EXPECT_EQ(anyone["token_required"], false);
}

}  // namespace
}  // namespace campos::api
