#include "api/camera.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

namespace campos::api {
namespace {

using ::testing::ElementsAre;
using ::testing::Field;
using ::testing::HasSubstr;

class AcceptedUrl : public ::testing::TestWithParam<const char*> {};

TEST_P(AcceptedUrl, IsValid) {
  engine::Status s = ValidateCameraUrl(GetParam());
  EXPECT_TRUE(s.ok()) << GetParam() << ": " << s.message();
}

INSTANTIATE_TEST_SUITE_P(
    Sources, AcceptedUrl,
    ::testing::Values("rtsp://10.0.0.7/stream1", "rtsp://user:pa%40ss@cam.local:554/h264?x=1",
                      "RTSP://CAM/1", "rtsps://cam.example.org:322/live", "http://10.0.0.3/mjpg",
                      "https://cam.example.org/video.mjpg", "rtsp://[fe80::1]:8554/s",
                      "rtsp://[::1]/s", "file:///var/video/lobby.mp4", "file:clips/a.mp4",
                      "file://localhost/var/a.mp4", "v4l2:///dev/video0",
                      "v4l2:///dev/video12?width=1280&height=720&fps=30", "/dev/video2",
                      "frames/%06d.jpg", "frames/%06d.jpg?fps=10", "/data/seq/img%d.PNG",
                      "shots/100%%/%04d.png", "sim://demo", "sim://scenes/yard.json?seed=3"));

class RejectedUrl : public ::testing::TestWithParam<std::pair<const char*, const char*>> {};

TEST_P(RejectedUrl, SaysWhy) {
  engine::Status s = ValidateCameraUrl(GetParam().first);
  ASSERT_FALSE(s.ok()) << GetParam().first;
  EXPECT_EQ(s.code(), engine::StatusCode::kInvalidArgument);
  EXPECT_THAT(s.message(), HasSubstr(GetParam().second)) << GetParam().first;
}

INSTANTIATE_TEST_SUITE_P(
    Sources, RejectedUrl,
    ::testing::Values(
        std::pair{"", "must not be empty"}, std::pair{"ftp://host/a", "not a supported source"},
        std::pair{"rtsp://", "needs a host"}, std::pair{"rtsp:///path", "needs a host"},
        std::pair{"rtsp://cam:0/s", "port must be"},
        std::pair{"rtsp://cam:65536/s", "port must be"},
        std::pair{"rtsp://cam:http/s", "port must be"}, std::pair{"rtsp://cam:/s", "empty port"},
        std::pair{"rtsp://[fe80::1/s", "missing its ']'"},
        std::pair{"http://ca$m/x", "invalid character"},
        std::pair{"rtsp://cam/a b", "spaces or control"},
        std::pair{"rtsp://cam/\x01", "spaces or control"},
        std::pair{"file://", "file:///absolute/path"},
        std::pair{"file://videos/a.mp4", "file:///absolute/path"},
        std::pair{"v4l2://video0", "must name a device"},
        std::pair{"v4l2:///dev/sda", "must name a device"},
        std::pair{"/dev/sda", "not a supported source"},
        std::pair{"/dev/video", "not a supported source"},
        std::pair{"frames/%06d.txt", "not a supported source"},
        std::pair{"frames/%s.jpg", "not a supported source"},
        std::pair{"frames/%d/%d.jpg", "not a supported source"},
        std::pair{"frames/plain.jpg", "not a supported source"},
        std::pair{"sim://", "must name a scene"}, std::pair{"lobby", "not a supported source"}));

TEST(CameraUrl, LengthIsBounded) {
  std::string url = "rtsp://cam/" + std::string(kMaxCameraUrlBytes, 'a');
  EXPECT_THAT(ValidateCameraUrl(url).message(), HasSubstr("at most 2048 bytes"));
}

TEST(ParseCameraCreate, FillsDefaults) {
  std::vector<FieldError> errors;
  auto create =
      ParseCameraCreate(nlohmann::json::parse(R"({"name":"lobby","url":"sim://demo"})"), &errors);
  ASSERT_TRUE(create.has_value());
  EXPECT_TRUE(errors.empty());
  EXPECT_EQ(create->name, "lobby");
  EXPECT_EQ(create->url, "sim://demo");
  EXPECT_TRUE(create->enabled);
  EXPECT_EQ(create->description, "");
}

TEST(ParseCameraCreate, ReportsEveryFieldAtFault) {
  std::vector<FieldError> errors;
  auto create = ParseCameraCreate(
      nlohmann::json::parse(R"({"name":3,"enabled":"yes","colour":"red","id":9})"), &errors);
  EXPECT_FALSE(create.has_value());
  std::vector<std::string> fields;
  for (const FieldError& e : errors) fields.push_back(e.field);
  std::sort(fields.begin(), fields.end());
  EXPECT_THAT(fields, ElementsAre("/colour", "/enabled", "/id", "/name", "/url"));
}

TEST(ParseCameraCreate, RejectsNonObjects) {
  for (const char* body : {"[]", "\"camera\"", "12", "null", "true"}) {
    std::vector<FieldError> errors;
    EXPECT_FALSE(ParseCameraCreate(nlohmann::json::parse(body), &errors).has_value()) << body;
    EXPECT_THAT(errors, ElementsAre(Field(&FieldError::field, ""))) << body;
  }
}

TEST(ParseCameraCreate, ChecksNameText) {
  struct Case {
    std::string name;
    const char* why;
  };
  for (const Case& c :
       {Case{"", "must not be empty"}, Case{"   ", "must not be empty"},
        Case{" lobby", "start or end with a space"}, Case{"lobby\n", "control characters"},
        Case{std::string(kMaxCameraNameBytes + 1, 'n'), "at most 128 bytes"}}) {
    std::vector<FieldError> errors;
    nlohmann::json body = {{"name", c.name}, {"url", "sim://demo"}};
    EXPECT_FALSE(ParseCameraCreate(body, &errors).has_value()) << c.name;
    ASSERT_EQ(errors.size(), 1u) << c.name;
    EXPECT_EQ(errors[0].field, "/name");
    EXPECT_THAT(errors[0].detail, HasSubstr(c.why));
  }
  std::vector<FieldError> errors;
  nlohmann::json unicode = {{"name", "Eingang Süd – Kamera 2"}, {"url", "sim://demo"}};
  EXPECT_TRUE(ParseCameraCreate(unicode, &errors).has_value());
}

TEST(ParseCameraPatch, OnlyPresentFields) {
  std::vector<FieldError> errors;
  auto patch = ParseCameraPatch(nlohmann::json::parse(R"({"enabled":false})"), &errors);
  ASSERT_TRUE(patch.has_value());
  EXPECT_EQ(patch->enabled, false);
  EXPECT_FALSE(patch->name.has_value());
  EXPECT_FALSE(patch->url.has_value());
  EXPECT_FALSE(patch->empty());

  auto empty = ParseCameraPatch(nlohmann::json::object(), &errors);
  ASSERT_TRUE(empty.has_value());
  EXPECT_TRUE(empty->empty());
}

TEST(ParseCameraPatch, RejectsNullAndReadOnly) {
  std::vector<FieldError> errors;
  auto patch = ParseCameraPatch(nlohmann::json::parse(R"({"url":null,"created_at":"x"})"), &errors);
  EXPECT_FALSE(patch.has_value());
  ASSERT_EQ(errors.size(), 2u);
}

TEST(CameraToJson, HasEveryField) {
  Camera c{5, "gate", "rtsp://cam/1", false, "north gate", 1765516833120, 1765516834000, {}};
  nlohmann::ordered_json j = CameraToJson(c);
  EXPECT_EQ(
      j.dump(),
      R"({"id":5,"name":"gate","url":"rtsp://cam/1","enabled":false,"description":"north gate",)"
      R"("options":{"detector":"hybrid","model":"ours","shadow":"both","grey":false,)"
      R"("max_range_m":0.0,"detect_fps":0.0,"analysis_long_side":800},)"
      R"("created_at":"2025-12-12T05:20:33.120Z","updated_at":"2025-12-12T05:20:34.000Z"})");
}

TEST(CameraToJson, ShowsTheUrlMaskedNeverThePassword) {
  Camera c;
  c.url = "rtsp://admin:p%40ss@10.0.0.5/stream";
  EXPECT_EQ(CameraToJson(c)["url"], "rtsp://admin:***@10.0.0.5/stream");
  c.url = "rtsp://admin@10.0.0.5/stream";
  EXPECT_EQ(CameraToJson(c)["url"], "rtsp://admin@10.0.0.5/stream");
}

TEST(ValidateCameraUrl, AnAtAfterTheHostIsRefusedWithoutRepeatingTheUrl) {
  // A password with a raw '/' ends the host early: its rest would sit in the path, unmasked.
  engine::Status s = ValidateCameraUrl("rtsp://admin:12/34@10.0.0.5/stream");
  ASSERT_FALSE(s.ok());
  EXPECT_THAT(s.message(), HasSubstr("%2F"));
  EXPECT_THAT(s.message(), ::testing::Not(HasSubstr("34")));
  EXPECT_FALSE(ValidateCameraUrl("http://cam/video?user=a@b").ok());
  EXPECT_TRUE(ValidateCameraUrl("rtsp://admin:12%2F34@10.0.0.5/stream").ok());
  EXPECT_TRUE(ValidateCameraUrl("rtsp://admin:p@ss@10.0.0.5/stream").ok());
}

TEST(ValidateCameraUrl, AnUnsupportedUrlWithUserInfoIsNotRepeated) {
  for (const char* url : {"ftp://admin:hunter2@cam/s", "rtsp:/admin:hunter2@cam/s"}) {
    engine::Status s = ValidateCameraUrl(url);
    ASSERT_FALSE(s.ok()) << url;
    EXPECT_THAT(s.message(), HasSubstr("not a supported source")) << url;
    EXPECT_THAT(s.message(), ::testing::Not(HasSubstr("hunter2"))) << url;
  }
  EXPECT_THAT(ValidateCameraUrl("ftp://cam/s").message(), HasSubstr("'ftp://cam/s'"));
}

TEST(ParseCameraCreate, StarsForAPasswordAreRefusedAtCreation) {
  std::vector<FieldError> errors;
  auto create = ParseCameraCreate(
      nlohmann::json::parse(R"({"name":"a","url":"rtsp://admin:***@10.0.0.5/s"})"), &errors);
  EXPECT_FALSE(create.has_value());
  ASSERT_EQ(errors.size(), 1u);
  EXPECT_EQ(errors[0].field, "/url");
  EXPECT_THAT(errors[0].detail, HasSubstr("send the password itself"));
  // A patch's stars are the resource's to resolve against the stored camera.
  errors.clear();
  EXPECT_TRUE(
      ParseCameraPatch(nlohmann::json::parse(R"({"url":"rtsp://admin:***@10.0.0.5/s"})"), &errors)
          .has_value());
}

TEST(CameraOptions, ParsedNormalisedAndChecked) {
  std::vector<FieldError> errors;
  auto create = ParseCameraCreate(
      nlohmann::json::parse(R"({"name":"a","url":"sim://demo",)"
                            R"("options":{"model":"mog2","shadow":"colour+band","grey":true,)"
                            R"("max_range_m":35.5,"detector":"cnn","detect_fps":5,)"
                            R"("analysis_long_side":640}})"),
      &errors);
  ASSERT_TRUE(create.has_value()) << (errors.empty() ? "" : errors[0].detail);
  EXPECT_EQ(create->options.model, "mog2");
  EXPECT_EQ(create->options.shadow, "both");  // band + colour, by its name
  EXPECT_TRUE(create->options.grey);
  EXPECT_EQ(create->options.max_range_m, 35.5);
  EXPECT_EQ(create->options.detector, "cnn");
  EXPECT_EQ(create->options.detect_fps, 5);
  EXPECT_EQ(create->options.analysis_long_side, 640);
  // Left out: the defaults. A patch with options replaces them all.
  auto patch = ParseCameraPatch(nlohmann::json::parse(R"({"options":{"grey":true}})"), &errors);
  ASSERT_TRUE(patch.has_value());
  EXPECT_EQ(patch->options, (CameraOptions{"ours", "both", true, 0, "hybrid", 0, 800}));
  // 0: the stream's own size.
  auto full =
      ParseCameraPatch(nlohmann::json::parse(R"({"options":{"analysis_long_side":0}})"), &errors);
  ASSERT_TRUE(full.has_value());
  EXPECT_EQ(full->options->analysis_long_side, 0);
  EXPECT_FALSE(patch->empty());

  struct Case {
    const char* body;
    const char* field;
    const char* why;
  };
  for (const Case& c :
       {Case{R"({"options":{"model":"gmm"}})", "/options/model", "ours"},
        Case{R"({"options":{"shadow":"sunlight"}})", "/options/shadow", "shadow"},
        Case{R"({"options":{"grey":"yes"}})", "/options/grey", "true or false"},
        Case{R"({"options":{"max_range_m":-1}})", "/options/max_range_m", "metres"},
        Case{R"({"options":{"max_range_m":"far"}})", "/options/max_range_m", "metres"},
        Case{R"({"options":{"speed":2}})", "/options/speed", "unknown option"},
        Case{R"({"options":{"detector":"yolo"}})", "/options/detector", R"("motion", "cnn" or)"},
        Case{R"({"options":{"detector":"CNN"}})", "/options/detector", "hybrid"},
        Case{R"({"options":{"detector":1}})", "/options/detector", "hybrid"},
        Case{R"({"options":{"detector":null}})", "/options/detector", "hybrid"},
        Case{R"({"options":{"detect_fps":-1}})", "/options/detect_fps", "frames a second"},
        Case{R"({"options":{"detect_fps":"5"}})", "/options/detect_fps", "frames a second"},
        Case{R"({"options":{"detect_fps":1001}})", "/options/detect_fps", "1000"},
        Case{R"({"options":{"analysis_long_side":32}})", "/options/analysis_long_side", "64"},
        Case{R"({"options":{"analysis_long_side":640.5}})", "/options/analysis_long_side",
             "whole number"},
        Case{R"({"options":{"analysis_long_side":9000}})", "/options/analysis_long_side", "8192"},
        Case{R"({"options":[1]})", "/options", "object"}}) {
    std::vector<FieldError> e;
    EXPECT_FALSE(ParseCameraPatch(nlohmann::json::parse(c.body), &e).has_value()) << c.body;
    ASSERT_EQ(e.size(), 1u) << c.body;
    EXPECT_EQ(e[0].field, c.field) << c.body;
    EXPECT_THAT(e[0].detail, HasSubstr(c.why)) << c.body;
  }
}

// Every detector kind is taken and given back as sent; the JSON form reads back to the same
// options (the store keeps them as that text).
TEST(CameraOptions, DetectorKindsRoundTrip) {
  for (std::string_view kind : kDetectorKinds) {
    std::vector<FieldError> errors;
    auto options = ParseCameraOptions(
        nlohmann::json{{"detector", std::string(kind)}, {"grey", true}}, "/options", &errors);
    ASSERT_TRUE(options.has_value()) << kind;
    EXPECT_EQ(options->detector, kind);
    nlohmann::json text = nlohmann::json::parse(CameraOptionsToJson(*options).dump());
    EXPECT_EQ(text["detector"], kind);
    auto back = ParseCameraOptions(text, "/options", &errors);
    ASSERT_TRUE(back.has_value()) << kind;
    EXPECT_EQ(*back, *options);
  }
  // Options stored before the detector was one (migrations/0004's default text) read as hybrid.
  std::vector<FieldError> errors;
  auto old =
      ParseCameraOptions(nlohmann::json::parse(R"({"model":"ours","shadow":"both","grey":false})"),
                         "/options", &errors);
  ASSERT_TRUE(old.has_value());
  EXPECT_EQ(old->detector, "hybrid");
}

TEST(FormatTimestamp, Rfc3339Utc) {
  EXPECT_EQ(FormatTimestamp(0), "1970-01-01T00:00:00.000Z");
  EXPECT_EQ(FormatTimestamp(951782400007), "2000-02-29T00:00:00.007Z");
  EXPECT_EQ(FormatTimestamp(-1), "1969-12-31T23:59:59.999Z");
}

}  // namespace
}  // namespace campos::api
