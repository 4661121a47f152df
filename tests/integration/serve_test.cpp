// The real `campos serve` binary on a free loopback port with a temporary SQLite file: every
// endpoint, every error of the error model, restarts, bad bytes on the wire, start-up refusals.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <set>
#include <thread>

#include "tests/support/campos_process.hpp"
#include "tests/support/http_client.hpp"
#include "tests/support/sqlite_query.hpp"
#include "tests/support/temp_dir.hpp"

namespace campos::testing {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

constexpr const char* kCameras = "/api/v1/cameras";

void ExpectProblem(const HttpReply& r, int status, const std::string& slug) {
  EXPECT_EQ(r.status, status) << r.body;
  EXPECT_EQ(r.Header("content-type"), "application/problem+json") << r.body;
  if (r.body.empty()) return;
  nlohmann::json j = r.Json();
  EXPECT_EQ(j["type"], "urn:campos:problem:" + slug) << r.body;
  EXPECT_EQ(j["status"], status);
  EXPECT_TRUE(j["title"].is_string());
  EXPECT_TRUE(j["detail"].is_string());
}

class ServeTest : public ::testing::Test {
 protected:
  void StartServer(const std::vector<std::string>& extra = {},
                   const std::map<std::string, std::string>& env = {}) {
    std::string failure;
    server_ = CamposServer::Start(db_, extra, env, &failure);
    ASSERT_NE(server_, nullptr) << failure;
  }
  int port() const { return server_->port(); }

  nlohmann::json CamerasNow() {
    HttpReply r = Http(port(), "GET", kCameras);
    EXPECT_EQ(r.status, 200);
    return r.Json()["cameras"];
  }

