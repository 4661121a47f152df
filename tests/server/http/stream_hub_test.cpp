// The live stream: the hub's queue policy on its own (coalescing, drops, the slow-client close),
// then a real in-process HttpServer on port 0 with real WebSocket clients: delivery, filters from
// the query and from subscribe messages, the token, a slow client beside a fast one, shutdown.
#include "server/http/stream_hub.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <atomic>
#include <nlohmann/json.hpp>
#include <thread>

#include "server/http/http_server.hpp"
#include "server/log.hpp"
#include "tests/server/http/loopback_server.hpp"
#include "tests/support/wait_for.hpp"
#include "tests/support/ws_client.hpp"

namespace campos::server {
namespace {

using nlohmann::json;
using std::chrono::milliseconds;
using std::chrono::seconds;
using ::testing::ElementsAre;
using ::testing::HasSubstr;
using testing::WsClient;
using testing::WsClientOptions;

constexpr milliseconds kDeadline{20000};  // generous: the machine is shared

api::StreamTarget Target(long id, double x, double y, std::vector<std::int64_t> cameras) {
  api::StreamTarget t;
  t.id = id;
  t.x_m = x;
  t.y_m = y;
  t.height_m = 1.7;
  t.cameras = std::move(cameras);
  return t;
}

api::PositionsMessage Positions(std::int64_t seq, std::vector<api::StreamTarget> targets = {}) {
  api::PositionsMessage m;
  m.time_ms = 1760000000000 + seq;
  m.latest_capture_ms = seq;  // the tests number their frames here
  m.targets = std::move(targets);
  return m;
}

api::PositionsMessage ThreeTargets(std::int64_t seq) {
  return Positions(seq, {Target(1, 1, 1, {1}), Target(2, 8, 4, {2, 3}), Target(3, 20, 1, {3})});
}

std::vector<long> Ids(const json& positions) {
  std::vector<long> ids;
  for (const json& t : positions["targets"]) ids.push_back(t["id"].get<long>());
  return ids;
}

using ::campos::testing::WaitFor;

// ---- The hub alone, with the transport played by the test ----

struct FakeTransport {
  std::atomic<int> wakes{0};
  std::shared_ptr<StreamClient> client;

