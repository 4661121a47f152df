// GET /api/v1/tracks and /api/v1/tracks/{id} over the in-memory repository: the three formats
// (parsed back), the filters as query parameters, paging by Link, and the 400s and 404s.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "api/api.hpp"
#include "api/camera.hpp"
#include "tests/support/memory_track_repository.hpp"

namespace campos::api {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;

// 2026-12-12T05:20:33.120Z
constexpr std::int64_t kT0 = 1'797'052'833'120;

TrackSample Sample(std::int64_t t, double x, double y, std::vector<std::int64_t> cameras,
                   std::optional<double> height) {
  TrackSample s;
  s.time_ms = t;
  s.x_m = x;
  s.y_m = y;
  s.cov_xx = 0.25;
  s.cov_xy = 0.0625;
  s.cov_yy = 1.0 / 3.0;  // not exact in decimal: checks the round trip
  s.height_m = height;
  s.cameras = std::move(cameras);
  return s;
}

class TracksResourceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    // Track 1: three points along x, cameras 1 and 3, ended, a person. Track 2: one point,
    // live, of no known class. Track 3: two points far away, camera 2, a car.
    repo_.Add(1,
              {Sample(kT0, 0.5, 1.25, {1}, 1.75), Sample(kT0 + 100, 1.5, 1.25, {1, 3}, 1.8),
               Sample(kT0 + 200, 2.5, 1.0, {3}, std::nullopt)},
              kT0 + 300, engine::ObjectClass::kPerson);
    repo_.Add(2, {Sample(kT0 + 1000, -4, -4, {2}, std::nullopt)});
    repo_.Add(3, {Sample(kT0 + 5000, 100, 200, {2}, 1.6), Sample(kT0 + 6000, 101, 201, {2}, 1.6)},
              std::nullopt, engine::ObjectClass::kCar);
  }

  Response Get(std::string target) {
    Request r;
    r.method = "GET";
    r.target = std::move(target);
    return api_.Handle(r);
  }

  static nlohmann::json Json(const Response& r) { return nlohmann::json::parse(r.body); }

  static nlohmann::json ExpectBadParameter(const Response& r, const std::string& name) {
    EXPECT_EQ(r.status, 400) << r.body;
    EXPECT_EQ(r.content_type, "application/problem+json");
    nlohmann::json j = Json(r);
    EXPECT_EQ(j["field"], name) << r.body;
    EXPECT_THAT(j["detail"].get<std::string>(), HasSubstr("'" + name + "'"));
    return j;
  }

  std::vector<std::int64_t> Ids(const std::string& query) {
    Response r = Get("/api/v1/tracks" + query);
    EXPECT_EQ(r.status, 200) << r.body;
    std::vector<std::int64_t> ids;
    if (r.status != 200) return ids;
    nlohmann::json body = Json(r);  // (a temporary would end before the loop)
    for (const auto& t : body["tracks"]) ids.push_back(t["id"]);
    return ids;
  }

  testing::MemoryTrackRepository repo_;
  static ApiServices Services(TrackRepository* tracks) {
    ApiServices services;
    services.tracks = tracks;
    return services;
  }
  Api api_{Services(&repo_), ApiOptions{}};
};

TEST_F(TracksResourceTest, ListsSummariesAsJson) {
  Response r = Get("/api/v1/tracks");
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_EQ(r.content_type, "application/json");
  nlohmann::json body = Json(r);
  ASSERT_EQ(body["tracks"].size(), 3u);
  EXPECT_TRUE(body["next_cursor"].is_null());
  const nlohmann::json& one = body["tracks"][0];
  EXPECT_EQ(one["id"], 1);
  EXPECT_EQ(one["start"], "2026-12-12T05:20:33.120Z");
  EXPECT_EQ(one["end"], FormatTimestamp(kT0 + 300));
  EXPECT_EQ(one["last"], FormatTimestamp(kT0 + 200));
  EXPECT_EQ(one["cameras"], nlohmann::json({1, 3}));
  EXPECT_EQ(one["point_count"], 3);
  EXPECT_EQ(one["bbox"], nlohmann::json({0.5, 1.0, 2.5, 1.25}));
  EXPECT_EQ(one["class"], "person");
  EXPECT_TRUE(body["tracks"][1]["end"].is_null());  // live
  EXPECT_EQ(body["tracks"][1]["class"], "unknown");
  EXPECT_EQ(body["tracks"][2]["class"], "car");
}