  TempDir dir_;
  std::string db_ = dir_.File("campos.db");
  std::unique_ptr<CamposServer> server_;
};

TEST_F(ServeTest, HealthReadinessAndOpenApi) {
  StartServer();
  HttpReply health = Http(port(), "GET", "/healthz");
  EXPECT_EQ(health.status, 200);
  EXPECT_EQ(health.Json()["status"], "ok");
  EXPECT_THAT(health.Header("server"), HasSubstr("campos/"));
  HttpReply ready = Http(port(), "GET", "/readyz");
  EXPECT_EQ(ready.status, 200);
  EXPECT_EQ(ready.Json()["database"], "ok");
  HttpReply doc = Http(port(), "GET", "/api/v1/openapi.json");
  ASSERT_EQ(doc.status, 200);
  nlohmann::json paths = doc.Json()["paths"];
  std::set<std::string> names;
  for (const auto& [path, item] : paths.items()) names.insert(path);
  // Every documented path and method is served by the real server (a template with a camera
  // that exists): never "no resource" nor 405. What each answers is its resource's own test.
  ASSERT_EQ(Http(port(), "POST", kCameras, R"({"name":"x","url":"sim://demo"})").status, 201);
  // The plain GETs of the registry, health and documents answer 200.
  for (const char* path : {"/healthz", "/readyz", "/api/v1/openapi.json", "/api/v1/cameras",
                           "/api/v1/cameras/1", "/api/v1/tracks", "/metrics"}) {
    EXPECT_EQ(Http(port(), "GET", path).status, 200) << path;
  }
  for (const auto& [path, item] : paths.items()) {
    std::string concrete = path;
    for (const char* name : {"{id}", "{version}"}) {
      if (auto p = concrete.find(name); p != std::string::npos)
        concrete.replace(p, std::strlen(name), "1");
    }
    for (const auto& [method, op] : item.items()) {
      if (method == "parameters") continue;
      std::string upper = method;
      for (char& c : upper) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
      HttpReply r = Http(port(), upper, concrete, upper == "GET" ? "" : "{}");
      EXPECT_NE(r.status, 405) << upper << " " << path;
      EXPECT_THAT(r.body, Not(HasSubstr("no resource at"))) << upper << " " << path;
      EXPECT_LT(r.status, 500) << upper << " " << path << ": " << r.body;
    }
  }
  for (const char* path :
       {"/healthz", "/readyz", "/api/v1/openapi.json", "/api/v1/cameras", "/api/v1/cameras/{id}",
        "/api/v1/cameras/{id}/calibration", "/api/v1/cameras/{id}/status", "/api/v1/stream",
        "/api/v1/tracks", "/metrics"}) {
    EXPECT_EQ(names.count(path), 1u) << path << " is not documented";
  }
}

TEST_F(ServeTest, CameraLifecycle) {
  StartServer();
  HttpReply created =
      Http(port(), "POST", kCameras,
           R"({"name":"Lobby","url":"rtsp://127.0.0.1:8554/lobby","description":"main hall"})");
  ASSERT_EQ(created.status, 201) << created.body;
  nlohmann::json camera = created.Json();
  int id = camera["id"];
  EXPECT_EQ(created.Header("location"), std::string(kCameras) + "/" + std::to_string(id));
  EXPECT_EQ(camera["enabled"], true);
  EXPECT_EQ(camera["description"], "main hall");
  EXPECT_THAT(
      camera["created_at"].get<std::string>(),
      ::testing::MatchesRegex("[0-9]{4}-[0-9]{2}-[0-9]{2}T[0-9]{2}:[0-9]{2}:[0-9]{2}[.][0-9]{3}Z"));

  std::string item = std::string(kCameras) + "/" + std::to_string(id);
  EXPECT_EQ(Http(port(), "GET", item).Json(), camera);
  EXPECT_EQ(CamerasNow().size(), 1u);

  HttpReply patched = Http(port(), "PATCH", item, R"({"enabled":false,"url":"/dev/video0"})");
  ASSERT_EQ(patched.status, 200) << patched.body;
  EXPECT_EQ(patched.Json()["enabled"], false);
  EXPECT_EQ(patched.Json()["url"], "/dev/video0");
  EXPECT_EQ(patched.Json()["name"], "Lobby");

  HttpReply deleted = Http(port(), "DELETE", item);
  EXPECT_EQ(deleted.status, 204);
  EXPECT_EQ(deleted.body, "");
  EXPECT_EQ(deleted.Header("content-length"), "");
  ExpectProblem(Http(port(), "GET", item), 404, "not-found");
  ExpectProblem(Http(port(), "DELETE", item), 404, "not-found");
  ExpectProblem(Http(port(), "PATCH", item, R"({"enabled":true})"), 404, "not-found");
  EXPECT_TRUE(CamerasNow().empty());
}

// The detector option and the stored class through the real binary and its SQLite file: the
// option stored as sent and refused (400 naming /options/detector, nothing stored) when it is
// not a kind; tracks stored with a class (and one from before classes: unknown) read back in
// JSON, CSV and MOT, selected by class=.
TEST_F(ServeTest, DetectorOptionAndStoredClasses) {
  StartServer();
  HttpReply created = Http(port(), "POST", kCameras,
                           R"({"name":"gate","url":"sim://demo","enabled":false,)"
                           R"("options":{"detector":"motion"}})");
  ASSERT_EQ(created.status, 201) << created.body;
  const std::string item =
      std::string(kCameras) + "/" + std::to_string(created.Json()["id"].get<int>());
  EXPECT_EQ(QueryText(db_, "SELECT json_extract(options, '$.detector') FROM cameras"), "motion");
  HttpReply bad = Http(port(), "PATCH", item, R"({"options":{"detector":"yolo"}})");
  ExpectProblem(bad, 400, "invalid-field");
  EXPECT_EQ(bad.Json()["field"], "/options/detector");
  EXPECT_EQ(QueryText(db_, "SELECT json_extract(options, '$.detector') FROM cameras"), "motion");
  ASSERT_EQ(Http(port(), "PATCH", item, R"({"options":{"detector":"cnn"}})").status, 200);
  EXPECT_EQ(Http(port(), "GET", item).Json()["options"]["detector"], "cnn");

  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open_v2(db_.c_str(), &db, SQLITE_OPEN_READWRITE, nullptr), SQLITE_OK);
  sqlite3_busy_timeout(db, 5000);
  const char* seed =
      "INSERT INTO tracks (id, start_ms, last_ms, points, min_x, min_y, max_x, max_y, class)"
      " VALUES (1, 1000, 1000, 1, 1, 2, 1, 2, 'person'), (2, 1000, 1000, 1, 3, 4, 3, 4, 'bus');"
      "INSERT INTO tracks (id, start_ms, last_ms, points, min_x, min_y, max_x, max_y)"
      " VALUES (3, 1000, 1000, 1, 5, 6, 5, 6);"
      "INSERT INTO track_points (track_id, t_ms, x, y, cov_xx, cov_xy, cov_yy, cameras) VALUES"
      " (1, 1000, 1, 2, 0.1, 0, 0.1, '1'), (2, 1000, 3, 4, 0.1, 0, 0.1, '1'),"
      " (3, 1000, 5, 6, 0.1, 0, 0.1, '1');";
  ASSERT_EQ(sqlite3_exec(db, seed, nullptr, nullptr, nullptr), SQLITE_OK) << sqlite3_errmsg(db);
  sqlite3_close(db);

  nlohmann::json all = Http(port(), "GET", "/api/v1/tracks").Json();
  ASSERT_EQ(all["tracks"].size(), 3u);
  EXPECT_EQ(all["tracks"][0]["class"], "person");
  EXPECT_EQ(all["tracks"][1]["class"], "bus");
  EXPECT_EQ(all["tracks"][2]["class"], "unknown");
  nlohmann::json people = Http(port(), "GET", "/api/v1/tracks?class=person,unknown").Json();
  ASSERT_EQ(people["tracks"].size(), 2u);
  EXPECT_EQ(people["tracks"][0]["id"], 1);
  EXPECT_EQ(people["tracks"][1]["id"], 3);
  EXPECT_EQ(Http(port(), "GET", "/api/v1/tracks/points?from=0&to=2000&class=bus&format=csv").body,
            "track_id,t_ms,x,y,cov_xx,cov_xy,cov_yy,height,cameras,class\r\n"
            "2,1000,3,4,0.1,0,0.1,,1,bus\r\n");
  EXPECT_EQ(Http(port(), "GET", "/api/v1/tracks?from=1000&format=mot&class=person").body,
            "1,1,-1,-1,-1,-1,1,1,2,0,person\n");
  HttpReply dog = Http(port(), "GET", "/api/v1/tracks?class=dog");
  ExpectProblem(dog, 400, "bad-request");
  EXPECT_EQ(dog.Json()["field"], "class");
}

TEST_F(ServeTest, EveryErrorOfTheModelAndNothingChanges) {
  StartServer();
  ASSERT_EQ(Http(port(), "POST", kCameras, R"({"name":"gate","url":"sim://demo"})").status, 201);
  nlohmann::json before = CamerasNow();

  ExpectProblem(Http(port(), "POST", kCameras, R"({"name":"gate",)"), 400, "malformed-json");
  ExpectProblem(Http(port(), "POST", kCameras, R"([1,2,3])"), 400, "invalid-field");
  ExpectProblem(Http(port(), "POST", kCameras, R"({"name":7,"url":"sim://demo"})"), 400,
                "invalid-field");
  ExpectProblem(Http(port(), "POST", kCameras, R"({"name":"n","url":"gopher://x"})"), 400,
                "invalid-field");
  ExpectProblem(Http(port(), "POST", kCameras, R"({"name":"n","url":"sim://demo","extra":true})"),
                400, "invalid-field");
  ExpectProblem(Http(port(), "POST", kCameras, R"({"url":"sim://demo"})"), 400, "invalid-field");
  ExpectProblem(Http(port(), "PATCH", std::string(kCameras) + "/1", R"({"enabled":"no"})"), 400,
                "invalid-field");
  ExpectProblem(Http(port(), "POST", kCameras, R"({"name":"GATE","url":"sim://demo"})"), 409,
                "conflict");
  ExpectProblem(Http(port(), "GET", "/api/v1/elsewhere"), 404, "not-found");
  HttpReply put = Http(port(), "PUT", kCameras, "{}");
  ExpectProblem(put, 405, "method-not-allowed");
  EXPECT_EQ(put.Header("allow"), "GET, HEAD, POST");
  ExpectProblem(Http(port(), "POST", kCameras, R"({"name":"n","url":"sim://demo"})",
                     {{"Content-Type", "text/plain"}}),
                415, "unsupported-media-type");
  std::string big =
      R"({"name":"n","url":"sim://demo","description":")" + std::string(2 << 20, 'a') + "\"}";
  ExpectProblem(Http(port(), "POST", kCameras, big), 413, "payload-too-large");
  ExpectProblem(Http(port(), "POST", kCameras, std::string(100000, '[')), 400, "malformed-json");

  EXPECT_EQ(CamerasNow(), before);
  EXPECT_EQ(Http(port(), "GET", "/healthz").status, 200);
}

// Every operation of the OpenAPI document, given bad input of every kind it can take: bad path
// ids, bad query values, and bodies that are malformed, truncated, oversized, too deep, of the
// wrong type, the wrong media type or invalid UTF-8. Each answer is a 4xx problem+json, and
// nothing is committed: the database's data_version, read by a connection of its own, stays.
TEST_F(ServeTest, EveryEndpointRefusesBadInputWithAProblemAndChangesNothing) {
  StartServer({"--rate-limit", "0"});  // hundreds of requests at once: each must be judged
  const std::string sim = dir_.File("sim");
  RunResult made = RunCampos({"simulate", "--out", sim, "--cameras", "1", "--targets", "1",
                              "--seconds", "1", "--fps", "5", "--size", "320x240"});
  ASSERT_EQ(made.exit_code, 0) << made.output;
  nlohmann::json site = nlohmann::json::parse(std::ifstream(sim + "/site.json"));
  ASSERT_EQ(
      Http(port(), "POST", kCameras, R"({"name":"a","url":"sim://demo","enabled":false})").status,
      201);
  HttpReply put = Http(port(), "PUT", std::string(kCameras) + "/1/calibration",
                       site["cameras"][0]["calibration"].dump());
  ASSERT_EQ(put.status, 201) << put.body;

  sqlite3* watcher = nullptr;
  ASSERT_EQ(sqlite3_open_v2(db_.c_str(), &watcher, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
  // Every row of every table but the audit log (which keeps each refused write: that is its
  // job), as text: what a refused request must leave as it was.
  auto stored = [&] {
    std::string all;
    std::vector<std::string> tables;
    sqlite3_stmt* st = nullptr;
    if (sqlite3_prepare_v2(watcher,
                           "SELECT name FROM sqlite_master WHERE type = 'table' AND name != "
                           "'audit' ORDER BY name",
                           -1, &st, nullptr) == SQLITE_OK) {
      while (sqlite3_step(st) == SQLITE_ROW) {
        tables.emplace_back(reinterpret_cast<const char*>(sqlite3_column_text(st, 0)));
      }
    }
    sqlite3_finalize(st);
    for (const std::string& table : tables) {
      all += "[" + table + "]";
      if (sqlite3_prepare_v2(watcher, ("SELECT * FROM " + table).c_str(), -1, &st, nullptr) !=
          SQLITE_OK) {
        all += "unreadable";
        continue;
      }
      while (sqlite3_step(st) == SQLITE_ROW) {
        for (int c = 0; c < sqlite3_column_count(st); ++c) {
          const unsigned char* text = sqlite3_column_text(st, c);
          all += text ? reinterpret_cast<const char*>(text) : "NULL";
          all += '|';
        }
        all += '\n';
      }
      sqlite3_finalize(st);
    }
    return all;
  };
  auto state = [&] {
    return CamerasNow().dump() +
           Http(port(), "GET", std::string(kCameras) + "/1/calibration/history").body;
  };
  const std::string before = state();
  const std::string rows = stored();
  const std::int64_t audited = QueryInt(db_, "SELECT count(*) FROM audit");

  nlohmann::json doc = Http(port(), "GET", "/api/v1/openapi.json").Json();
  const std::vector<std::string> bad_ids = {
      "0", "-1", "abc", "1.5", "99999999999999999999", "%00", "1%20", std::string(300, '9')};
  const std::vector<std::pair<std::string, std::string>> bad_bodies = {
      {"malformed", R"({"name":)"},
      {"truncated", R"({"name":"b","url":"sim://de)"},
      {"an array", "[]"},
      {"a number", "42"},
      {"a string", R"("text")"},
      {"null", "null"},
      {"too deep", std::string(5000, '[') + std::string(5000, ']')},
      {"invalid UTF-8", "{\"name\":\"\xff\xfe\"}"},
      {"a huge number", R"({"name":1e999})"},
      {"oversized", R"({"name":")" + std::string(2 << 20, 'x') + "\"}"},
  };
  auto expect_problem = [](const HttpReply& r, const std::string& what) {
    EXPECT_GE(r.status, 400) << what << ": " << r.body.substr(0, 300);
    EXPECT_LT(r.status, 500) << what << ": " << r.body.substr(0, 300);
    EXPECT_NE(r.status, 429) << what;
    EXPECT_EQ(r.Header("content-type"), "application/problem+json") << what;
    if (r.Header("content-type") != "application/problem+json") return;
    nlohmann::json p = nlohmann::json::parse(r.body, nullptr, false);
    EXPECT_TRUE(p.is_object() && p.contains("title") && p.value("status", 0) == r.status)
        << what << ": " << r.body.substr(0, 300);
  };
  int operations = 0;
  int requests = 0;
  for (const auto& [path_key, item] : doc["paths"].items()) {
    // A plain variable: clang 14 does not let a lambda capture a structured binding.
    const std::string& path = path_key;
    for (const auto& [method, op] : item.items()) {
      if (method == "parameters") continue;
      std::string upper = method;
      for (char& c : upper) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
      auto concrete = [&](const std::string& id, const std::string& ver) {
        std::string p = path;
        if (auto at = p.find("{id}"); at != std::string::npos) p.replace(at, 4, id);
        if (auto at = p.find("{version}"); at != std::string::npos) p.replace(at, 9, ver);
        return p;
      };
      ++operations;
      const std::string good = concrete("1", "1");
      const bool has_body = op.contains("requestBody");
      const std::string filler = has_body ? "{}" : "";
      // Path parameters.
      if (path.find('{') != std::string::npos) {
        for (const std::string& id : bad_ids) {
          for (const std::string& target :
               {concrete(id, "1"),
                path.find("{version}") != std::string::npos ? concrete("1", id) : std::string()}) {
            if (target.empty()) continue;
            expect_problem(Http(port(), upper, target, filler), upper + " " + target);
            ++requests;
          }
        }
      }
      // Query parameters: a value of the wrong kind, and bad percent-encoding.
      std::vector<nlohmann::json> params;
      for (const auto* list : {&item, &op}) {
        if (!list->contains("parameters")) continue;
        for (const auto& p : (*list)["parameters"]) {
          // A shared parameter is a $ref into the document's components.
          params.push_back(p.contains("$ref") ? doc.at(nlohmann::json::json_pointer(
                                                    p["$ref"].get<std::string>().substr(1)))
                                              : p);
        }
      }
      for (const auto& p : params) {
        if (p["in"] != "query" || p["name"] == "token") continue;
        for (const char* value : {"not-a-value", "%ZZ", "-99999999999999999999"}) {
          const std::string target = good + "?" + p["name"].get<std::string>() + "=" + value;
          expect_problem(Http(port(), upper, target, filler), upper + " " + target);
          ++requests;
        }
      }
      // Bodies.
      if (has_body) {
        for (const auto& [what, body] : bad_bodies) {
          expect_problem(Http(port(), upper, good, body), upper + " " + good + " " + what);
          ++requests;
        }
        expect_problem(
            Http(port(), upper, good, R"({"name":"x"})", {{"Content-Type", "text/plain"}}),
            upper + " " + good + " text/plain");
        ++requests;
      }
    }
  }
  EXPECT_GE(operations, 19);
  EXPECT_GE(requests, 180);
  EXPECT_EQ(stored(), rows) << "a refused request committed something";
  // ... but for its audit entries: the refused writes are kept.
  EXPECT_GT(QueryInt(db_, "SELECT count(*) FROM audit WHERE status >= 400"), audited);
  EXPECT_EQ(state(), before);
  EXPECT_EQ(Http(port(), "GET", "/healthz").status, 200);
  sqlite3_close(watcher);
}

TEST_F(ServeTest, TokenFromEnvironmentGuardsEveryRequestButHealth) {
  StartServer({}, {{"CAMPOS_API_TOKEN", "t0ken"}});
  const std::string body = R"({"name":"a","url":"sim://demo"})";
  HttpReply missing = Http(port(), "POST", kCameras, body);
  ExpectProblem(missing, 401, "unauthorized");
  EXPECT_THAT(missing.Header("www-authenticate"), HasSubstr("Bearer"));
  ExpectProblem(Http(port(), "POST", kCameras, body, {{"Authorization", "Bearer nope"}}), 401,
                "unauthorized");
  EXPECT_EQ(
      Http(port(), "GET", kCameras, "", {{"Authorization", "Bearer t0ken"}}).Json()["cameras"],
      nlohmann::json::array());
  ASSERT_EQ(Http(port(), "POST", kCameras, body, {{"Authorization", "Bearer t0ken"}}).status, 201);
  ExpectProblem(Http(port(), "DELETE", std::string(kCameras) + "/1"), 401, "unauthorized");
  // Reads need it too (ServeRolesTest tries every operation); health and readiness not.
  ExpectProblem(Http(port(), "GET", std::string(kCameras) + "/1"), 401, "unauthorized");
  EXPECT_EQ(Http(port(), "GET", "/healthz").status, 200);
  EXPECT_EQ(Http(port(), "GET", "/readyz").status, 200);
  const std::string snapshot = std::string(kCameras) + "/1/snapshot.jpg";
  ExpectProblem(Http(port(), "GET", snapshot), 401, "unauthorized");
  EXPECT_NE(Http(port(), "GET", snapshot, "", {{"Authorization", "Bearer t0ken"}}).status, 401);
  ExpectProblem(Http(port(), "GET", "/api/v1/stream"), 401, "unauthorized");
  ExpectProblem(Http(port(), "GET", "/api/v1/stream?token=t0kem"), 401, "unauthorized");
  EXPECT_NE(Http(port(), "GET", "/api/v1/stream?token=t0ken").status, 401);
  // The token is never written to the log, not even a wrong one.
  ExpectProblem(Http(port(), "POST", kCameras, body, {{"Authorization", "Bearer t0kem"}}), 401,
                "unauthorized");
  ASSERT_TRUE(server_->WaitForLog("token=redacted"));
  EXPECT_THAT(server_->Log(), Not(HasSubstr("t0ken")));
  EXPECT_THAT(server_->Log(), Not(HasSubstr("t0kem")));
  EXPECT_EQ(
      Http(port(), "DELETE", std::string(kCameras) + "/1", "", {{"Authorization", "Bearer t0ken"}})
          .status,
      204);
}

TEST_F(ServeTest, CamerasSurviveARestart) {
  StartServer();
  for (const char* name : {"north", "south", "east"}) {
    std::string body = std::string(R"({"name":")") + name + R"(","url":"sim://demo"})";
    ASSERT_EQ(Http(port(), "POST", kCameras, body).status, 201);
  }
  ASSERT_EQ(Http(port(), "DELETE", std::string(kCameras) + "/2").status, 204);
  nlohmann::json before = CamerasNow();
  EXPECT_EQ(server_->Stop(SIGTERM), 0) << server_->Log();
  EXPECT_THAT(server_->Log(), HasSubstr("\"event\":\"stopped\""));

  StartServer();
  EXPECT_EQ(CamerasNow(), before);
  // The schema was found migrated, not applied again.
  EXPECT_THAT(server_->Log(), HasSubstr("\"applied\":[]"));
  HttpReply next = Http(port(), "POST", kCameras, R"({"name":"west","url":"sim://demo"})");
  EXPECT_EQ(next.Json()["id"], 4);  // ids are not reused
}

TEST_F(ServeTest, KeepAliveServesManyRequestsOnOneConnection) {
  StartServer();
  HttpConnection c(port());
  ASSERT_TRUE(c.connected());
  for (int i = 0; i < 20; ++i) {
    auto r = c.Request("GET", "/healthz");
    ASSERT_TRUE(r.has_value()) << i;
    EXPECT_EQ(r->status, 200);
  }
  auto created = c.Request("POST", kCameras, R"({"name":"k","url":"sim://demo"})");
  ASSERT_TRUE(created.has_value());
  EXPECT_EQ(created->status, 201);
  // An error answer keeps the connection too.
  auto bad = c.Request("POST", kCameras, "{");
  ASSERT_TRUE(bad.has_value());
  EXPECT_EQ(bad->status, 400);
  auto after = c.Request("GET", kCameras);
  ASSERT_TRUE(after.has_value());
  EXPECT_EQ(after->Json()["cameras"].size(), 1u);
}

TEST_F(ServeTest, BadBytesOnTheWireDoNotHarmTheServer) {
  StartServer();
  ASSERT_EQ(Http(port(), "POST", kCameras, R"({"name":"keep","url":"sim://demo"})").status, 201);
  nlohmann::json before = CamerasNow();

  {  // Not HTTP at all.
    HttpConnection c(port());
    ASSERT_TRUE(c.SendRaw("HELLO THERE\r\n\r\n"));
    auto r = c.ReadReply();
    ASSERT_TRUE(r.has_value());
    ExpectProblem(*r, 400, "bad-request");
    EXPECT_TRUE(c.WaitClosed());
  }
  {  // A bad header line.
    HttpConnection c(port());
    ASSERT_TRUE(c.SendRaw("GET /healthz HTTP/1.1\r\nHost 127.0.0.1\r\n\r\n"));
    auto r = c.ReadReply();
    ASSERT_TRUE(r.has_value());
    EXPECT_EQ(r->status, 400);
  }
  {  // A bad Content-Length.
    HttpConnection c(port());
    ASSERT_TRUE(
        c.SendRaw("POST /api/v1/cameras HTTP/1.1\r\nHost: x\r\nContent-Length: abc\r\n\r\n"));
    auto r = c.ReadReply();
    ASSERT_TRUE(r.has_value());
    EXPECT_EQ(r->status, 400);
  }
  {  // Truncated: the body stops half-way and the client goes.
    HttpConnection c(port());
    ASSERT_TRUE(
        c.SendRaw("POST /api/v1/cameras HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                  "Content-Length: 100\r\n\r\n{\"name\":\"half\","));
  }
  {  // Truncated in the header.
    HttpConnection c(port());
    ASSERT_TRUE(c.SendRaw("PATCH /api/v1/cameras/1 HTTP/1.1\r\nHost: x\r\nContent-Ty"));
  }
  {  // Announced as too large: answered 413 at once, before any body is sent.
    HttpConnection c(port());
    ASSERT_TRUE(
        c.SendRaw("POST /api/v1/cameras HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                  "Content-Length: 5000000\r\n\r\n"));
    auto r = c.ReadReply();
    ASSERT_TRUE(r.has_value());
    ExpectProblem(*r, 413, "payload-too-large");
  }
  {  // Chunked and too large.
    HttpConnection c(port());
    std::string chunk(512 * 1024, 'x');
    std::string request =
        "POST /api/v1/cameras HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
        "Transfer-Encoding: chunked\r\n\r\n";
    char size[32];
    std::snprintf(size, sizeof size, "%zx\r\n", chunk.size());
    for (int i = 0; i < 3; ++i) request += size + chunk + "\r\n";
    request += "0\r\n\r\n";
    c.SendRaw(request);  // the server may close before it has read everything
    auto r = c.ReadReply();
    ASSERT_TRUE(r.has_value());
    EXPECT_EQ(r->status, 413);
  }
  {  // Headers over the limit.
    HttpConnection c(port());
    ASSERT_TRUE(c.SendRaw("GET /healthz HTTP/1.1\r\nHost: x\r\nX-Big: " + std::string(40000, 'h') +
                          "\r\n\r\n"));
    auto r = c.ReadReply();
    ASSERT_TRUE(r.has_value());
    ExpectProblem(*r, 431, "header-too-large");
  }
  {  // Expect: 100-continue is honoured.
    HttpConnection c(port());
    std::string body = R"({"name":"continued","url":"sim://demo"})";
    ASSERT_TRUE(
        c.SendRaw("POST /api/v1/cameras HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                  "Expect: 100-continue\r\nContent-Length: " +
                  std::to_string(body.size()) + "\r\n\r\n"));
    auto interim = c.ReadReply(/*skip_continue=*/false);  // sent before the body
    ASSERT_TRUE(interim.has_value());
    EXPECT_EQ(interim->status, 100);
    ASSERT_TRUE(c.SendRaw(body));
    auto created = c.ReadReply();
    ASSERT_TRUE(created.has_value());
    EXPECT_EQ(created->status, 201) << created->body;
    std::string item =
        std::string(kCameras) + "/" + std::to_string(created->Json()["id"].get<int>());
    ASSERT_EQ(Http(port(), "DELETE", item).status, 204);
  }
  EXPECT_EQ(Http(port(), "GET", "/healthz").status, 200);
  EXPECT_EQ(CamerasNow(), before);
}

TEST_F(ServeTest, ParallelClients) {
  StartServer({"--threads", "4"});
  std::vector<std::thread> clients;
  std::atomic<int> created{0};
  for (int t = 0; t < 4; ++t) {
    clients.emplace_back([&, t] {
      HttpConnection c(port());
      for (int i = 0; i < 10; ++i) {
        std::string body = R"({"name":"c)" + std::to_string(t) + "-" + std::to_string(i) +
                           R"(","url":"sim://demo"})";
        auto r = c.Request("POST", kCameras, body);
        if (r && r->status == 201) ++created;
      }
    });
  }
  for (auto& c : clients) c.join();
  EXPECT_EQ(created.load(), 40);
  EXPECT_EQ(CamerasNow().size(), 40u);
}

TEST_F(ServeTest, AClientOverItsRateGets429AndChangesNothing) {
  // A burst of 4, then one request per 100 s: the fifth request within the test is over.
  StartServer({"--rate-limit", "0.01", "--rate-burst", "4"});
  HttpConnection c(port());
  for (int i = 0; i < 3; ++i) {
    auto r = c.Request("GET", "/healthz");
    ASSERT_TRUE(r.has_value()) << i;
    EXPECT_EQ(r->status, 200) << i;
  }
  auto created = c.Request("POST", kCameras, R"({"name":"first","url":"sim://demo"})");
  ASSERT_TRUE(created.has_value());
  EXPECT_EQ(created->status, 201);
  auto refused = c.Request("POST", kCameras, R"({"name":"second","url":"sim://demo"})");
  ASSERT_TRUE(refused.has_value());  // answered on the same kept-alive connection
  ExpectProblem(*refused, 429, "too-many-requests");
  int retry = std::stoi(refused->Header("retry-after"));
  EXPECT_GE(retry, 1);
  EXPECT_LE(retry, 100);
  ExpectProblem(Http(port(), "GET", kCameras), 429,
                "too-many-requests");  // per client, not per connection
  EXPECT_TRUE(server_->WaitForLog("\"status\":429"));
  // Nothing was stored by the refused request: the restarted server (a fresh bucket) shows one.
  ASSERT_EQ(server_->Stop(SIGTERM), 0);
  StartServer({"--rate-limit", "0"});
  nlohmann::json cameras = CamerasNow();
  ASSERT_EQ(cameras.size(), 1u);
  EXPECT_EQ(cameras[0]["name"], "first");
}

TEST_F(ServeTest, ConnectionsBeyondTheLimitGet503AndTheServerRecovers) {
  StartServer({"--max-connections", "2"});
  auto a = std::make_unique<HttpConnection>(port());
  HttpConnection b(port());
  ASSERT_TRUE(a->Request("GET", "/healthz").has_value());  // both accepted and counted
  ASSERT_TRUE(b.Request("GET", "/healthz").has_value());
  {
    HttpConnection over(port());
    ASSERT_TRUE(over.connected());
    std::optional<HttpReply> r = over.ReadReply();  // answered before it sends anything
    ASSERT_TRUE(r.has_value());
    ExpectProblem(*r, 503, "unavailable");
    EXPECT_THAT(r->body, HasSubstr("too many open connections"));
    EXPECT_EQ(r->Header("retry-after"), "1");
    EXPECT_TRUE(over.WaitClosed());
  }
  // The open connections still work; once one closes, a new client is served again.
  auto still = b.Request("GET", kCameras);
  ASSERT_TRUE(still.has_value());
  EXPECT_EQ(still->status, 200);
  a.reset();
  int status = 0;
  for (int attempt = 0; attempt < 200 && status != 200; ++attempt) {
    HttpConnection next(port());
    auto r = next.Request("GET", "/healthz");
    status = r ? r->status : 0;
    if (status != 200) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  EXPECT_EQ(status, 200);
  EXPECT_TRUE(server_->WaitForLog("\"event\":\"http_connection_limit\""));
}

// Uptime probes and caches use HEAD: every GET route of the OpenAPI document, and the dashboard's
// files, answer it as their GET does, with the same Content-Length and no body.
TEST_F(ServeTest, HeadAnswersOnEveryGetRoute) {
  StartServer();
  ASSERT_EQ(
      Http(port(), "POST", kCameras, R"({"name":"door","url":"sim://demo?camera=cam1"})").status,
      201);
  nlohmann::json document = Http(port(), "GET", "/api/v1/openapi.json").Json();
  std::vector<std::string> targets = {"/", "/index.html"};
  for (const auto& [path, operations] : document["paths"].items()) {
    if (!operations.contains("get") || path == "/api/v1/stream") continue;
    if (path.ends_with("/live.mjpeg")) continue;  // a GET that never ends: checked below
    std::string target = path;
    for (const char* parameter : {"{id}", "{version}"}) {
      for (std::size_t at; (at = target.find(parameter)) != std::string::npos;) {
        target.replace(at, std::strlen(parameter), "1");
      }
    }
    targets.push_back(target);
  }
  ASSERT_GT(targets.size(), 8u);
  HttpConnection connection(port());  // kept alive: a HEAD's answer must not leave a body behind
  for (const std::string& target : targets) {
    std::optional<HttpReply> head = connection.Request("HEAD", target);
    std::optional<HttpReply> get = connection.Request("GET", target);
    ASSERT_TRUE(head && get) << target;
    EXPECT_EQ(head->status, get->status) << target;
    EXPECT_NE(head->status, 405) << target;
    EXPECT_TRUE(head->body.empty()) << target;
    EXPECT_EQ(head->Header("content-type"), get->Header("content-type")) << target;
    // What does not change from one request to the next has the GET's exact length.
    if (target == "/" || target == "/api/v1/openapi.json" || target == kCameras ||
        target == "/healthz") {
      EXPECT_EQ(head->Header("content-length"), std::to_string(get->body.size())) << target;
    }
  }
  // A live MJPEG's HEAD: its headers, and no length (its GET streams until the client leaves).
  std::optional<HttpReply> live = connection.Request("HEAD", "/api/v1/cameras/1/live.mjpeg");
  ASSERT_TRUE(live);
  if (live->status == 200) {
    EXPECT_THAT(live->Header("content-type"), HasSubstr("multipart/x-mixed-replace"));
    EXPECT_EQ(live->Header("content-length"), "");
  } else {
    EXPECT_EQ(live->status, 503) << live->body;  // the camera is not running yet
  }
  EXPECT_TRUE(live->body.empty());

  // The 405 of a path without GET names HEAD only where GET is allowed.
  HttpReply put = Http(port(), "PUT", kCameras, "{}");
  EXPECT_EQ(put.status, 405);
  EXPECT_EQ(put.Header("allow"), "GET, HEAD, POST");
}

TEST_F(ServeTest, StopsCleanlyWithAnIdleConnectionOpen) {
  StartServer();
  HttpConnection idle(port());
  ASSERT_TRUE(idle.Request("GET", "/healthz").has_value());
  EXPECT_EQ(server_->Stop(SIGINT), 0);
  EXPECT_THAT(server_->Log(), HasSubstr("\"signal\":\"SIGINT\""));
  EXPECT_THAT(server_->Log(), ::testing::Not(HasSubstr("http_stop_forced")));
  EXPECT_TRUE(idle.WaitClosed());
}

// SIGTERM with a live MJPEG open: the stream ends at once (no forced stop), after the frames it
// had, and the server exits 0.
TEST_F(ServeTest, SigtermEndsAnOpenLiveMjpeg) {
  StartServer({"--workers", "1"});
  HttpReply created = Http(port(), "POST", kCameras,
                           R"({"name":"door","url":"sim://demo?camera=cam1&cameras=1&targets=2"})");
  ASSERT_EQ(created.status, 201) << created.body;
  const std::string id = std::to_string(created.Json()["id"].get<long>());
  bool processed = false;
  for (int i = 0; i < 600 && !processed; ++i) {
    HttpReply status = Http(port(), "GET", "/api/v1/cameras/" + id + "/status");
    processed = status.status == 200 && status.Json()["frames_processed"].get<long>() > 0;
    if (!processed) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  ASSERT_TRUE(processed) << server_->Log();
  HttpConnection viewer(port());
  ASSERT_TRUE(viewer.SendRaw("GET /api/v1/cameras/" + id +
                             "/live.mjpeg?fps=10 HTTP/1.1\r\nHost: x\r\n\r\n"));
  ASSERT_TRUE(server_->WaitForLog("\"streamed\":true"));
  EXPECT_EQ(server_->Stop(SIGTERM), 0);
  EXPECT_THAT(server_->Log(), Not(HasSubstr("http_stop_forced")));
  EXPECT_THAT(server_->Log(), HasSubstr("\"reason\":\"server stopping\""));
  std::optional<HttpReply> reply = viewer.ReadReply();  // no Content-Length: to the close
  ASSERT_TRUE(reply);
  EXPECT_EQ(reply->status, 200);
  EXPECT_THAT(reply->Header("content-type"), HasSubstr("multipart/x-mixed-replace"));
  EXPECT_THAT(reply->body, HasSubstr("Content-Type: image/jpeg"));
}

TEST_F(ServeTest, HealthCommandAsksReadyz) {
  StartServer();
  const std::string base = "http://127.0.0.1:" + std::to_string(port());
  RunResult ready = RunCampos({"health", "--url", base + "/readyz"});
  EXPECT_EQ(ready.exit_code, 0) << ready.output;
  EXPECT_THAT(ready.output, HasSubstr("\"status\":\"ready\""));
  // Without --url it asks where `campos serve` would listen: a wildcard address on loopback.
  RunResult from_env =
      RunCampos({"health"}, {{"CAMPOS_LISTEN", "0.0.0.0:" + std::to_string(port())}});
  EXPECT_EQ(from_env.exit_code, 0) << from_env.output;
  RunResult missing = RunCampos({"health", "--url", base + "/no-such-path"});
  EXPECT_EQ(missing.exit_code, 1) << missing.output;
  EXPECT_THAT(missing.output, HasSubstr("answered 404"));
  EXPECT_EQ(RunCampos({"health", "--url", "ftp://127.0.0.1/readyz"}).exit_code, 2);
  EXPECT_EQ(RunCampos({"health", "--timeout", "0"}).exit_code, 2);

  ASSERT_EQ(server_->Stop(), 0);
  RunResult down = RunCampos({"health", "--url", base + "/readyz", "--timeout", "2"});
  EXPECT_EQ(down.exit_code, 1) << down.output;
  EXPECT_THAT(down.output, HasSubstr("campos health: " + base + "/readyz"));
}

TEST_F(ServeTest, BackupCopiesTheDatabaseWhileItServes) {
  StartServer();
  for (const char* name : {"a", "b"}) {
    ASSERT_EQ(Http(port(), "POST", kCameras,
                   std::string(R"({"name":")") + name + R"(","url":"sim://demo?camera=cam1"})")
                  .status,
              201);
  }
  const std::string copy = dir_.File("copy.db");
  RunResult backup = RunCampos({"backup", copy}, {{"CAMPOS_DB", db_}});
  ASSERT_EQ(backup.exit_code, 0) << backup.output;
  EXPECT_THAT(backup.output, HasSubstr("integrity ok"));
  EXPECT_EQ(QueryInt(copy, "SELECT count(*) FROM cameras"), 2);
  EXPECT_FALSE(std::filesystem::exists(copy + ".partial"));

  // It never overwrites, and a missing database is an error, not an empty copy.
  std::ofstream(dir_.File("taken.db")) << "mine";
  RunResult taken = RunCampos({"backup", dir_.File("taken.db"), "--db", db_});
  EXPECT_EQ(taken.exit_code, 1) << taken.output;
  EXPECT_THAT(taken.output, HasSubstr("not overwriting"));
  std::ifstream kept(dir_.File("taken.db"));
  EXPECT_EQ(std::string(std::istreambuf_iterator<char>(kept), {}), "mine");
  RunResult missing = RunCampos({"backup", dir_.File("x.db"), "--db", dir_.File("none.db")});
  EXPECT_EQ(missing.exit_code, 1) << missing.output;
  EXPECT_FALSE(std::filesystem::exists(dir_.File("x.db")));
  EXPECT_EQ(RunCampos({"backup"}).exit_code, 2);

  // The copy serves: a campos started on it has the cameras.
  server_->Stop();
  db_ = copy;
  StartServer();
  EXPECT_EQ(CamerasNow().size(), 2u);
}

TEST_F(ServeTest, ConfigFileIsRead) {
  std::string conf = dir_.File("campos.conf");
  std::ofstream(conf) << "# test\napi-token = from-file\nlog-level = debug\n";
  StartServer({"--config", conf});
  ExpectProblem(Http(port(), "POST", kCameras, R"({"name":"a","url":"sim://demo"})"), 401,
                "unauthorized");
  EXPECT_EQ(Http(port(), "POST", kCameras, R"({"name":"a","url":"sim://demo"})",
                 {{"Authorization", "Bearer from-file"}})
                .status,
            201);
}

// --- start-up refusals: clear message, non-zero exit ---

TEST(ServeStartup, RefusesADatabaseFromANewerCampos) {
  TempDir dir;
  std::string db = dir.File("newer.db");
  sqlite3* handle = nullptr;
  ASSERT_EQ(sqlite3_open(db.c_str(), &handle), SQLITE_OK);
  ASSERT_EQ(
      sqlite3_exec(handle,
                   "CREATE TABLE schema_migrations (version INTEGER PRIMARY KEY, name TEXT NOT "
                   "NULL, applied_at_ms INTEGER NOT NULL);"
                   "INSERT INTO schema_migrations VALUES (9999, '9999_future', 0);",
                   nullptr, nullptr, nullptr),
      SQLITE_OK);
  sqlite3_close(handle);
  RunResult r = RunCampos({"serve", "--listen", "127.0.0.1:0", "--db", db});
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_THAT(r.output, HasSubstr("schema version 9999, newer than this campos"));
}

TEST(ServeStartup, RefusesAFileThatIsNotADatabase) {
  TempDir dir;
  std::string db = dir.File("junk.db");
  std::ofstream(db) << std::string(8192, 'z');
  RunResult r = RunCampos({"serve", "--listen", "127.0.0.1:0", "--db", db});
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_THAT(r.output, HasSubstr("file is not a database"));
  // The file is left as it was.
  std::ifstream in(db);
  std::string content((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(content, std::string(8192, 'z'));
}

TEST(ServeStartup, RefusesAnUnopenableDatabase) {
  TempDir dir;
  RunResult r =
      RunCampos({"serve", "--listen", "127.0.0.1:0", "--db", dir.File("missing/dir/x.db")});
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_THAT(r.output, HasSubstr("cannot open database"));
}

TEST(ServeStartup, RefusesAPortInUse) {
  TempDir dir;
  std::string failure;
  auto first = CamposServer::Start(dir.File("a.db"), {}, {}, &failure);
  ASSERT_NE(first, nullptr) << failure;
  RunResult r = RunCampos({"serve", "--listen", "127.0.0.1:" + std::to_string(first->port()),
                           "--db", dir.File("b.db")});
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_THAT(r.output, HasSubstr("cannot listen on 127.0.0.1:" + std::to_string(first->port())));
  EXPECT_THAT(r.output, HasSubstr("in use"));
}

TEST(ServeStartup, RefusesBadOptions) {
  RunResult r = RunCampos({"serve", "--threads", "lots"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.output, HasSubstr("threads must be a number"));
  r = RunCampos({"serve", "--colour", "red"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.output, HasSubstr("unknown option '--colour'"));
  r = RunCampos({"serve"}, {{"CAMPOS_LISTEN", "no-port"}});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.output, HasSubstr("CAMPOS_LISTEN"));
}

TEST(Cli, VersionHelpAndUnknownCommands) {
  RunResult version = RunCampos({"--version"});
  EXPECT_EQ(version.exit_code, 0);
  EXPECT_THAT(version.output, ::testing::MatchesRegex("campos [0-9]+[.][0-9]+[.][0-9]+\n"));
  RunResult help = RunCampos({"--help"});
  EXPECT_EQ(help.exit_code, 0);
  EXPECT_THAT(help.output, HasSubstr("serve"));
  RunResult serve_help = RunCampos({"serve", "--help"});
  EXPECT_EQ(serve_help.exit_code, 0);
  EXPECT_THAT(serve_help.output, HasSubstr("--listen HOST:PORT"));
  EXPECT_THAT(serve_help.output, HasSubstr("CAMPOS_DB"));
  RunResult help_serve = RunCampos({"help", "serve"});
  EXPECT_EQ(help_serve.output, serve_help.output);
  RunResult unknown = RunCampos({"frobnicate"});
  EXPECT_EQ(unknown.exit_code, 2);
  EXPECT_THAT(unknown.output, HasSubstr("unknown command 'frobnicate'"));
  EXPECT_EQ(RunCampos({}).exit_code, 2);
}

TEST(ServeStartup, WarnsWithoutTokenBeyondLoopback) {
  TempDir dir;
  std::string failure;
  auto server = CamposServer::Start(dir.File("w.db"), {"--listen", "0.0.0.0:0"}, {}, &failure);
  ASSERT_NE(server, nullptr) << failure;
  EXPECT_TRUE(server->WaitForLog("no_api_token"));
  auto loopback = CamposServer::Start(dir.File("l.db"), {}, {}, &failure);
  ASSERT_NE(loopback, nullptr) << failure;
  EXPECT_EQ(Http(loopback->port(), "GET", "/healthz").status, 200);
  EXPECT_THAT(loopback->Log(), ::testing::Not(HasSubstr("no_api_token")));
}

}  // namespace
}  // namespace campos::testing
