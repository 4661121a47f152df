// The door of the camera resource: a url whose source the checker refuses is 400 naming /url, at
// POST and at PATCH, and nothing is stored; the checker is asked only about a url that comes in.
// A fake checker stands for the server's (tests/server/ingest/source_check_test.cpp tests it).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "api/api.hpp"
#include "engine/thread_annotations.hpp"
#include "tests/support/memory_camera_repository.hpp"

namespace campos::api {
namespace {

using nlohmann::json;

// Refuses the urls it is told to, with the words it is given; remembers what it was asked.
class FakeSourceChecker final : public CameraSourceChecker {
 public:
  void Refuse(std::string url, std::string why) {
    MutexLock lock(&mutex_);
    refused_[std::move(url)] = std::move(why);
  }
  std::vector<std::string> asked() const {
    MutexLock lock(&mutex_);
    return asked_;
  }
  engine::Status Check(const std::string& url) const override {
    MutexLock lock(&mutex_);
    asked_.push_back(url);
    auto it = refused_.find(url);
    if (it == refused_.end()) return engine::Status::Ok();
    return engine::NotFound(it->second);
  }

 private:
  mutable Mutex mutex_;
  std::map<std::string, std::string> refused_ GUARDED_BY(mutex_);
  mutable std::vector<std::string> asked_ GUARDED_BY(mutex_);
};

class CameraDoorTest : public ::testing::Test {
 protected:
  CameraDoorTest() {
    ApiServices services;
    services.cameras = &cameras_;
    services.sources = &checker_;
    api_ = std::make_unique<Api>(services, ApiOptions{});
    checker_.Refuse("file:///nonexistent.mp4", "file '/nonexistent.mp4' does not exist");
    checker_.Refuse("sim://demo?camera=cam9",
                    "no camera 'cam9' in the scene 'demo' (cameras: cam1, cam2, cam3, cam4)");
  }

  Response Call(std::string method, std::string target, std::string body) {
    Request r;
    r.method = std::move(method);
    r.target = std::move(target);
    r.body = std::move(body);
    r.headers.emplace_back("content-type", "application/json");
    return api_->Handle(r);
  }

  std::size_t Stored() { return cameras_.List()->size(); }

