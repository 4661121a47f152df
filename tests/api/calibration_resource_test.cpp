// The calibration resource without sockets: upload and its validation, the active one, history,
// activation, and solving from control points and vanishing lines, against the in-memory
// repositories and a fake LiveView.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <set>

#include "api/api.hpp"
#include "api/calibration_json.hpp"
#include "api/live_view.hpp"
#include "engine/calib/camera_model.hpp"
#include "tests/support/memory_calibration_repository.hpp"
#include "tests/support/memory_camera_repository.hpp"

namespace campos::api {
namespace {

using engine::calib::Calibration;
using nlohmann::json;
using ::testing::HasSubstr;

// Answers only FrameSize: the frames of the cameras in `sizes`.
class FakeLiveView final : public LiveView {
 public:
  engine::Result<CameraStatus> Status(std::int64_t) const override {
    return engine::NotFound("not in this test");
  }
  engine::Result<std::string> SnapshotJpeg(std::int64_t, bool) const override {
    return engine::NotFound("not in this test");
  }
  std::optional<std::pair<int, int>> FrameSize(std::int64_t camera_id) const override {
    auto it = sizes.find(camera_id);
    if (it == sizes.end()) return std::nullopt;
    return it->second;
  }
  std::string PrometheusMetrics() const override { return ""; }

  std::map<std::int64_t, std::pair<int, int>> sizes;
};

// The true camera of the synthetic scenes: 1280x720, f 1000 px, 7 m up, looking down across the
// ground at 45 degrees of yaw (so that both ground vanishing points are finite).
Calibration TrueCalibration() {
  Calibration c;
  c.camera.image_size = {1280, 720};
  c.camera.intrinsics = {1000, 1000, 639.5, 359.5, 0};
  const Eigen::Vector3d centre(-12, -9, 7);
  c.camera.rotation = engine::calib::LookAtRotation(centre, {3, 6, 0});
  c.camera.translation = -c.camera.rotation * centre;
  c.source = "truth";
  return c;
}

Eigen::Vector2d Pixel(const Eigen::Vector3d& world) {
  auto p = TrueCalibration().camera.Project(world);
  EXPECT_TRUE(p.ok());
  EXPECT_GE(p->x(), 0);
  EXPECT_LT(p->x(), 1280);
  EXPECT_GE(p->y(), 0);
  EXPECT_LT(p->y(), 720);
  return *p;
}

// Ground control points on a 4 x 4 grid, 2 m apart, projected through the true camera.
json GroundCorrespondences() {
  json points = json::array();
  for (int i = 0; i < 4; ++i) {
    for (int j = 0; j < 4; ++j) {
      Eigen::Vector3d w(2.0 * i, 2.0 * j, 0);
      Eigen::Vector2d px = Pixel(w);
      points.push_back({{"u", px.x()},
                        {"v", px.y()},
                        {"x", w.x()},
                        {"y", w.y()},
                        {"z", 0},
                        {"name", "p" + std::to_string(i) + std::to_string(j)}});
    }
  }
  return points;
}

json Segment(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  Eigen::Vector2d pa = Pixel(a);
  Eigen::Vector2d pb = Pixel(b);
  return {pa.x(), pa.y(), pb.x(), pb.y()};
}

// Lines along X and Y on the ground around the world origin, the origin's pixel and a 4 m
// reference along X: the `campos calibrate vanishing --lines` file.
json VanishingLines() {
  json x = json::array();
  json y = json::array();
  for (int k = 0; k < 3; ++k) {
    x.push_back(Segment({0, 2.0 * k, 0}, {4, 2.0 * k, 0}));
    y.push_back(Segment({2.0 * k, 0, 0}, {2.0 * k, 4, 0}));
  }
  Eigen::Vector2d origin = Pixel({0, 0, 0});
  Eigen::Vector2d end = Pixel({4, 0, 0});
  return {{"x", x},
          {"y", y},
          {"origin_px", {origin.x(), origin.y()}},
          {"reference",
           {{"axis", "x"},
            {"segment_px", {{origin.x(), origin.y()}, {end.x(), end.y()}}},
            {"length_m", 4}}}};
}

const json kSize = {{"width", 1280}, {"height", 720}};

class CalibrationResourceTest : public ::testing::Test {
 protected:
  CalibrationResourceTest() {
    camera_id_ = cameras_.Create({"lobby", "sim://demo", true, "", {}})->id;
    ApiServices services;
    services.cameras = &cameras_;
    services.calibrations = &calibrations_;
    services.live = &live_;
    api_ = std::make_unique<Api>(services, ApiOptions{});
  }

