// The stream's messages and filters without sockets: JSON shapes, query and subscribe parsing with
// their errors, the pre-upgrade token check, and the plain-GET answer of the stream's route.
#include "api/stream_messages.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <set>

#include "api/api.hpp"
#include "tests/support/memory_camera_repository.hpp"

namespace campos::api {
namespace {

using nlohmann::json;
using ::testing::ElementsAre;
using ::testing::HasSubstr;

StreamTarget Target(long id, double x, double y, std::vector<std::int64_t> cameras) {
  StreamTarget t;
  t.id = id;
  t.x_m = x;
  t.y_m = y;
  t.vx_mps = 0.5;
  t.vy_mps = -0.25;
  t.cov_xx = 0.01;
  t.cov_xy = 0.002;
  t.cov_yy = 0.03;
  t.height_m = 1.71;
  t.cameras = std::move(cameras);
  return t;
}

PositionsMessage ThreeTargets() {
  PositionsMessage m;
  m.time_ms = 1760000000123;
  m.latest_capture_ms = 1760000000080;
  m.targets = {Target(1, 1.0, 1.0, {1}), Target(2, 8.0, 4.0, {2, 3}), Target(3, 20.0, 1.0, {3})};
  return m;
}

std::vector<long> Ids(const json& positions) {
  std::vector<long> ids;
  for (const json& t : positions["targets"]) ids.push_back(t["id"].get<long>());
  return ids;
}

TEST(StreamMessagesTest, PositionsJsonHasEveryFieldRounded) {
  PositionsMessage m;
  m.time_ms = 1760000000123;
  m.latest_capture_ms = 1760000000080;
  StreamTarget t = Target(7, 1.23456, -5.6789, {1, 3});
  t.height_m = std::numeric_limits<double>::quiet_NaN();
  m.targets.push_back(t);
  json j = json::parse(ToJson(m, StreamFilter{}));
  EXPECT_EQ(j["type"], "positions");
  EXPECT_EQ(j["time"].get<std::int64_t>(), 1760000000123);
  EXPECT_TRUE(j["time"].is_number_integer());
  EXPECT_EQ(j["latest_capture"].get<std::int64_t>(), 1760000000080);
  ASSERT_EQ(j["targets"].size(), 1u);
  const json& target = j["targets"][0];
  EXPECT_EQ(target["id"], 7);
  EXPECT_DOUBLE_EQ(target["x"].get<double>(), 1.235);  // millimetres
  EXPECT_DOUBLE_EQ(target["y"].get<double>(), -5.679);
  EXPECT_DOUBLE_EQ(target["vx"].get<double>(), 0.5);
  EXPECT_DOUBLE_EQ(target["vy"].get<double>(), -0.25);
  ASSERT_EQ(target["cov"].size(), 3u);
  EXPECT_DOUBLE_EQ(target["cov"][0].get<double>(), 0.01);
  EXPECT_DOUBLE_EQ(target["cov"][1].get<double>(), 0.002);
  EXPECT_DOUBLE_EQ(target["cov"][2].get<double>(), 0.03);
  EXPECT_TRUE(target["height"].is_null());
  EXPECT_EQ(target["cameras"], json::array({1, 3}));
  EXPECT_EQ(target["class"], "unknown");  // what the motion detector leaves
}

// Each target says its class by name, and a target carries exactly the fields its OpenAPI
// schema lists.
TEST(StreamMessagesTest, TargetsCarryTheirClass) {
  PositionsMessage m = ThreeTargets();
  m.targets[0].cls = engine::ObjectClass::kPerson;
  m.targets[2].cls = engine::ObjectClass::kTruck;
  json j = json::parse(ToJson(m, StreamFilter{}));
  ASSERT_EQ(j["targets"].size(), 3u);
  EXPECT_EQ(j["targets"][0]["class"], "person");
  EXPECT_EQ(j["targets"][1]["class"], "unknown");
  EXPECT_EQ(j["targets"][2]["class"], "truck");
  const auto& schema = OpenApiDocument()["components"]["schemas"]["StreamTarget"];
  std::set<std::string> want, got, required;
  for (const auto& name : schema["required"]) required.insert(name.get<std::string>());
  for (const auto& [k, v] : schema["properties"].items()) want.insert(k);
  for (const auto& [k, v] : j["targets"][0].items()) got.insert(k);
  EXPECT_EQ(got, want);
  EXPECT_EQ(required, want);
}

TEST(StreamMessagesTest, PositionsWithoutTargetsHasAnEmptyArray) {
  PositionsMessage m;
  m.time_ms = 5;
  json j = json::parse(ToJson(m, StreamFilter{}));
  EXPECT_TRUE(j["targets"].is_array());
  EXPECT_TRUE(j["targets"].empty());
  EXPECT_EQ(j["latest_capture"], 0);
}

TEST(StreamMessagesTest, CameraAndTrackEndJson) {
  json camera = json::parse(ToJson(CameraMessage{10, 3, "lobby", "reconnecting", "timed out"}));
  EXPECT_EQ(camera, json::parse(R"({"type":"camera","time":10,"camera":3,"name":"lobby",
                                    "state":"reconnecting","error":"timed out"})"));
  json end = json::parse(ToJson(TrackEndMessage{20, 7, 11, {2, 5}}));
  EXPECT_EQ(end,
            json::parse(R"({"type":"track_end","time":20,"id":7,"start":11,"cameras":[2,5]})"));
  json error = json::parse(ErrorMessageJson(30, "bad \"thing\""));
  EXPECT_EQ(error, json::parse(R"({"type":"error","time":30,"message":"bad \"thing\""})"));
}

TEST(StreamMessagesTest, FilterByCameraAndBbox) {
  PositionsMessage m = ThreeTargets();
  StreamFilter cameras;
  cameras.cameras = std::vector<std::int64_t>{3};
  EXPECT_THAT(Ids(json::parse(ToJson(m, cameras))), ElementsAre(2, 3));

  StreamFilter box;
  box.bbox = std::array<double, 4>{0, 0, 10, 5};
  EXPECT_THAT(Ids(json::parse(ToJson(m, box))), ElementsAre(1, 2));

  StreamFilter both = box;
  both.cameras = std::vector<std::int64_t>{3};
  EXPECT_THAT(Ids(json::parse(ToJson(m, both))), ElementsAre(2));

  StreamFilter edge;
  edge.bbox = std::array<double, 4>{8, 4, 8, 4};  // edges count as inside
  EXPECT_THAT(Ids(json::parse(ToJson(m, edge))), ElementsAre(2));

  EXPECT_TRUE(cameras.PassesCamera(3));
  EXPECT_FALSE(cameras.PassesCamera(1));
  EXPECT_TRUE(box.PassesCamera(1));
}

TEST(StreamMessagesTest, ParsesTheQuery) {
  auto f = ParseStreamQuery("camera=3,1&bbox=0,-1.5,10,5&token=abc&camera=3");
  ASSERT_TRUE(f.ok()) << f.status().message();
  EXPECT_THAT(*f->cameras, ElementsAre(1, 3));
  ASSERT_TRUE(f->bbox.has_value());
  EXPECT_EQ(*f->bbox, (std::array<double, 4>{0, -1.5, 10, 5}));

  auto encoded = ParseStreamQuery("bbox=0%2C0%2C1%2C1");
  ASSERT_TRUE(encoded.ok()) << encoded.status().message();
  EXPECT_EQ(*encoded->bbox, (std::array<double, 4>{0, 0, 1, 1}));

  auto empty = ParseStreamQuery("");
  ASSERT_TRUE(empty.ok());
  EXPECT_TRUE(empty->PassesAll());
}

TEST(StreamMessagesTest, BadQueriesNameTheParameter) {
  struct Case {
    const char* query;
    const char* says;
  };
  for (const Case& c :
       {Case{"camera=", "'camera'"}, Case{"camera=1,x", "'camera'"}, Case{"camera=0", "'camera'"},
        Case{"camera=-2", "'camera'"}, Case{"bbox=1,2,3", "'bbox'"},
        Case{"bbox=0,0,1,nan", "'bbox'"}, Case{"bbox=5,0,1,1", "min <= max"},
        Case{"bbox=0,0,1e999,1", "'bbox'"}, Case{"cameras=1", "unknown query parameter 'cameras'"},
        Case{"camera", "'camera' needs a value"}, Case{"bbox=0%2", "'bbox' needs a value"}}) {
    auto f = ParseStreamQuery(c.query);
    ASSERT_FALSE(f.ok()) << c.query;
    EXPECT_EQ(f.status().code(), engine::StatusCode::kInvalidArgument);
    EXPECT_THAT(f.status().message(), HasSubstr(c.says)) << c.query;
  }
}

TEST(StreamMessagesTest, ParsesSubscribe) {
  auto f = ParseSubscribe(R"({"type":"subscribe","cameras":[2,1,2],"bbox":[0,0,10,5]})");
  ASSERT_TRUE(f.ok()) << f.status().message();
  EXPECT_THAT(*f->cameras, ElementsAre(1, 2));
  EXPECT_EQ(*f->bbox, (std::array<double, 4>{0, 0, 10, 5}));

  auto all = ParseSubscribe(R"({"type":"subscribe","cameras":null,"bbox":null})");
  ASSERT_TRUE(all.ok());
  EXPECT_TRUE(all->PassesAll());
  auto bare = ParseSubscribe(R"({"type":"subscribe"})");
  ASSERT_TRUE(bare.ok());
  EXPECT_TRUE(bare->PassesAll());

  json echoed = json::parse(SubscribedJson(9, *f));
  EXPECT_EQ(echoed, json::parse(R"({"type":"subscribed","time":9,"cameras":[1,2],
                                    "bbox":[0.0,0.0,10.0,5.0]})"));
  EXPECT_EQ(json::parse(SubscribedJson(9, *all)),
            json::parse(R"({"type":"subscribed","time":9,"cameras":null,"bbox":null})"));
}

TEST(StreamMessagesTest, BadSubscribeSaysWhy) {
  struct Case {
    const char* text;
    const char* says;
  };
  for (const Case& c : {Case{"not json", "not valid JSON"}, Case{"[1]", "JSON object"},
                        Case{R"({"cameras":[1]})", "\"type\": \"subscribe\""},
                        Case{R"({"type":"unsubscribe"})", "unknown message type 'unsubscribe'"},
                        Case{R"({"type":"subscribe","cameras":[]})", "\"cameras\""},
                        Case{R"({"type":"subscribe","cameras":[1.5]})", "\"cameras\""},
                        Case{R"({"type":"subscribe","cameras":"1"})", "\"cameras\""},
                        Case{R"({"type":"subscribe","cameras":[0]})", "\"cameras\""},
                        Case{R"({"type":"subscribe","bbox":[0,0,1]})", "\"bbox\""},
                        Case{R"({"type":"subscribe","bbox":[0,0,"1",1]})", "\"bbox\""},
                        Case{R"({"type":"subscribe","bbox":[3,0,1,1]})", "min <= max"},
                        Case{R"({"type":"subscribe","camera":[1]})", "unknown field \"camera\""}}) {
    auto f = ParseSubscribe(c.text);
    ASSERT_FALSE(f.ok()) << c.text;
    EXPECT_THAT(f.status().message(), HasSubstr(c.says)) << c.text;
  }
}

Request Upgrade(std::string target, std::string authorization = "") {
  Request r;
  r.method = "GET";
  r.target = std::move(target);
  r.headers.emplace_back("Upgrade", "websocket");
  if (!authorization.empty()) r.headers.emplace_back("Authorization", authorization);
  return r;
}

TEST(StreamMessagesTest, TokenIsRequiredWhenConfigured) {
  const Tokens kStreamTokens{"s3cret", "v13wer"};
  Response rejection;
  EXPECT_FALSE(AcceptStreamRequest(Upgrade("/api/v1/stream"), kStreamTokens, &rejection));
  EXPECT_EQ(rejection.status, 401);
  EXPECT_THAT(rejection.body, HasSubstr("?token="));

  EXPECT_FALSE(
      AcceptStreamRequest(Upgrade("/api/v1/stream?token=wrong"), kStreamTokens, &rejection));
  EXPECT_EQ(rejection.status, 401);
  EXPECT_THAT(rejection.body, HasSubstr("wrong"));

  EXPECT_FALSE(
      AcceptStreamRequest(Upgrade("/api/v1/stream", "Bearer nope"), kStreamTokens, &rejection));
  EXPECT_EQ(rejection.status, 401);

  auto by_query = AcceptStreamRequest(Upgrade("/api/v1/stream?camera=2&token=s3cret"),
                                      kStreamTokens, &rejection);
  ASSERT_TRUE(by_query.has_value());
  EXPECT_THAT(*by_query->cameras, ElementsAre(2));
  EXPECT_TRUE(
      AcceptStreamRequest(Upgrade("/api/v1/stream", "Bearer s3cret"), kStreamTokens, &rejection)
          .has_value());
  EXPECT_TRUE(AcceptStreamRequest(Upgrade("/api/v1/stream?token=v13wer"), kStreamTokens, &rejection)
                  .has_value());
  EXPECT_TRUE(AcceptStreamRequest(Upgrade("/api/v1/stream"), Tokens{}, &rejection).has_value());
}

TEST(StreamMessagesTest, BadQueryIsA400BeforeTheUpgrade) {
  Response rejection;
  EXPECT_FALSE(AcceptStreamRequest(Upgrade("/api/v1/stream?bbox=1,2"), Tokens{}, &rejection));
  EXPECT_EQ(rejection.status, 400);
  EXPECT_EQ(rejection.content_type, "application/problem+json");
  EXPECT_THAT(json::parse(rejection.body)["detail"].get<std::string>(), HasSubstr("'bbox'"));
}

TEST(StreamMessagesTest, PlainGetOfTheStreamSaysHowToConnect) {
  campos::testing::MemoryCameraRepository cameras;
  Api api(
      &cameras, [] { return engine::Status::Ok(); }, ApiOptions{});
  Request r;
  r.method = "GET";
  r.target = "/api/v1/stream";
  Response response = api.Handle(r);
  EXPECT_EQ(response.status, 400);
  EXPECT_THAT(response.body, HasSubstr("WebSocket"));
}

}  // namespace
}  // namespace campos::api