TEST_F(TracksResourceTest, FiltersComeFromTheQuery) {
  // Times as Unix ms or RFC 3339, with an offset too.
  EXPECT_THAT(Ids("?from=" + std::to_string(kT0 + 900) + "&to=" + std::to_string(kT0 + 1100)),
              ElementsAre(2));
  EXPECT_THAT(Ids("?from=2026-12-12T05:20:34.120Z&to=2026-12-12T05:20:34.120Z"), ElementsAre(2));
  EXPECT_THAT(Ids("?to=2026-12-12T06:20:33.419%2B01:00"), ElementsAre(1));
  EXPECT_THAT(Ids("?from=2026-12-12T05:20:38Z"), ElementsAre(3));
  EXPECT_THAT(Ids("?bbox=-5,-5,1,2"), ElementsAre(1, 2));
  EXPECT_THAT(Ids("?bbox=99.5,199.5,100.5,200.5&camera=2"), ElementsAre(3));
  EXPECT_THAT(Ids("?camera=3"), ElementsAre(1));
  EXPECT_THAT(Ids("?camera=7"), ElementsAre());
}

std::string Window(std::int64_t from, std::int64_t to);  // (below)

TEST_F(TracksResourceTest, ClassFilterKeepsTracksOfTheClassesNamed) {
  EXPECT_THAT(Ids("?class=person"), ElementsAre(1));
  EXPECT_THAT(Ids("?class=car"), ElementsAre(3));
  EXPECT_THAT(Ids("?class=unknown"), ElementsAre(2));
  EXPECT_THAT(Ids("?class=car,person"), ElementsAre(1, 3));
  EXPECT_THAT(Ids("?class=person,person"), ElementsAre(1));
  EXPECT_THAT(Ids("?class=truck,bus"), ElementsAre());
  EXPECT_THAT(Ids("?class=car&camera=2"), ElementsAre(3));  // with the other filters
  EXPECT_THAT(Ids("?class=car&camera=3"), ElementsAre());

  // The bulk points select the same tracks.
  Response r = Get("/api/v1/tracks/points?class=car,unknown&" + Window(kT0, kT0 + 10000));
  ASSERT_EQ(r.status, 200) << r.body;
  nlohmann::json page = Json(r);
  std::vector<std::int64_t> ids;
  std::vector<std::string> classes;
  for (const auto& t : page["tracks"]) {
    ids.push_back(t["id"]);
    classes.push_back(t["class"]);
  }
  EXPECT_THAT(ids, ElementsAre(2, 3));
  EXPECT_THAT(classes, ElementsAre("unknown", "car"));

  // An unknown name, an empty one, another spelling: 400 naming the parameter and the classes.
  for (std::string bad : {"dog", "", "person,", "Person", "people", "person,%20car"}) {
    nlohmann::json p = ExpectBadParameter(Get("/api/v1/tracks?class=" + bad), "class");
    EXPECT_THAT(p["detail"].get<std::string>(),
                HasSubstr("unknown, person, bicycle, car, motorcycle, bus or truck"))
        << bad;
    ExpectBadParameter(Get("/api/v1/tracks/points?class=" + bad + "&" + Window(kT0, kT0 + 1)),
                       "class");
  }
  // One track has no class filter.
  ExpectBadParameter(Get("/api/v1/tracks/1?class=person"), "class");
}

