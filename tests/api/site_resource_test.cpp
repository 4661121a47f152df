// The site resource without sockets: GET, PUT and its validation, the plan image.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "api/api.hpp"
#include "api/site.hpp"
#include "tests/support/memory_camera_repository.hpp"
#include "tests/support/memory_site_repository.hpp"

namespace campos::api {
namespace {

using nlohmann::json;

class SiteResourceTest : public ::testing::Test {
 protected:
  SiteResourceTest() {
    ApiServices services;
    services.cameras = &cameras_;
    services.site = &site_;
    services.site_coverage = {1.8, 25};
    api_ = std::make_unique<Api>(services, ApiOptions::WithTokens({"t0ken", ""}));
  }

  Response Call(std::string method, std::string target, std::string body = "") {
    Request r;
    r.method = std::move(method);
    r.target = std::move(target);
    r.body = std::move(body);
    r.headers.emplace_back("Content-Type", "application/json");
    r.headers.emplace_back("Authorization", "Bearer t0ken");
    return api_->Handle(r);
  }
  Response Put(const json& body) { return Call("PUT", "/api/v1/site", body.dump()); }

  testing::MemoryCameraRepository cameras_;
  testing::MemorySiteRepository site_;
  std::unique_ptr<Api> api_;
};

TEST_F(SiteResourceTest, AnEmptySiteUntilAreasAreStored) {
  Response r = Call("GET", "/api/v1/site");
  ASSERT_EQ(r.status, 200) << r.body;
  json j = json::parse(r.body);
  EXPECT_EQ(j["areas"], json::array());
  EXPECT_TRUE(j["plan"].is_null());
  EXPECT_TRUE(j["updated_at"].is_null());
  EXPECT_EQ(j["coverage"]["person_height_m"], 1.8);
  EXPECT_EQ(j["coverage"]["min_person_px"], 25.0);
  EXPECT_EQ(Call("GET", "/api/v1/site/plan.png").status, 404);
}

TEST_F(SiteResourceTest, PutReplacesTheAreas) {
  json body = {{"areas",
                {{{"name", "yard"}, {"outline", {{0, 0}, {20, 0}, {20, 15}, {0, 15}}}},
                 {{"name", "hall"}, {"outline", {{30, 0}, {40, 0}, {35, 8.5}}}}}}};
  Response r = Put(body);
  ASSERT_EQ(r.status, 200) << r.body;
  json got = json::parse(Call("GET", "/api/v1/site").body);
  EXPECT_EQ(got["areas"], body["areas"]);
  EXPECT_TRUE(got["updated_at"].is_string());
  ASSERT_EQ(Put({{"areas", json::array()}}).status, 200);
  EXPECT_EQ(json::parse(Call("GET", "/api/v1/site").body)["areas"], json::array());
}

TEST_F(SiteResourceTest, BadAreasAreRefusedNamingTheFieldAndChangeNothing) {
  ASSERT_EQ(Put({{"areas", {{{"name", "yard"}, {"outline", {{0, 0}, {1, 0}, {0, 1}}}}}}}).status,
            200);
  const std::string before = Call("GET", "/api/v1/site").body;
  struct Case {
    json body;
    std::string field;
  };
  const std::vector<Case> cases = {
      {json::array(), ""},
      {{{"areas", "yard"}}, "/areas"},
      {{{"areas", json::array()}, {"extra", 1}}, "/extra"},
      {{{"areas", {{{"name", ""}, {"outline", {{0, 0}, {1, 0}, {0, 1}}}}}}}, "/areas/0/name"},
      {{{"areas", {{{"name", "a"}, {"outline", {{0, 0}, {1, 0}}}}}}}, "/areas/0/outline"},
      {{{"areas", {{{"name", "a"}, {"outline", {{0, 0}, {1, "x"}, {0, 1}}}}}}},
       "/areas/0/outline/1"},
      {{{"areas", {{{"name", "a"}, {"outline", {{0, 0}, {1, 1}, {2, 2}}}}}}}, "/areas/0/outline"},
      {{{"areas", {{{"name", "a"}, {"outline", {{0, 0}, {1e9, 0}, {0, 1}}}}}}},
       "/areas/0/outline/1"},
      {{{"areas",
         {{{"name", "a"}, {"outline", {{0, 0}, {1, 0}, {0, 1}}}},
          {{"name", "a"}, {"outline", {{0, 0}, {1, 0}, {0, 1}}}}}}},
       "/areas/1/name"},
  };
  for (const Case& c : cases) {
    Response r = Put(c.body);
    EXPECT_EQ(r.status, 400) << c.body.dump() << ": " << r.body;
    EXPECT_EQ(json::parse(r.body)["field"], c.field) << c.body.dump() << ": " << r.body;
  }
  EXPECT_EQ(Call("PUT", "/api/v1/site", "{not json").status, 400);
  EXPECT_EQ(Call("GET", "/api/v1/site").body, before);
}

TEST_F(SiteResourceTest, PutNeedsTheToken) {
  Request r;
  r.method = "PUT";
  r.target = "/api/v1/site";
  r.body = R"({"areas":[]})";
  r.headers.emplace_back("Content-Type", "application/json");
  EXPECT_EQ(api_->Handle(r).status, 401);
}

TEST_F(SiteResourceTest, ThePlanIsServedWithItsPlacement) {
  SitePlan plan;
  plan.metres_per_px = 0.05;
  plan.anchor_px = {0, 0};
  plan.anchor_m = {-10.0125, 25.0125};
  plan.width_px = 800;
  plan.height_px = 700;
  plan.source = "a test";
  ASSERT_TRUE(site_.PutPlan(plan, std::string("\x89PNG\r\n\x1a\n....", 12)).ok());
  json j = json::parse(Call("GET", "/api/v1/site").body);
  EXPECT_EQ(j["plan"]["image"], "/api/v1/site/plan.png");
  EXPECT_EQ(j["plan"]["anchor_world"], json({-10.0125, 25.0125}));
  EXPECT_EQ(j["plan"]["width_px"], 800);
  Response png = Call("GET", "/api/v1/site/plan.png");
  ASSERT_EQ(png.status, 200);
  EXPECT_EQ(png.content_type, "image/png");
  EXPECT_EQ(png.body.size(), 12u);
}

}  // namespace
}  // namespace campos::api
