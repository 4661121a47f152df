// A camera's credentials through the REST API: the password is write-only. Every answer shows the
// url masked ("rtsp://admin:***@..."), and a PATCH's "***" keeps the stored password, which the
// repository (what the live pipeline opens) still holds.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "api/api.hpp"
#include "api/source_url.hpp"
#include "tests/support/memory_camera_repository.hpp"

namespace campos::api {
namespace {

using nlohmann::json;
using ::testing::HasSubstr;
using ::testing::Not;

constexpr char kSecret[] = "Zq7-secret%40x";  // percent-encoded '@' in the password
constexpr char kStoredUrl[] = "rtsp://admin:Zq7-secret%40x@10.0.0.5:554/stream?ch=1";
constexpr char kMaskedUrl[] = "rtsp://admin:***@10.0.0.5:554/stream?ch=1";

class CameraSecretsTest : public ::testing::Test {
 protected:
  CameraSecretsTest() {
    ApiServices services;
    services.cameras = &cameras_;
    api_ = std::make_unique<Api>(services, ApiOptions{});
  }

  Response Send(std::string method, std::string target, std::string body = "") {
    Request r;
    r.method = std::move(method);
    r.target = std::move(target);
    r.body = std::move(body);
    r.headers.emplace_back("content-type", "application/json");
    return api_->Handle(r);
  }

  // POSTs "lobby" on `url`; its id (0 when refused).
  std::int64_t CreateLobby(const std::string& url) {
    Response created =
        Send("POST", "/api/v1/cameras", json{{"name", "lobby"}, {"url", url}}.dump());
    EXPECT_EQ(created.status, 201) << created.body;
    EXPECT_THAT(created.body, Not(HasSubstr("secret")));
    if (created.status != 201) return 0;
    EXPECT_EQ(json::parse(created.body)["url"], MaskCredentials(url));
    return json::parse(created.body)["id"].get<std::int64_t>();
  }

  // PATCHes the camera's url; the answer's status, with the url it shows in `*shown`.
  int PatchUrl(std::int64_t id, const std::string& url, std::string* shown) {
    Response r = Send("PATCH", "/api/v1/cameras/" + std::to_string(id), json{{"url", url}}.dump());
    EXPECT_THAT(r.body, Not(HasSubstr("secret")));
    if (r.status == 200) *shown = json::parse(r.body)["url"].get<std::string>();
    return r.status;
  }

  std::string StoredUrl(std::int64_t id) {
    auto camera = cameras_.Get(id);
    EXPECT_TRUE(camera.ok());
    return camera.ok() ? camera->url : "";
  }