TEST_F(TracksResourceTest, PagesLinkToTheNext) {
  Response first = Get("/api/v1/tracks?limit=1&camera=2&format=json");
  ASSERT_EQ(first.status, 200) << first.body;
  nlohmann::json body = Json(first);
  ASSERT_EQ(body["tracks"].size(), 1u);
  EXPECT_EQ(body["tracks"][0]["id"], 2);
  ASSERT_TRUE(body["next_cursor"].is_string());
  std::string link;
  for (const auto& [name, value] : first.headers) {
    if (name == "Link") link = value;
  }
  ASSERT_THAT(link, HasSubstr("rel=\"next\""));
  std::string target = link.substr(1, link.find('>') - 1);
  EXPECT_THAT(target, HasSubstr("camera=2"));
  EXPECT_THAT(target, HasSubstr("cursor=" + body["next_cursor"].get<std::string>()));

  Response second = Get(target);
  ASSERT_EQ(second.status, 200) << second.body;
  nlohmann::json rest = Json(second);
  ASSERT_EQ(rest["tracks"].size(), 1u);
  EXPECT_EQ(rest["tracks"][0]["id"], 3);
  EXPECT_TRUE(rest["next_cursor"].is_null());  // the last page: no cursor, no Link
  for (const auto& header : second.headers) EXPECT_NE(header.first, "Link");

  std::vector<std::int64_t> ids;
  std::string next = "/api/v1/tracks?limit=1";
  for (int guard = 0; guard < 10 && !next.empty(); ++guard) {
    Response page = Get(next);
    ASSERT_EQ(page.status, 200);
    nlohmann::json page_body = Json(page);
    for (const auto& t : page_body["tracks"]) ids.push_back(t["id"]);
    next.clear();
    for (const auto& [name, value] : page.headers) {
      if (name == "Link") next = value.substr(1, value.find('>') - 1);
    }
  }
  EXPECT_THAT(ids, ElementsAre(1, 2, 3));
}

TEST_F(TracksResourceTest, OneTrackWithItsPoints) {
  Response r = Get("/api/v1/tracks/1");
  ASSERT_EQ(r.status, 200) << r.body;
  nlohmann::json body = Json(r);
  EXPECT_EQ(body["id"], 1);
  EXPECT_EQ(body["truncated"], false);
  ASSERT_EQ(body["points"].size(), 3u);
  const nlohmann::json& p = body["points"][1];
  EXPECT_EQ(p["t"], FormatTimestamp(kT0 + 100));
  EXPECT_EQ(p["x"], 1.5);
  EXPECT_EQ(p["y"], 1.25);
  EXPECT_EQ(p["cov"], nlohmann::json({0.25, 0.0625, 1.0 / 3.0}));
  EXPECT_EQ(p["height"], 1.8);
  EXPECT_EQ(p["cameras"], nlohmann::json({1, 3}));
  EXPECT_TRUE(body["points"][2]["height"].is_null());

  Response window = Get("/api/v1/tracks/1?from=" + std::to_string(kT0 + 50) + "&max_points=1");
  ASSERT_EQ(window.status, 200) << window.body;
  nlohmann::json w = Json(window);
  ASSERT_EQ(w["points"].size(), 1u);
  EXPECT_EQ(w["points"][0]["t"], FormatTimestamp(kT0 + 100));
  EXPECT_EQ(w["truncated"], true);
}