  std::vector<std::string> Drain() {
    std::vector<std::string> texts;
    while (auto item = client->Next()) {
      if (item->close) break;
      texts.push_back(*item->text);
      client->Sent();
    }
    return texts;
  }
};

TEST(StreamHubTest, PositionsCoalesceWhileOtherMessagesQueue) {
  StreamHub hub;
  FakeTransport t;
  t.client = hub.Connect({}, [&t] { ++t.wakes; });
  hub.PublishPositions(Positions(1));
  hub.PublishCamera(api::CameraMessage{1, 4, "door", "streaming", ""});
  hub.PublishPositions(Positions(2));
  hub.PublishPositions(Positions(3));
  hub.PublishTrackEnd(api::TrackEndMessage{2, 9, 1, {}});
  EXPECT_EQ(hub.Stats().messages_queued, 3u);
  EXPECT_EQ(hub.Stats().positions_coalesced, 2);

  std::vector<std::string> texts = t.Drain();
  ASSERT_EQ(texts.size(), 3u);
  EXPECT_EQ(json::parse(texts[0])["type"], "camera");
  EXPECT_EQ(json::parse(texts[1])["latest_capture"], 3);  // the newest positions only
  EXPECT_EQ(json::parse(texts[2])["type"], "track_end");
  EXPECT_EQ(hub.Stats().messages_sent, 3);
  EXPECT_EQ(hub.Stats().messages_queued, 0u);

  // Idle now: the next message wakes the transport once.
  int before = t.wakes.load();
  hub.PublishPositions(Positions(4));
  hub.PublishPositions(Positions(5));
  EXPECT_EQ(t.wakes.load(), before + 1);
  t.client->Detach();
  EXPECT_EQ(hub.Stats().clients, 0u);
}

TEST(StreamHubTest, AFullQueueDropsTheOldestAndCountsIt) {
  StreamHubOptions options;
  options.max_queue_messages = 4;
  StreamHub hub(options);
  FakeTransport t;
  t.client = hub.Connect({}, [] {});
  for (int i = 1; i <= 10; ++i) hub.PublishTrackEnd(api::TrackEndMessage{i, i, 0, {}});
  EXPECT_EQ(hub.Stats().messages_dropped, 6);
  std::vector<std::string> texts = t.Drain();
  ASSERT_EQ(texts.size(), 4u);
  EXPECT_EQ(json::parse(texts.front())["id"], 7);  // the newest four are kept
  EXPECT_EQ(json::parse(texts.back())["id"], 10);
  t.client->Detach();
}

TEST(StreamHubTest, ACameraFilterAppliesToTrackEnds) {
  StreamHub hub;
  api::StreamFilter only_two;
  only_two.cameras = std::vector<std::int64_t>{2};
  FakeTransport all, two;
  all.client = hub.Connect({}, [] {});
  two.client = hub.Connect(only_two, [] {});
  hub.PublishTrackEnd(api::TrackEndMessage{1, 5, 0, {1, 3}});  // never seen by camera 2
  hub.PublishTrackEnd(api::TrackEndMessage{2, 6, 0, {1, 2}});
  hub.PublishTrackEnd(api::TrackEndMessage{3, 7, 0, {}});  // no camera known: filtered out
  std::vector<std::string> to_all = all.Drain();
  std::vector<std::string> to_two = two.Drain();
  ASSERT_EQ(to_all.size(), 3u);
  ASSERT_EQ(to_two.size(), 1u);
  EXPECT_EQ(json::parse(to_two[0])["id"], 6);
  EXPECT_EQ(json::parse(to_two[0])["cameras"], json::parse("[1, 2]"));
  all.client->Detach();
  two.client->Detach();
}

TEST(StreamHubTest, WelcomeComesFirstAndFiltersApply) {
  StreamHub hub;
  hub.SetWelcome([] { return std::vector<std::string>{"{\"type\":\"camera\",\"camera\":1}"}; });
  api::StreamFilter only3;
  only3.cameras = std::vector<std::int64_t>{3};
  FakeTransport t;
  t.client = hub.Connect(only3, [] {});
  hub.PublishCamera(api::CameraMessage{1, 1, "a", "streaming", ""});  // not camera 3: not sent
  hub.PublishPositions(ThreeTargets(1));
  std::vector<std::string> texts = t.Drain();
  ASSERT_EQ(texts.size(), 2u);
  EXPECT_EQ(texts[0], "{\"type\":\"camera\",\"camera\":1}");
  EXPECT_THAT(Ids(json::parse(texts[1])), ElementsAre(2, 3));

  t.client->Receive(R"({"type":"subscribe","bbox":[0,0,10,5]})");
  hub.PublishPositions(ThreeTargets(2));
  texts = t.Drain();
  ASSERT_EQ(texts.size(), 2u);
  EXPECT_EQ(json::parse(texts[0])["type"], "subscribed");
  EXPECT_THAT(Ids(json::parse(texts[1])), ElementsAre(1, 2));

  t.client->Receive(R"({"type":"subscribe","bbox":[0,0]})");
  texts = t.Drain();
  ASSERT_EQ(texts.size(), 1u);
  EXPECT_EQ(json::parse(texts[0])["type"], "error");
  EXPECT_THAT(json::parse(texts[0])["message"].get<std::string>(), HasSubstr("bbox"));
  EXPECT_EQ(t.client->filter().bbox, (std::array<double, 4>{0, 0, 10, 5}));  // unchanged
  t.client->Detach();
}

TEST(StreamHubTest, AClientWhoseWriteNeverFinishesIsClosedAsTooSlow) {
  StreamHubOptions options;
  options.slow_client_timeout_s = 0.05;
  StreamHub hub(options);
  FakeTransport slow;
  FakeTransport fast;
  slow.client = hub.Connect({}, [] {});
  fast.client = hub.Connect({}, [] {});
  hub.PublishPositions(Positions(0));
  ASSERT_TRUE(slow.client->Next().has_value());  // "writing", and never Sent()
  std::optional<StreamClose> close;
  long seq = 0;
  ASSERT_TRUE(WaitFor([&] {
    hub.PublishPositions(Positions(++seq));
    EXPECT_EQ(fast.Drain().size(), 1u);  // the fast client gets every frame meanwhile
    close = slow.client->TakeClose();
    return close.has_value();
  }));
  EXPECT_EQ(close->code, 1008);
  EXPECT_EQ(close->reason, "too slow");
  StreamHubStats stats = hub.Stats();
  EXPECT_EQ(stats.slow_clients_disconnected, 1);
  EXPECT_EQ(stats.clients, 1u);
  EXPECT_GE(stats.positions_coalesced, 1);
  slow.client->Detach();
  fast.client->Detach();
}

TEST(StreamHubTest, OptionsAreChecked) {
  std::string error;
  EXPECT_TRUE(StreamHubOptions{}.IsValid(&error));
  StreamHubOptions bad;
  bad.slow_client_timeout_s = 0;
  EXPECT_FALSE(bad.IsValid(&error));
  EXPECT_THAT(error, HasSubstr("slow_client_timeout_s"));
  bad = {};
  bad.max_queue_messages = 1;
  EXPECT_FALSE(bad.IsValid(&error));
}

// ---- Through the real transport ----

class StreamServerTest : public ::testing::Test {
 protected:
  void Start(StreamHubOptions hub_options = {}, std::string token = "") {
    hub_ = std::make_unique<StreamHub>(hub_options);
    HttpServerOptions options;
    options.stream_hub = hub_.get();
    if (!token.empty()) {
      options.tokens = std::make_shared<const api::TokenStore>(api::Tokens{std::move(token), ""});
    }
    engine::Status started = server_.Start(
        options,
        [](const api::Request&) {
          api::Response r;
          r.status = 404;
          return r;
        },
        &logger_);
    ASSERT_TRUE(started.ok()) << started.message();
  }