  testing::MemoryCameraRepository cameras_;
  std::unique_ptr<Api> api_;
};

TEST_F(CameraSecretsTest, PostListAndGetShowTheUrlMaskedAndTheRepositoryKeepsIt) {
  std::int64_t id = CreateLobby(kStoredUrl);
  ASSERT_NE(id, 0);
  Response one = Send("GET", "/api/v1/cameras/" + std::to_string(id));
  ASSERT_EQ(one.status, 200);
  EXPECT_EQ(json::parse(one.body)["url"], kMaskedUrl);
  Response list = Send("GET", "/api/v1/cameras");
  ASSERT_EQ(list.status, 200);
  EXPECT_EQ(json::parse(list.body)["cameras"][0]["url"], kMaskedUrl);
  for (const Response* r : {&one, &list}) {
    EXPECT_THAT(r->body, Not(HasSubstr(kSecret)));
    EXPECT_THAT(r->body, Not(HasSubstr("Zq7")));
  }
  EXPECT_EQ(StoredUrl(id), kStoredUrl);
}

TEST_F(CameraSecretsTest, PatchWithTheMaskedUrlAsGetReturnedItKeepsTheSecret) {
  std::int64_t id = CreateLobby(kStoredUrl);
  ASSERT_NE(id, 0);
  std::string got = json::parse(Send("GET", "/api/v1/cameras/" + std::to_string(id)).body)["url"];
  std::string shown;
  EXPECT_EQ(PatchUrl(id, got, &shown), 200);
  EXPECT_EQ(shown, kMaskedUrl);
  EXPECT_EQ(StoredUrl(id), kStoredUrl);
  // As the edit form sends it: every field, the url unchanged.
  Response form = Send("PATCH", "/api/v1/cameras/" + std::to_string(id),
                       json{{"name", "lobby 2"}, {"url", got}, {"enabled", true}}.dump());
  EXPECT_EQ(form.status, 200) << form.body;
  EXPECT_EQ(StoredUrl(id), kStoredUrl);
}

TEST_F(CameraSecretsTest, PatchChangingOnlyTheHostKeepsUserAndPassword) {
  std::int64_t id = CreateLobby(kStoredUrl);
  ASSERT_NE(id, 0);
  std::string shown;
  EXPECT_EQ(PatchUrl(id, "rtsp://admin:***@10.0.0.9:554/stream?ch=1", &shown), 200);
  EXPECT_EQ(shown, "rtsp://admin:***@10.0.0.9:554/stream?ch=1");
  EXPECT_EQ(StoredUrl(id), "rtsp://admin:Zq7-secret%40x@10.0.0.9:554/stream?ch=1");
  EXPECT_EQ(PatchUrl(id, "rtsp://admin:***@[2001:db8::7]/s", &shown), 200);
  EXPECT_EQ(StoredUrl(id), "rtsp://admin:Zq7-secret%40x@[2001:db8::7]/s");
}

TEST_F(CameraSecretsTest, PatchWithNewUserInfoReplacesIt) {
  std::int64_t id = CreateLobby(kStoredUrl);
  ASSERT_NE(id, 0);
  std::string shown;
  EXPECT_EQ(PatchUrl(id, "rtsp://viewer:0ther@10.0.0.5:554/stream?ch=1", &shown), 200);
  EXPECT_EQ(shown, "rtsp://viewer:***@10.0.0.5:554/stream?ch=1");
  EXPECT_EQ(StoredUrl(id), "rtsp://viewer:0ther@10.0.0.5:554/stream?ch=1");
  EXPECT_EQ(PatchUrl(id, "rtsp://viewer@10.0.0.5/stream", &shown), 200);
  EXPECT_EQ(shown, "rtsp://viewer@10.0.0.5/stream");
  EXPECT_EQ(StoredUrl(id), "rtsp://viewer@10.0.0.5/stream");
}

TEST_F(CameraSecretsTest, PatchWithoutUserInfoRemovesTheCredentials) {
  std::int64_t id = CreateLobby(kStoredUrl);
  ASSERT_NE(id, 0);
  std::string shown;
  EXPECT_EQ(PatchUrl(id, "rtsp://10.0.0.5:554/stream?ch=1", &shown), 200);
  EXPECT_EQ(StoredUrl(id), "rtsp://10.0.0.5:554/stream?ch=1");
  // Nothing is stored any more for "***" to keep: refused, and nothing changes.
  Response r = Send("PATCH", "/api/v1/cameras/" + std::to_string(id),
                    json{{"url", kMaskedUrl}, {"name", "renamed"}}.dump());
  EXPECT_EQ(r.status, 400) << r.body;
  EXPECT_EQ(json::parse(r.body)["field"], "/url");
  EXPECT_THAT(json::parse(r.body)["detail"].get<std::string>(), HasSubstr("this camera has none"));
  EXPECT_EQ(StoredUrl(id), "rtsp://10.0.0.5:554/stream?ch=1");
  EXPECT_EQ(cameras_.Get(id)->name, "lobby");
}

TEST_F(CameraSecretsTest, PostWithStarsForThePasswordIs400AndStoresNothing) {
  Response r = Send("POST", "/api/v1/cameras", json{{"name", "gate"}, {"url", kMaskedUrl}}.dump());
  EXPECT_EQ(r.status, 400) << r.body;
  EXPECT_EQ(r.content_type, "application/problem+json");
  json problem = json::parse(r.body);
  EXPECT_EQ(problem["field"], "/url");
  EXPECT_THAT(problem["detail"].get<std::string>(),
              HasSubstr("stands for the camera's stored password, and a new camera has none"));
  EXPECT_TRUE(cameras_.List()->empty());
}

TEST_F(CameraSecretsTest, ProblemsAboutABadUrlNeverRepeatThePassword) {
  for (const char* url : {"ftp://admin:Zq7-secret@cam/s", "rtsp:/admin:Zq7-secret@cam/s",
                          "rtsp://admin:Zq7/secret@cam/s", "rtsp://admin:Zq7-secret@cam:99999/s"}) {
    Response r = Send("POST", "/api/v1/cameras", json{{"name", "gate"}, {"url", url}}.dump());
    EXPECT_EQ(r.status, 400) << url;
    EXPECT_THAT(r.body, Not(HasSubstr("secret"))) << r.body;
  }
  EXPECT_TRUE(cameras_.List()->empty());
}

}  // namespace
}  // namespace campos::api