TEST_F(TracksResourceTest, GeoJsonIsAFeatureCollectionInTheWorldFrame) {
  Response r = Get("/api/v1/tracks?format=geojson");
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_EQ(r.content_type, "application/geo+json");
  nlohmann::json fc = Json(r);
  EXPECT_EQ(fc["type"], "FeatureCollection");
  EXPECT_EQ(fc["campos:frame"]["units"], "m");
  EXPECT_THAT(fc["campos:frame"]["description"].get<std::string>(), HasSubstr("not WGS84"));
  ASSERT_EQ(fc["features"].size(), 3u);
  const nlohmann::json& one = fc["features"][0];
  EXPECT_EQ(one["type"], "Feature");
  EXPECT_EQ(one["id"], 1);
  EXPECT_EQ(one["geometry"]["type"], "LineString");
  EXPECT_EQ(one["geometry"]["coordinates"], nlohmann::json({{0.5, 1.25}, {1.5, 1.25}, {2.5, 1.0}}));
  EXPECT_EQ(one["properties"]["times"].size(), 3u);
  EXPECT_EQ(one["properties"]["cameras"], nlohmann::json({1, 3}));
  EXPECT_EQ(one["properties"]["end"], FormatTimestamp(kT0 + 300));
  // One point is not a line (RFC 7946 needs two positions): a Point.
  EXPECT_EQ(fc["features"][1]["geometry"]["type"], "Point");
  EXPECT_EQ(fc["features"][1]["geometry"]["coordinates"], nlohmann::json({-4, -4}));

  Response single = Get("/api/v1/tracks/3?format=geojson");
  ASSERT_EQ(single.status, 200);
  nlohmann::json three = Json(single);
  ASSERT_EQ(three["features"].size(), 1u);
  EXPECT_EQ(three["features"][0]["geometry"]["coordinates"],
            nlohmann::json({{100, 200}, {101, 201}}));
}

// A small RFC 4180 reader: enough to read our own output back.
std::vector<std::vector<std::string>> ReadCsv(const std::string& text) {
  std::vector<std::vector<std::string>> rows;
  std::vector<std::string> row;
  std::string field;
  bool quoted = false;
  for (std::size_t i = 0; i < text.size(); ++i) {
    char c = text[i];
    if (quoted) {
      if (c == '"') {
        quoted = false;
      } else {
        field += c;
      }
    } else if (c == '"') {
      quoted = true;
    } else if (c == ',') {
      row.push_back(field);
      field.clear();
    } else if (c == '\r') {
      continue;
    } else if (c == '\n') {
      row.push_back(field);
      field.clear();
      rows.push_back(row);
      row.clear();
    } else {
      field += c;
    }
  }
  return rows;
}

TEST_F(TracksResourceTest, CsvReadsBack) {
  Response r = Get("/api/v1/tracks?format=csv");
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_THAT(r.content_type, HasSubstr("text/csv"));
  auto rows = ReadCsv(r.body);
  ASSERT_EQ(rows.size(), 1u + 3 + 1 + 2);
  EXPECT_THAT(rows[0], ElementsAre("track_id", "t_ms", "x", "y", "cov_xx", "cov_xy", "cov_yy",
                                   "height", "cameras", "class"));
  for (std::size_t i = 1; i < rows.size(); ++i) ASSERT_EQ(rows[i].size(), 10u) << i;
  // Track 1's second point: every value reads back exactly.
  const auto& p = rows[2];
  EXPECT_EQ(p[0], "1");
  EXPECT_EQ(std::stoll(p[1]), kT0 + 100);
  EXPECT_EQ(std::stod(p[2]), 1.5);
  EXPECT_EQ(std::stod(p[3]), 1.25);
  EXPECT_EQ(std::stod(p[4]), 0.25);
  EXPECT_EQ(std::stod(p[5]), 0.0625);
  EXPECT_EQ(std::stod(p[6]), 1.0 / 3.0);
  EXPECT_EQ(std::stod(p[7]), 1.8);
  EXPECT_EQ(p[8], "1,3");
  EXPECT_EQ(p[9], "person");
  EXPECT_EQ(rows[3][7], "");  // unknown height
  EXPECT_EQ(rows[4][0], "2");
  EXPECT_EQ(rows[4][9], "unknown");
  EXPECT_EQ(rows[6][0], "3");
  EXPECT_EQ(rows[6][9], "car");

  Response one = Get("/api/v1/tracks/2?format=csv");
  ASSERT_EQ(one.status, 200);
  auto two = ReadCsv(one.body);
  ASSERT_EQ(two.size(), 2u);
  EXPECT_EQ(two[1][8], "2");
}