  // POSTs the camera "gate" on sim://demo?camera=cam1; its path, or "" when refused.
  std::string CreateGate() {
    Response created =
        Call("POST", "/api/v1/cameras", R"({"name":"gate","url":"sim://demo?camera=cam1"})");
    EXPECT_EQ(created.status, 201) << created.body;
    if (created.status != 201) return "";
    return "/api/v1/cameras/" + std::to_string(json::parse(created.body)["id"].get<int>());
  }

  testing::MemoryCameraRepository cameras_;
  FakeSourceChecker checker_;
  std::unique_ptr<Api> api_;
};

void ExpectRefusedUrl(const Response& r, const std::string& detail) {
  EXPECT_EQ(r.status, 400) << r.body;
  EXPECT_EQ(r.content_type, "application/problem+json");
  json j = json::parse(r.body);
  EXPECT_EQ(j["type"], "urn:campos:problem:invalid-field");
  EXPECT_EQ(j["field"], "/url");
  EXPECT_EQ(j["detail"], "url " + detail);
  ASSERT_EQ(j["errors"].size(), 1u);
  EXPECT_EQ(j["errors"][0]["field"], "/url");
  EXPECT_EQ(j["errors"][0]["detail"], "url " + detail);
}

TEST_F(CameraDoorTest, PostOfASourceThatIsNotThereIs400AndStoresNothing) {
  ExpectRefusedUrl(
      Call("POST", "/api/v1/cameras", R"({"name":"gone","url":"file:///nonexistent.mp4"})"),
      "file '/nonexistent.mp4' does not exist");
  ExpectRefusedUrl(
      Call("POST", "/api/v1/cameras", R"({"name":"c9","url":"sim://demo?camera=cam9"})"),
      "no camera 'cam9' in the scene 'demo' (cameras: cam1, cam2, cam3, cam4)");
  EXPECT_EQ(Stored(), 0u);
  EXPECT_EQ(
      Call("POST", "/api/v1/cameras", R"({"name":"c1","url":"sim://demo?camera=cam1"})").status,
      201);
  EXPECT_EQ(Stored(), 1u);
}

TEST_F(CameraDoorTest, TheFormIsCheckedFirstAndTheSourceOnlyWhenTheFormIsRight) {
  Response r = Call("POST", "/api/v1/cameras", R"({"name":"","url":"file:///nonexistent.mp4"})");
  EXPECT_EQ(r.status, 400);
  EXPECT_EQ(json::parse(r.body)["field"], "/name");
  EXPECT_TRUE(checker_.asked().empty());
}

TEST_F(CameraDoorTest, PatchOfASourceThatIsNotThereIs400AndChangesNothing) {
  const std::string item = CreateGate();
  ASSERT_FALSE(item.empty());
  json before = json::parse(Call("GET", item, "").body);
  ExpectRefusedUrl(Call("PATCH", item, R"({"url":"sim://demo?camera=cam9","name":"renamed"})"),
                   "no camera 'cam9' in the scene 'demo' (cameras: cam1, cam2, cam3, cam4)");
  ExpectRefusedUrl(Call("PATCH", item, R"({"url":"file:///nonexistent.mp4"})"),
                   "file '/nonexistent.mp4' does not exist");
  EXPECT_EQ(json::parse(Call("GET", item, "").body), before);
  EXPECT_EQ(Call("PATCH", item, R"({"url":"sim://demo?camera=cam2"})").status, 200);
}

// The url's options are read by the parser ingest opens the source with (api/source_url.hpp): a
// camera that could never start is refused at the door, before its source is asked about.
TEST_F(CameraDoorTest, AUrlWhoseOptionsAreWrongIs400AndStoresNothing) {
  ExpectRefusedUrl(
      Call("POST", "/api/v1/cameras", R"({"name":"clip","url":"file:clip.mp4?pace=bogus"})"),
      "option pace must be realtime or fast, not 'bogus'");
  ExpectRefusedUrl(Call("POST", "/api/v1/cameras",
                        R"({"name":"seq","url":"frames/%06d.jpg?fps=10&loop=1&speed=2"})"),
                   "unknown option 'speed' for a image sequence source (known: fps, loop)");
  ExpectRefusedUrl(
      Call("POST", "/api/v1/cameras", R"({"name":"sim","url":"sim://demo?cameras=0"})"),
      "option cameras must be a whole number from 1 to 64, not '0'");
  EXPECT_EQ(Stored(), 0u);
  EXPECT_TRUE(checker_.asked().empty());
  const std::string item = CreateGate();
  ASSERT_FALSE(item.empty());
  json before = json::parse(Call("GET", item, "").body);
  ExpectRefusedUrl(Call("PATCH", item, R"({"url":"/dev/video0?width=wide"})"),
                   "option width must be a whole number from 1 to 16384, not 'wide'");
  EXPECT_EQ(json::parse(Call("GET", item, "").body), before);
  EXPECT_EQ(checker_.asked(), std::vector<std::string>{"sim://demo?camera=cam1"});  // the POST's
  // Network sources keep their query as the camera's own: nothing in it is an option of ours.
  EXPECT_EQ(Call("PATCH", item, R"({"url":"rtsp://10.0.0.7/s?pace=bogus"})").status, 200);
}

TEST_F(CameraDoorTest, OnlyAUrlThatComesInIsChecked) {
  const std::string item = CreateGate();
  ASSERT_FALSE(item.empty());
  // The camera's source goes away: it can still be renamed, with its url sent again unchanged
  // (as the edit form sends every field), or without.
  checker_.Refuse("sim://demo?camera=cam1", "gone");
  EXPECT_EQ(Call("PATCH", item, R"({"name":"gate2"})").status, 200);
  EXPECT_EQ(Call("PATCH", item, R"({"name":"gate3","url":"sim://demo?camera=cam1"})").status, 200);
  EXPECT_EQ(checker_.asked(), std::vector<std::string>{"sim://demo?camera=cam1"});  // the POST's
  // A PATCH of a camera that does not exist is 404, whatever its url.
  EXPECT_EQ(Call("PATCH", "/api/v1/cameras/999", R"({"url":"file:///nonexistent.mp4"})").status,
            404);
}

}  // namespace
}  // namespace campos::api