  Response Call(std::string method, std::string target, std::string body = "") {
    Request r;
    r.method = std::move(method);
    r.target = std::move(target);
    r.body = std::move(body);
    r.headers.emplace_back("Content-Type", "application/json");
    return api_->Handle(r);
  }

  std::string Base() const { return "/api/v1/cameras/" + std::to_string(camera_id_); }
  Response Put(const json& body) { return Call("PUT", Base() + "/calibration", body.dump()); }
  Response Solve(const json& body) {
    return Call("POST", Base() + "/calibration/solve", body.dump());
  }

  static json Json(const Response& r) { return json::parse(r.body); }

  // A 422 problem naming `field`; returns the body.
  static json Expect422(const Response& r, const std::string& field) {
    EXPECT_EQ(r.status, 422) << r.body;
    EXPECT_EQ(r.content_type, "application/problem+json");
    json j = Json(r);
    EXPECT_EQ(j["status"], 422);
    EXPECT_EQ(j["type"], "urn:campos:problem:unprocessable");
    EXPECT_EQ(j["field"], field) << r.body;
    EXPECT_TRUE(j["detail"].is_string());
    return j;
  }

  std::size_t Versions() { return calibrations_.History(camera_id_)->size(); }

  testing::MemoryCameraRepository cameras_;
  testing::MemoryCalibrationRepository calibrations_{&cameras_};
  FakeLiveView live_;
  std::int64_t camera_id_ = 0;
  std::unique_ptr<Api> api_;
};

TEST_F(CalibrationResourceTest, UploadStoresAnActiveVersion) {
  Response r = Put(CalibrationToJson(TrueCalibration()));
  ASSERT_EQ(r.status, 201) << r.body;
  json j = Json(r);
  EXPECT_EQ(j["camera_id"], camera_id_);
  EXPECT_EQ(j["version"], 1);
  EXPECT_EQ(j["active"], true);
  EXPECT_EQ(j["method"], "upload");
  EXPECT_TRUE(j["created_at"].is_string());
  EXPECT_EQ(j["calibration"]["intrinsics"]["fx"], 1000.0);

  Response got = Call("GET", Base() + "/calibration");
  ASSERT_EQ(got.status, 200) << got.body;
  EXPECT_EQ(Json(got)["version"], 1);
  EXPECT_EQ(Json(got)["calibration"], j["calibration"]);
  EXPECT_FALSE(Json(got).contains("quality"));  // an upload has no report

  ASSERT_EQ(Put(CalibrationToJson(TrueCalibration())).status, 201);
  EXPECT_EQ(Json(Call("GET", Base() + "/calibration"))["version"], 2);
}

TEST_F(CalibrationResourceTest, NoCalibrationYetIsANotFoundThatSaysWhatToDo) {
  Response r = Call("GET", Base() + "/calibration");
  EXPECT_EQ(r.status, 404);
  EXPECT_THAT(Json(r)["detail"].get<std::string>(), HasSubstr("has no active calibration"));
  EXPECT_THAT(Json(r)["detail"].get<std::string>(), HasSubstr("PUT"));
}

TEST_F(CalibrationResourceTest, UnknownCameraIsNotFoundEverywhere) {
  const std::string other = "/api/v1/cameras/999/calibration";
  const std::string body = CalibrationToJson(TrueCalibration()).dump();
  for (const Response& r : {Call("PUT", other, body), Call("GET", other),
                            Call("GET", other + "/history"), Call("POST", other + "/1/activate"),
                            Call("POST", other + "/solve",
                                 json{{"method", "points"},
                                      {"image_size", kSize},
                                      {"correspondences", GroundCorrespondences()}}
                                     .dump()),
                            Call("PUT", "/api/v1/cameras/abc/calibration", body)}) {
    EXPECT_EQ(r.status, 404) << r.body;
    EXPECT_THAT(Json(r)["detail"].get<std::string>(), HasSubstr("no camera with id"));
  }
}

TEST_F(CalibrationResourceTest, ANonRotationIsRefusedNamingTheRotation) {
  json scaled = CalibrationToJson(TrueCalibration());
  for (auto& row : scaled["camera_from_world"]["rotation"]) {
    for (auto& v : row) v = v.get<double>() * 1.01;
  }
  json p = Expect422(Put(scaled), "/camera_from_world/rotation");
  EXPECT_THAT(p["detail"].get<std::string>(), HasSubstr("not a rotation"));

  json reflected = CalibrationToJson(TrueCalibration());
  for (auto& v : reflected["camera_from_world"]["rotation"][2]) v = -v.get<double>();
  p = Expect422(Put(reflected), "/camera_from_world/rotation");
  EXPECT_THAT(p["detail"].get<std::string>(), HasSubstr("determinant -1"));
  EXPECT_EQ(Versions(), 0u);
}

TEST_F(CalibrationResourceTest, ANonPositiveFocalIsRefused) {
  for (double fx : {0.0, -800.0}) {
    json c = CalibrationToJson(TrueCalibration());
    c["intrinsics"]["fx"] = fx;
    json p = Expect422(Put(c), "/intrinsics/fx");
    EXPECT_THAT(p["detail"].get<std::string>(), HasSubstr("positive"));
  }
  json c = CalibrationToJson(TrueCalibration());
  c["intrinsics"]["fy"] = -1;
  Expect422(Put(c), "/intrinsics/fy");
  EXPECT_EQ(Versions(), 0u);
}

// JSON has no NaN: a non-finite number arrives as null (how campos writes one) or as a literal
// beyond double's range.
TEST_F(CalibrationResourceTest, NonFiniteValuesAreRefused) {
  json c = CalibrationToJson(TrueCalibration());
  c["intrinsics"]["cx"] = nullptr;
  Expect422(Put(c), "/intrinsics/cx");

  c = CalibrationToJson(TrueCalibration());
  c["camera_from_world"]["translation_m"][1] = nullptr;
  Expect422(Put(c), "/camera_from_world/translation_m/1");

  std::string text = CalibrationToJson(TrueCalibration()).dump();
  const std::string fy = "\"fy\":1000.0";
  ASSERT_NE(text.find(fy), std::string::npos) << text;
  text.replace(text.find(fy), fy.size(), "\"fy\":1e999");
  Response r = Call("PUT", Base() + "/calibration", text);
  json p = Expect422(r, "/intrinsics/fy");
  EXPECT_THAT(p["detail"].get<std::string>(), HasSubstr("finite"));

  text = CalibrationToJson(TrueCalibration()).dump();
  const std::string tz = "\"translation_m\":[";
  const std::size_t first = text.find(tz) + tz.size();
  text.replace(first, text.find(',', first) - first, "-2e400");  // the first component
  p = Expect422(Call("PUT", Base() + "/calibration", text), "/camera_from_world/translation_m/0");
  EXPECT_THAT(p["detail"].get<std::string>(), HasSubstr("not a finite number"));

  c = CalibrationToJson(TrueCalibration());
  c["camera_from_world"]["rotation"][0][0] = nullptr;
  Expect422(Put(c), "/camera_from_world/rotation/0/0");
  EXPECT_EQ(Versions(), 0u);

  // Inside a string the same characters are text.
  c = CalibrationToJson(TrueCalibration());
  c["source"] = "survey 1e999, -7e5000";
  Response ok = Put(c);
  ASSERT_EQ(ok.status, 201) << ok.body;
  EXPECT_EQ(Json(ok)["calibration"]["source"], "survey 1e999, -7e5000");
}

TEST_F(CalibrationResourceTest, ImageSizeMustBePositiveAndMatchTheCamerasFrames) {
  json c = CalibrationToJson(TrueCalibration());
  c["image_size"]["width"] = 0;
  Expect422(Put(c), "/image_size/width");

  live_.sizes[camera_id_] = {768, 576};
  json p = Expect422(Put(CalibrationToJson(TrueCalibration())), "/image_size");
  EXPECT_THAT(p["detail"].get<std::string>(), HasSubstr("768x576"));
  EXPECT_THAT(p["detail"].get<std::string>(), HasSubstr("1280x720"));
  EXPECT_EQ(Versions(), 0u);

  live_.sizes[camera_id_] = {1280, 720};
  EXPECT_EQ(Put(CalibrationToJson(TrueCalibration())).status, 201);
}

TEST_F(CalibrationResourceTest, ARefusedUploadLeavesTheActiveOneInPlace) {
  ASSERT_EQ(Put(CalibrationToJson(TrueCalibration())).status, 201);
  json bad = CalibrationToJson(TrueCalibration());
  bad["intrinsics"]["fx"] = -1;
  Expect422(Put(bad), "/intrinsics/fx");
  EXPECT_EQ(Call("PUT", Base() + "/calibration", "{not json").status, 400);
  EXPECT_EQ(Versions(), 1u);
  EXPECT_EQ(Json(Call("GET", Base() + "/calibration"))["version"], 1);
}

TEST_F(CalibrationResourceTest, HistoryIsNewestFirstAndActivateRollsBack) {
  Calibration a = TrueCalibration();
  Calibration b = TrueCalibration();
  b.camera.intrinsics.fx = b.camera.intrinsics.fy = 1100;
  ASSERT_EQ(Put(CalibrationToJson(a)).status, 201);
  ASSERT_EQ(Put(CalibrationToJson(b)).status, 201);

  Response h = Call("GET", Base() + "/calibration/history");
  ASSERT_EQ(h.status, 200) << h.body;
  json history = Json(h);
  EXPECT_EQ(history["active_version"], 2);
  ASSERT_EQ(history["calibrations"].size(), 2u);
  EXPECT_EQ(history["calibrations"][0]["version"], 2);
  EXPECT_EQ(history["calibrations"][0]["active"], true);
  EXPECT_EQ(history["calibrations"][1]["version"], 1);
  EXPECT_EQ(history["calibrations"][1]["active"], false);

  Response back = Call("POST", Base() + "/calibration/1/activate");
  ASSERT_EQ(back.status, 200) << back.body;
  EXPECT_EQ(Json(back)["version"], 1);
  EXPECT_EQ(Json(back)["active"], true);
  json active = Json(Call("GET", Base() + "/calibration"));
  EXPECT_EQ(active["version"], 1);
  EXPECT_EQ(active["calibration"]["intrinsics"]["fx"], 1000.0);
  history = Json(Call("GET", Base() + "/calibration/history"));
  EXPECT_EQ(history["active_version"], 1);
  EXPECT_EQ(history["calibrations"][0]["active"], false);

  for (const char* version : {"3", "0", "x"}) {
    Response missing = Call("POST", Base() + "/calibration/" + std::string(version) + "/activate");
    EXPECT_EQ(missing.status, 404) << version << ": " << missing.body;
  }
  EXPECT_EQ(Json(Call("GET", Base() + "/calibration"))["version"], 1);
}

// The camera list says which calibration is active, so that a client asks only for those that
// exist; its cached answer changes with every activation.
TEST_F(CalibrationResourceTest, TheCameraListSaysWhichCalibrationIsActive) {
  auto list = [&] { return Call("GET", "/api/v1/cameras"); };
  auto etag = [](const Response& r) {
    for (const auto& [k, v] : r.headers) {
      if (k == "ETag") return v;
    }
    return std::string();
  };
  Response none = list();
  ASSERT_EQ(none.status, 200) << none.body;
  EXPECT_TRUE(Json(none)["cameras"][0]["calibration_version"].is_null()) << none.body;
  EXPECT_TRUE(Json(Call("GET", Base()))["calibration_version"].is_null());

  ASSERT_EQ(Put(CalibrationToJson(TrueCalibration())).status, 201);
  Response one = list();
  EXPECT_EQ(Json(one)["cameras"][0]["calibration_version"], 1) << one.body;
  EXPECT_NE(etag(one), etag(none));
  EXPECT_EQ(Json(Call("GET", Base()))["calibration_version"], 1);

  ASSERT_EQ(Put(CalibrationToJson(TrueCalibration())).status, 201);
  ASSERT_EQ(Call("POST", Base() + "/calibration/1/activate").status, 200);
  Response back = list();
  EXPECT_EQ(Json(back)["cameras"][0]["calibration_version"], 1) << back.body;
  EXPECT_NE(etag(back), etag(one));
  // A stored version that is not activated changes nothing in the list.
  ASSERT_EQ(Call("POST", Base() + "/calibration/solve",
                 json{{"method", "points"},
                      {"image_size", kSize},
                      {"correspondences", GroundCorrespondences()}}
                     .dump())
                .status,
            200);
  EXPECT_EQ(list().body, back.body);
}

TEST_F(CalibrationResourceTest, SolvePointsRecoversTheCameraAndAppliesOnlyWhenAsked) {
  json request = {
      {"method", "points"}, {"image_size", kSize}, {"correspondences", GroundCorrespondences()}};
  Response r = Solve(request);
  ASSERT_EQ(r.status, 200) << r.body;
  json j = Json(r);
  EXPECT_EQ(j["applied"], false);
  EXPECT_FALSE(j.contains("version"));
  EXPECT_EQ(Versions(), 0u);  // not applied: nothing stored
  EXPECT_LT(j["quality"]["rms_px"].get<double>(), 1e-3);
  EXPECT_TRUE(j["summary"]["message"].is_string());
  EXPECT_EQ(j["quality"]["points"].size(), 16u);

  std::vector<FieldError> errors;
  auto solved = ParseCalibration(j["calibration"], &errors);
  ASSERT_TRUE(solved) << j["calibration"].dump();
  const Calibration truth = TrueCalibration();
  EXPECT_NEAR(solved->camera.intrinsics.fx, 1000, 0.5);
  EXPECT_LT(engine::calib::RotationAngleDegrees(solved->camera.rotation, truth.camera.rotation),
            0.01);
  EXPECT_LT((solved->camera.Centre() - truth.camera.Centre()).norm(), 0.01);

  request["apply"] = true;
  r = Solve(request);
  ASSERT_EQ(r.status, 200) << r.body;
  j = Json(r);
  EXPECT_EQ(j["applied"], true);
  EXPECT_EQ(j["version"], 1);
  json active = Json(Call("GET", Base() + "/calibration"));
  EXPECT_EQ(active["version"], 1);
  EXPECT_EQ(active["method"], "points");
  EXPECT_EQ(active["calibration"], j["calibration"]);
  EXPECT_EQ(active["quality"], j["quality"]);  // the report is kept with it
  EXPECT_EQ(active["summary"], j["summary"]);
  // So are its inputs, for re-editing: the request as sent, without apply.
  json inputs = request;
  inputs.erase("apply");
  EXPECT_EQ(active["inputs"], inputs);
  EXPECT_FALSE(j.contains("inputs"));  // the solve's own answer does not repeat them
}

TEST_F(CalibrationResourceTest, SolvePointsWithKnownIntrinsicsAndCheckPoints) {
  Calibration intrinsics = TrueCalibration();
  intrinsics.camera.rotation = Eigen::Matrix3d::Identity();  // the pose is ignored
  intrinsics.camera.translation = Eigen::Vector3d(0, 0, 5);
  json points = GroundCorrespondences();
  json check = json::array();
  for (const Eigen::Vector3d& w : {Eigen::Vector3d(1, 1, 0), Eigen::Vector3d(3, 5, 0)}) {
    Eigen::Vector2d px = Pixel(w);
    check.push_back({{"u", px.x()}, {"v", px.y()}, {"x", w.x()}, {"y", w.y()}, {"z", 0}});
  }
  Response r = Solve({{"method", "points"},
                      {"image_size", kSize},
                      {"correspondences", points},
                      {"intrinsics", CalibrationToJson(intrinsics)},
                      {"ransac", true},
                      {"check", check}});
  ASSERT_EQ(r.status, 200) << r.body;
  json j = Json(r);
  ASSERT_EQ(j["quality"]["points"].size(), 2u);  // the report is over the check points
  EXPECT_EQ(j["quality"]["points"][0]["name"], "#0");
  EXPECT_LT(j["quality"]["rms_ground_m"].get<double>(), 1e-3);
  EXPECT_NEAR(j["calibration"]["camera_centre_m"][2].get<double>(), 7, 1e-3);
}

TEST_F(CalibrationResourceTest, SolveVanishingRecoversTheCamera) {
  json request = {{"method", "vanishing"},
                  {"image_size", kSize},
                  {"lines", VanishingLines()},
                  {"segments",
                   {{{"a_px", {Pixel({0, 4, 0}).x(), Pixel({0, 4, 0}).y()}},
                     {"b_px", {Pixel({4, 4, 0}).x(), Pixel({4, 4, 0}).y()}},
                     {"length_m", 4},
                     {"name", "far kerb"}}}},
                  {"apply", true}};
  Response r = Solve(request);
  ASSERT_EQ(r.status, 200) << r.body;
  json j = Json(r);
  EXPECT_EQ(j["vanishing"]["vanishing_points"].size(), 2u) << j["vanishing"].dump();
  EXPECT_NEAR(j["calibration"]["intrinsics"]["fx"].get<double>(), 1000, 0.5);
  const Eigen::Vector3d centre = TrueCalibration().camera.Centre();
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(j["calibration"]["camera_centre_m"][k].get<double>(), centre[k], 0.01) << k;
  }
  bool measured = false;
  for (const auto& s : j["quality"]["segments"]) {
    if (s["name"] == "far kerb") {
      measured = true;
      EXPECT_NEAR(s["measured_m"].get<double>(), 4, 0.01);
    }
  }
  EXPECT_TRUE(measured) << j["quality"].dump();
  EXPECT_EQ(j["applied"], true);
  json active = Json(Call("GET", Base() + "/calibration"));
  EXPECT_EQ(active["method"], "vanishing");
  EXPECT_TRUE(active.contains("vanishing"));
}

TEST_F(CalibrationResourceTest, ADegenerateSolveIs422AndStoresNothing) {
  json three = GroundCorrespondences();
  three.erase(three.begin() + 3, three.end());
  json p = Expect422(Solve({{"method", "points"},
                            {"image_size", kSize},
                            {"correspondences", three},
                            {"apply", true}}),
                     "/correspondences");
  EXPECT_THAT(p["detail"].get<std::string>(), HasSubstr("at least"));

  json lines = VanishingLines();
  lines["y"] = lines["x"];  // both sets along X: one vanishing point, no focal length
  p = Expect422(
      Solve({{"method", "vanishing"}, {"image_size", kSize}, {"lines", lines}, {"apply", true}}),
      "/lines");
  EXPECT_THAT(p["detail"].get<std::string>(), HasSubstr("the solver failed"));
  EXPECT_EQ(Versions(), 0u);
}

// Found by tests/fuzz/fuzz_rest_api: a refinement the data leads to a negative focal length was
// answered 500 (the solver's internal error); it is a 422 like any solve the data cannot give.
TEST_F(CalibrationResourceTest, ASolveTheDataLeadsAstrayIs422) {
  const double rows[8][5] = {{384.683, 481.884, 0, 0, 0}, {774.891, 365.561, 0, 0, 2},
                             {602.246, 417.87, 0, 4, 0},  {600.974, 316.384, 0, 4, 2},
                             {900.276, 417.87, 4, 0, 0},  {909.18, 316.384, 4, 0, 2},
                             {7376.04, 369.727, 4, 4, 0}, {740.323, 279.762, 4, 4, 2}};
  json points = json::array();
  for (const auto& r : rows) {
    points.push_back({{"u", r[0]}, {"v", r[1]}, {"x", r[2]}, {"y", r[3]}, {"z", r[4]}});
  }
  const json body = {
      {"method", "points"}, {"image_size", kSize}, {"correspondences", points}, {"apply", true}};
  json p = Expect422(Solve(body), "/correspondences");
  EXPECT_THAT(p["detail"].get<std::string>(), HasSubstr("no valid camera fits the points"));
  EXPECT_EQ(Versions(), 0u);
}

TEST_F(CalibrationResourceTest, BadSolveRequestsNameTheField) {
  Expect422(Solve({{"image_size", kSize}}), "/method");
  Expect422(Solve({{"method", "magic"}, {"image_size", kSize}}), "/method");
  Expect422(Solve({{"method", "points"}, {"correspondences", GroundCorrespondences()}}),
            "/image_size");
  Expect422(Solve({{"method", "points"}, {"image_size", kSize}}), "/correspondences");
  json points = GroundCorrespondences();
  points[2]["u"] = "left";
  Expect422(Solve({{"method", "points"}, {"image_size", kSize}, {"correspondences", points}}),
            "/correspondences/2/u");
  Expect422(Solve({{"method", "vanishing"},
                   {"image_size", kSize},
                   {"lines", VanishingLines()},
                   {"ransac", true}}),
            "/ransac");
  json lines = VanishingLines();
  lines.erase("origin_px");
  Expect422(Solve({{"method", "vanishing"}, {"image_size", kSize}, {"lines", lines}}),
            "/lines/origin_px");
  Expect422(Solve({{"method", "points"},
                   {"image_size", kSize},
                   {"correspondences", GroundCorrespondences()},
                   {"apply", "yes"}}),
            "/apply");
  live_.sizes[camera_id_] = {768, 576};
  Expect422(Solve({{"method", "points"},
                   {"image_size", kSize},
                   {"correspondences", GroundCorrespondences()},
                   {"apply", true}}),
            "/image_size");
  EXPECT_EQ(Versions(), 0u);
}

// Every calibration route is in the OpenAPI document, and every calibration path there is served.
TEST_F(CalibrationResourceTest, OpenApiDescribesEveryCalibrationRoute) {
  const nlohmann::ordered_json& doc = OpenApiDocument();
  std::set<std::string> documented;
  for (const auto& [path, item] : doc["paths"].items()) {
    if (path.find("/calibration") == std::string::npos) continue;
    for (const auto& [method, op] : item.items()) {
      if (method == "parameters") continue;
      std::string upper = method;
      for (char& ch : upper) ch = static_cast<char>(std::toupper(static_cast<unsigned char>(ch)));
      documented.insert(upper + " " + path);
    }
  }
  std::set<std::string> served;
  for (const RouteInfo& route : api_->Routes()) {
    if (route.path.find("/calibration") == std::string::npos) continue;
    for (const std::string& method : route.methods) served.insert(method + " " + route.path);
  }
  EXPECT_EQ(served.size(), 5u);
  EXPECT_EQ(documented, served);
  // A stored calibration's answer carries the properties its schema lists.
  ASSERT_EQ(Put(CalibrationToJson(TrueCalibration())).status, 201);
  json stored = Json(Call("GET", Base() + "/calibration"));
  const auto& schema = doc["components"]["schemas"]["StoredCalibration"];
  for (const auto& key : schema["required"]) EXPECT_TRUE(stored.contains(key)) << key;
  for (const auto& [key, value] : stored.items()) {
    EXPECT_TRUE(schema["properties"].contains(key)) << key;
  }
}

}  // namespace
}  // namespace campos::api