TEST_F(TracksResourceTest, BadParametersAreNamed) {
  ExpectBadParameter(Get("/api/v1/tracks?from=yesterday"), "from");
  ExpectBadParameter(Get("/api/v1/tracks?to=2026-02-30T00:00:00Z"), "to");
  ExpectBadParameter(Get("/api/v1/tracks?to=2026-12-12T05:20:33"), "to");  // no zone
  ExpectBadParameter(Get("/api/v1/tracks?from=2000&to=1000"), "from");
  ExpectBadParameter(Get("/api/v1/tracks?bbox=1,2,3"), "bbox");
  ExpectBadParameter(Get("/api/v1/tracks?bbox=1,2,3,4,5"), "bbox");
  ExpectBadParameter(Get("/api/v1/tracks?bbox=3,0,1,1"), "bbox");
  ExpectBadParameter(Get("/api/v1/tracks?bbox=0,0,nan,1"), "bbox");
  ExpectBadParameter(Get("/api/v1/tracks?camera=0"), "camera");
  ExpectBadParameter(Get("/api/v1/tracks?camera=lobby"), "camera");
  ExpectBadParameter(Get("/api/v1/tracks?limit=0"), "limit");
  ExpectBadParameter(Get("/api/v1/tracks?limit=1001"), "limit");
  ExpectBadParameter(Get("/api/v1/tracks?cursor=zzz"), "cursor");
  ExpectBadParameter(Get("/api/v1/tracks?format=xml"), "format");
  ExpectBadParameter(Get("/api/v1/tracks?form=2026-12-12T05:20:33Z"), "form");
  ExpectBadParameter(Get("/api/v1/tracks?limit=1&limit=2"), "limit");
  ExpectBadParameter(Get("/api/v1/tracks?camera=%zz"), "camera");
  ExpectBadParameter(Get("/api/v1/tracks/1?max_points=0"), "max_points");
  ExpectBadParameter(Get("/api/v1/tracks/1?camera=1"), "camera");       // not a filter of one track
  ExpectBadParameter(Get("/api/v1/tracks/1?format=ndjson"), "format");  // the bulk points only
  ExpectBadParameter(Get("/api/v1/tracks/1?format=mot"), "from");       // MOT counts frames from it
  ExpectBadParameter(Get("/api/v1/tracks?format=csv&fps=10"), "fps");
}

// The bulk points: /api/v1/tracks/points?from&to...
std::string Window(std::int64_t from, std::int64_t to) {
  return "from=" + std::to_string(from) + "&to=" + std::to_string(to);
}

std::string LinkNext(const Response& r) {
  for (const auto& [name, value] : r.headers) {
    if (name == "Link") return value.substr(1, value.find('>') - 1);
  }
  return "";
}