  void TearDown() override {
    if (server_.running()) {
      EXPECT_TRUE(server_.Stop());
    }
  }

  std::unique_ptr<WsClient> Connect(const std::string& query = "", WsClientOptions options = {}) {
    std::int64_t before = hub_->Stats().clients_total;
    auto client = std::make_unique<WsClient>(server_->port(), "/api/v1/stream" + query, options);
    if (client->connected()) {
      // Registered with the hub once the handshake is done on the server's side.
      EXPECT_TRUE(WaitFor([&] { return hub_->Stats().clients_total > before; }));
    }
    return client;
  }

  // The next message of that type, skipping others; null on timeout or close.
  static json ReadType(WsClient& client, const std::string& type) {
    auto end = std::chrono::steady_clock::now() + kDeadline;
    while (std::chrono::steady_clock::now() < end) {
      std::optional<std::string> text = client.Read(kDeadline);
      if (!text) return nullptr;
      json j = json::parse(*text);
      if (j["type"] == type) return j;
    }
    return nullptr;
  }

  Logger logger_{LogLevel::kWarn};
  std::unique_ptr<StreamHub> hub_;
  LoopbackServer server_;
};

TEST_F(StreamServerTest, ClientsReceivePublishedMessages) {
  Start();
  hub_->SetWelcome([] {
    return std::vector<std::string>{api::ToJson(api::CameraMessage{1, 1, "a", "streaming", ""})};
  });
  auto a = Connect();
  auto b = Connect();
  ASSERT_TRUE(a->connected()) << a->error();
  ASSERT_TRUE(b->connected()) << b->error();
  for (WsClient* c : {a.get(), b.get()}) {
    json welcome = ReadType(*c, "camera");
    ASSERT_FALSE(welcome.is_null());
    EXPECT_EQ(welcome["state"], "streaming");
  }
  hub_->PublishPositions(ThreeTargets(1));
  hub_->PublishTrackEnd(api::TrackEndMessage{5, 2, 1, {}});
  for (WsClient* c : {a.get(), b.get()}) {
    json positions = ReadType(*c, "positions");
    ASSERT_FALSE(positions.is_null());
    EXPECT_THAT(Ids(positions), ElementsAre(1, 2, 3));
    EXPECT_EQ(positions["targets"][1]["cameras"], json::array({2, 3}));
    json end = ReadType(*c, "track_end");
    ASSERT_FALSE(end.is_null());
    EXPECT_EQ(end["id"], 2);
  }
  EXPECT_EQ(hub_->Stats().clients, 2u);
  a->Close();
  EXPECT_TRUE(WaitFor([&] { return hub_->Stats().clients == 1; }));
}

TEST_F(StreamServerTest, QueryFiltersByCameraAndRegion) {
  Start();
  auto by_camera = Connect("?camera=3");
  auto by_box = Connect("?bbox=0,0,10,5");
  ASSERT_TRUE(by_camera->connected()) << by_camera->error();
  ASSERT_TRUE(by_box->connected()) << by_box->error();
  hub_->PublishCamera(api::CameraMessage{1, 1, "one", "stalled", "no frame for 5 s"});
  hub_->PublishCamera(api::CameraMessage{2, 3, "three", "streaming", ""});
  hub_->PublishPositions(ThreeTargets(1));

  json camera = ReadType(*by_camera, "camera");
  ASSERT_FALSE(camera.is_null());
  EXPECT_EQ(camera["camera"], 3);  // camera 1's message was not for it
  json p1 = ReadType(*by_camera, "positions");
  ASSERT_FALSE(p1.is_null());
  EXPECT_THAT(Ids(p1), ElementsAre(2, 3));

  json first = ReadType(*by_box, "camera");
  EXPECT_EQ(first["camera"], 1);
  json p2 = ReadType(*by_box, "positions");
  ASSERT_FALSE(p2.is_null());
  EXPECT_THAT(Ids(p2), ElementsAre(1, 2));
}

TEST_F(StreamServerTest, SubscribeMessageChangesTheFilter) {
  Start();
  auto c = Connect();
  ASSERT_TRUE(c->connected()) << c->error();
  ASSERT_TRUE(c->Send(R"({"type":"subscribe","cameras":[1],"bbox":null})"));
  json ack = ReadType(*c, "subscribed");
  ASSERT_FALSE(ack.is_null());
  EXPECT_EQ(ack["cameras"], json::array({1}));
  hub_->PublishPositions(ThreeTargets(1));
  EXPECT_THAT(Ids(ReadType(*c, "positions")), ElementsAre(1));

  // A bad one is answered in words and the connection (and old filter) stays.
  ASSERT_TRUE(c->Send(R"({"type":"subscribe","cameras":"all"})"));
  json error = ReadType(*c, "error");
  ASSERT_FALSE(error.is_null());
  EXPECT_THAT(error["message"].get<std::string>(), HasSubstr("cameras"));
  hub_->PublishPositions(ThreeTargets(2));
  json p = ReadType(*c, "positions");
  EXPECT_EQ(p["latest_capture"], 2);
  EXPECT_THAT(Ids(p), ElementsAre(1));

  ASSERT_TRUE(c->Send(R"({"type":"subscribe","bbox":[5,0,30,5]})"));
  ASSERT_FALSE(ReadType(*c, "subscribed").is_null());
  hub_->PublishPositions(ThreeTargets(3));
  EXPECT_THAT(Ids(ReadType(*c, "positions")), ElementsAre(2, 3));
}

TEST_F(StreamServerTest, AnOversizedClientMessageEndsTheConnection) {
  Start();
  auto c = Connect();
  ASSERT_TRUE(c->connected()) << c->error();
  ASSERT_TRUE(c->Send(std::string(api::kMaxStreamClientMessageBytes + 1, ' ')));
  ASSERT_TRUE(c->WaitClosed(kDeadline));
  EXPECT_EQ(c->close_code(), 1009);
  EXPECT_TRUE(WaitFor([&] { return hub_->Stats().clients == 0; }));
}

TEST_F(StreamServerTest, TokenIsRequiredBeforeTheUpgrade) {
  Start({}, "s3cret");
  auto anonymous = Connect();
  EXPECT_FALSE(anonymous->connected());
  EXPECT_EQ(anonymous->status(), 401);
  EXPECT_THAT(anonymous->body(), HasSubstr("token"));
  auto wrong = Connect("?token=nope");
  EXPECT_EQ(wrong->status(), 401);

  auto by_query = Connect("?token=s3cret&camera=2");
  ASSERT_TRUE(by_query->connected()) << by_query->error();
  WsClientOptions with_header;
  with_header.headers = {{"Authorization", "Bearer s3cret"}};
  auto by_header = Connect("", with_header);
  ASSERT_TRUE(by_header->connected()) << by_header->error();
  hub_->PublishPositions(ThreeTargets(1));
  EXPECT_THAT(Ids(ReadType(*by_query, "positions")), ElementsAre(2));
  EXPECT_THAT(Ids(ReadType(*by_header, "positions")), ElementsAre(1, 2, 3));
  EXPECT_EQ(hub_->Stats().clients, 2u);
}

TEST_F(StreamServerTest, BadQueryIsRefusedWith400) {
  Start();
  auto c = Connect("?bbox=1,2,3");
  EXPECT_FALSE(c->connected());
  EXPECT_EQ(c->status(), 400);
  EXPECT_THAT(c->body(), HasSubstr("'bbox'"));
  EXPECT_EQ(hub_->Stats().clients_total, 0);
}

// A client that stops reading (a small receive buffer, so the server's writes back up) never
// delays a fast one, gets coalesced positions, and is finally closed with its reason.
TEST_F(StreamServerTest, ASlowClientDoesNotDelayAFastOne) {
  StreamHubOptions options;
  options.slow_client_timeout_s = 0.5;
  options.close_timeout_s = 60;  // the close frame waits for the slow client to read again
  Start(options);
  WsClientOptions small;
  small.receive_buffer_bytes = 4096;
  auto slow = Connect("", small);
  auto fast = Connect();
  ASSERT_TRUE(slow->connected()) << slow->error();
  ASSERT_TRUE(fast->connected()) << fast->error();

  std::vector<api::StreamTarget> many;  // about 100 kB of JSON per frame
  for (long i = 0; i < 1000; ++i) many.push_back(Target(i, 0.001 * i, 2.5, {1, 2}));
  long seq = 0;
  while (hub_->Stats().slow_clients_disconnected == 0 && seq < 5000) {
    hub_->PublishPositions(Positions(++seq, many));
    json p = ReadType(*fast, "positions");
    ASSERT_FALSE(p.is_null()) << "the fast client missed frame " << seq;
    ASSERT_EQ(p["latest_capture"], seq);  // every frame, none coalesced away
  }
  StreamHubStats stats = hub_->Stats();
  EXPECT_EQ(stats.slow_clients_disconnected, 1);
  EXPECT_GE(stats.positions_coalesced, 1);
  EXPECT_EQ(stats.clients, 1u);

  // The slow client reads again: what was in flight, then the close with its reason.
  ASSERT_TRUE(slow->WaitClosed(kDeadline));
  EXPECT_EQ(slow->close_code(), 1008);
  EXPECT_EQ(slow->close_reason(), "too slow");

  hub_->PublishPositions(Positions(++seq));
  EXPECT_EQ(ReadType(*fast, "positions")["latest_capture"], seq);
}

TEST_F(StreamServerTest, StopClosesConnectedClientsAndReturns) {
  StreamHubOptions options;
  options.close_timeout_s = 1;  // the client that never reads never answers the close
  Start(options);
  auto a = Connect();
  auto b = Connect("", WsClientOptions{{}, 4096, milliseconds(10000)});  // never reads
  ASSERT_TRUE(a->connected());
  ASSERT_TRUE(b->connected());
  ASSERT_TRUE(server_.Stop());
  ASSERT_TRUE(a->WaitClosed(kDeadline));
  EXPECT_EQ(a->close_code(), 1001) << a->error();
  EXPECT_EQ(hub_->Stats().clients, 0u);
  server_.Reset();
}

TEST_F(StreamServerTest, CloseAllSaysGoingAway) {
  Start();
  auto a = Connect();
  ASSERT_TRUE(a->connected());
  hub_->CloseAll();
  ASSERT_TRUE(a->WaitClosed(kDeadline));
  EXPECT_EQ(a->close_code(), 1001);
  EXPECT_EQ(a->close_reason(), "server shutting down");
}

}  // namespace
}  // namespace campos::server