TEST_F(TracksResourceTest, PointsOfAWindowAsColumns) {
  Response r = Get("/api/v1/tracks/points?" + Window(kT0, kT0 + 3600'000));
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_EQ(r.content_type, "application/json");
  nlohmann::json body = Json(r);
  EXPECT_EQ(body["from_ms"], kT0);
  EXPECT_EQ(body["to_ms"], kT0 + 3600'000);
  EXPECT_EQ(body["step_ms"], 1000);  // the default: the window over 3600 buckets
  EXPECT_TRUE(body["next_cursor"].is_null());
  ASSERT_EQ(body["tracks"].size(), 3u);
  // Track 1's three points are 100 ms apart: the first and, as its last, the third.
  EXPECT_EQ(body["points"], 2 + 1 + 2);
  const nlohmann::json& one = body["tracks"][0];
  EXPECT_EQ(one["id"], 1);
  EXPECT_EQ(one["start_ms"], kT0);
  EXPECT_EQ(one["end_ms"], kT0 + 300);
  EXPECT_EQ(one["last_ms"], kT0 + 200);
  EXPECT_EQ(one["point_count"], 3);
  EXPECT_EQ(one["cameras"], nlohmann::json({1, 3}));
  EXPECT_EQ(one["t0_ms"], kT0);
  EXPECT_EQ(one["dt_ms"], nlohmann::json({0, 200}));
  EXPECT_EQ(one["x"], nlohmann::json({0.5, 2.5}));
  EXPECT_EQ(one["y"], nlohmann::json({1.25, 1.0}));
  EXPECT_TRUE(body["tracks"][1]["end_ms"].is_null());

  // step_ms=0: every point. Positions are given to the millimetre.
  repo_.Add(4, {Sample(kT0 + 10, 1.23456, -7.0004, {1}, std::nullopt)});
  nlohmann::json all = Json(Get("/api/v1/tracks/points?step_ms=0&" + Window(kT0, kT0 + 10000)));
  EXPECT_EQ(all["step_ms"], 0);
  EXPECT_EQ(all["points"], 3 + 1 + 2 + 1);
  EXPECT_EQ(all["tracks"][0]["dt_ms"], nlohmann::json({0, 100, 200}));
  EXPECT_EQ(all["tracks"][3]["x"], nlohmann::json({1.235}));
  EXPECT_EQ(all["tracks"][3]["y"], nlohmann::json({-7}));

  // The filters of the list.
  nlohmann::json far =
      Json(Get("/api/v1/tracks/points?camera=2&bbox=99,199,102,202&" + Window(kT0, kT0 + 10000)));
  ASSERT_EQ(far["tracks"].size(), 1u);
  EXPECT_EQ(far["tracks"][0]["id"], 3);
}

TEST_F(TracksResourceTest, PointsPagesFollowTheLink) {
  std::string target = "/api/v1/tracks/points?step_ms=0&limit=2&" + Window(kT0, kT0 + 10000);
  std::vector<std::pair<std::int64_t, std::int64_t>> seen;
  int pages = 0;
  while (!target.empty() && pages < 10) {
    Response r = Get(target);
    ASSERT_EQ(r.status, 200) << r.body;
    nlohmann::json body = Json(r);
    EXPECT_LE(body["points"].get<int>(), 2);
    for (const auto& t : body["tracks"]) {
      for (const auto& dt : t["dt_ms"]) {
        seen.emplace_back(t["id"].get<std::int64_t>(),
                          t["t0_ms"].get<std::int64_t>() + dt.get<std::int64_t>());
      }
    }
    target = LinkNext(r);
    EXPECT_EQ(target.empty(), body["next_cursor"].is_null());
    if (!target.empty()) {
      EXPECT_THAT(target, HasSubstr("cursor=" + body["next_cursor"].get<std::string>()));
    }
    ++pages;
  }
  EXPECT_EQ(pages, 3);  // 6 points, 2 a page
  using P = std::pair<std::int64_t, std::int64_t>;
  EXPECT_THAT(seen, ElementsAre(P{1, kT0}, P{1, kT0 + 100}, P{1, kT0 + 200}, P{2, kT0 + 1000},
                                P{3, kT0 + 5000}, P{3, kT0 + 6000}));
}

TEST_F(TracksResourceTest, PointsAsNdjsonAndCsv) {
  Response nd = Get("/api/v1/tracks/points?format=ndjson&step_ms=0&" + Window(kT0, kT0 + 10000));
  ASSERT_EQ(nd.status, 200) << nd.body;
  EXPECT_EQ(nd.content_type, "application/x-ndjson");
  std::istringstream lines(nd.body);
  std::vector<std::int64_t> ids;
  for (std::string line; std::getline(lines, line);) {
    nlohmann::json t = nlohmann::json::parse(line);
    ids.push_back(t["id"]);
    EXPECT_EQ(t["x"].size(), t["dt_ms"].size());
  }
  EXPECT_THAT(ids, ElementsAre(1, 2, 3));

  Response csv =
      Get("/api/v1/tracks/points?format=csv&step_ms=0&camera=2&" + Window(kT0, kT0 + 10000));
  ASSERT_EQ(csv.status, 200) << csv.body;
  EXPECT_THAT(csv.content_type, HasSubstr("text/csv"));
  EXPECT_EQ(csv.body,
            "track_id,t_ms,x,y,cov_xx,cov_xy,cov_yy,height,cameras,class\r\n"
            "2," +
                std::to_string(kT0 + 1000) +
                ",-4,-4,0.25,0.0625,0.3333333333333333,,2,unknown\r\n"
                "3," +
                std::to_string(kT0 + 5000) +
                ",100,200,0.25,0.0625,0.3333333333333333,1.6,2,car\r\n"
                "3," +
                std::to_string(kT0 + 6000) +
                ",101,201,0.25,0.0625,0.3333333333333333,1.6,2,car\r\n");
}

TEST_F(TracksResourceTest, MotRowsInWorldCoordinates) {
  // 10 frames a second from `from`: kT0 is frame 1, kT0 + 100 frame 2.
  Response r = Get("/api/v1/tracks/points?format=mot&camera=3&" + Window(kT0, kT0 + 10000));
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_EQ(r.content_type, "text/csv; charset=utf-8; header=absent");
  EXPECT_EQ(r.body,
            "1,1,-1,-1,-1,-1,1,0.5,1.25,0,person\n"
            "2,1,-1,-1,-1,-1,1,1.5,1.25,0,person\n"
            "3,1,-1,-1,-1,-1,1,2.5,1,0,person\n");
  // 5 frames a second from kT0 - 1000: track 1's points fall in frames 6, 6 and 7 (one row per
  // frame and track: the first).
  Response slow = Get("/api/v1/tracks/points?format=mot&fps=5&step_ms=0&camera=3&" +
                      Window(kT0 - 1000, kT0 + 10000));
  ASSERT_EQ(slow.status, 200) << slow.body;
  EXPECT_EQ(slow.body,
            "6,1,-1,-1,-1,-1,1,0.5,1.25,0,person\n"
            "7,1,-1,-1,-1,-1,1,2.5,1,0,person\n");
  // The list and one track export MOT too.
  Response list = Get("/api/v1/tracks?format=mot&camera=2&from=" + std::to_string(kT0));
  ASSERT_EQ(list.status, 200) << list.body;
  EXPECT_EQ(list.body,
            "11,2,-1,-1,-1,-1,1,-4,-4,0,unknown\n"
            "51,3,-1,-1,-1,-1,1,100,200,0,car\n"
            "61,3,-1,-1,-1,-1,1,101,201,0,car\n");
  Response one = Get("/api/v1/tracks/3?format=mot&fps=1&from=" + std::to_string(kT0));
  ASSERT_EQ(one.status, 200) << one.body;
  EXPECT_EQ(one.body, "6,3,-1,-1,-1,-1,1,100,200,0,car\n7,3,-1,-1,-1,-1,1,101,201,0,car\n");
}

TEST_F(TracksResourceTest, PointsRefuseBadParametersByName) {
  const std::string w = Window(kT0, kT0 + 1000);
  const std::string p = "/api/v1/tracks/points?";
  ExpectBadParameter(Get(p + "to=" + std::to_string(kT0)), "from");
  ExpectBadParameter(Get(p + "from=" + std::to_string(kT0)), "to");
  ExpectBadParameter(Get(p + "from=yesterday&to=1"), "from");
  ExpectBadParameter(Get(p + Window(kT0 + 1, kT0)), "from");
  for (std::string step : {"-1", "1.5", "x", "99999999999999"}) {
    ExpectBadParameter(Get(p + w + "&step_ms=" + step), "step_ms");
  }
  for (std::string limit : {"0", "100001", "ten"}) {
    ExpectBadParameter(Get(p + w + "&limit=" + limit), "limit");
  }
  ExpectBadParameter(Get(p + w + "&cursor=t1"), "cursor");  // a list cursor, not a points one
  ExpectBadParameter(Get(p + w + "&cursor=p1"), "cursor");
  ExpectBadParameter(Get(p + w + "&format=geojson"), "format");
  ExpectBadParameter(Get(p + w + "&fps=10"), "fps");  // json has no frames
  for (std::string fps : {"0", "-5", "1001", "nan"}) {
    ExpectBadParameter(Get(p + w + "&format=mot&fps=" + fps), "fps");
  }
  ExpectBadParameter(Get(p + w + "&bbox=1,2,3"), "bbox");
  ExpectBadParameter(Get(p + w + "&camera=0"), "camera");
  ExpectBadParameter(Get(p + w + "&max_points=5"), "max_points");
  ExpectBadParameter(Get(p + w + "&step_ms=1&step_ms=2"), "step_ms");
}

TEST_F(TracksResourceTest, UnknownTrackIsNotFound) {
  for (std::string target : {"/api/v1/tracks/99", "/api/v1/tracks/abc", "/api/v1/tracks/0"}) {
    Response r = Get(target);
    EXPECT_EQ(r.status, 404) << target;
    EXPECT_EQ(r.content_type, "application/problem+json");
    EXPECT_THAT(Json(r)["detail"].get<std::string>(), HasSubstr("no track with id"));
  }
}

// The JSON answers carry exactly the properties their schemas list, every one required; the
// class is one of the schema's ObjectClass names.
TEST_F(TracksResourceTest, AnswersMatchTheirSchemas) {
  const auto& schemas = OpenApiDocument()["components"]["schemas"];
  auto keys = [](const nlohmann::json& object) {
    std::set<std::string> names;
    for (const auto& [k, v] : object.items()) names.insert(k);
    return names;
  };
  auto check = [&](const nlohmann::json& answer, const std::string& schema) {
    SCOPED_TRACE(schema);
    const auto& s = schemas[schema];
    EXPECT_EQ(keys(answer), keys(s["properties"]));
    EXPECT_EQ(std::set<std::string>(s["required"].begin(), s["required"].end()),
              keys(s["properties"]));
    const auto& names = schemas["ObjectClass"]["enum"];
    const std::string cls = answer["class"];
    EXPECT_NE(std::find(names.begin(), names.end(), cls), names.end()) << cls;
  };
  Response list = Get("/api/v1/tracks");
  ASSERT_EQ(list.status, 200);
  const nlohmann::json listed = Json(list);  // kept: a range-for over a temporary's member dangles
  for (const auto& t : listed["tracks"]) check(t, "TrackSummary");
  Response points = Get("/api/v1/tracks/points?" + Window(kT0, kT0 + 10000));
  ASSERT_EQ(points.status, 200);
  const nlohmann::json answered = Json(points);
  for (const auto& t : answered["tracks"]) check(t, "TrackPoints");
  std::set<std::string> names;
  for (const auto& n : schemas["ObjectClass"]["enum"]) names.insert(n.get<std::string>());
  std::set<std::string> want;
  for (int c = 0; c < engine::kObjectClassCount; ++c) {
    want.insert(std::string(engine::ClassName(static_cast<engine::ObjectClass>(c))));
  }
  EXPECT_EQ(names, want);
}

TEST_F(TracksResourceTest, RoutesAreInTheOpenApiDocument) {
  const auto& doc = OpenApiDocument();
  for (const RouteInfo& route : api_.Routes()) {
    if (route.path.rfind("/api/v1/tracks", 0) != 0) continue;
    ASSERT_TRUE(doc["paths"].contains(route.path)) << route.path;
    EXPECT_TRUE(doc["paths"][route.path].contains("get")) << route.path;
  }
  EXPECT_TRUE(doc["paths"].contains("/api/v1/tracks"));
  EXPECT_TRUE(doc["paths"].contains("/api/v1/tracks/{id}"));
  EXPECT_TRUE(doc["paths"].contains("/api/v1/tracks/points"));
}

}  // namespace
}  // namespace campos::api
