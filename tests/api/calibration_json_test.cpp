// The calibration JSON: round trips, and every kind of bad input named by its field.
#include "api/calibration_json.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

namespace campos::api {
namespace {

using nlohmann::json;
using ::testing::HasSubstr;

engine::calib::Calibration Sample() {
  engine::calib::Calibration c;
  c.camera.image_size = {768, 576};
  c.camera.intrinsics = {812.5, 809.25, 384.1, 287.9, 0.5};
  c.camera.distortion = {engine::calib::DistortionModel::kOpenCv, -0.2, 0.05, 0.001, -0.002, 0.01};
  const Eigen::Vector3d centre(3, -12, 6.5);
  c.camera.rotation = engine::calib::LookAtRotation(centre, Eigen::Vector3d(0, 5, 0));
  c.camera.translation = -c.camera.rotation * centre;
  c.ground_z_m = 0.25;
  c.source = "points";
  return c;
}

std::string Fields(const std::vector<FieldError>& errors) {
  std::string out;
  for (const auto& e : errors) out += e.field + ": " + e.detail + "\n";
  return out;
}

TEST(CalibrationJson, RoundTripsExactly) {
  const auto c = Sample();
  json j = json::parse(CalibrationToJson(c).dump());
  EXPECT_EQ(j["version"], 1);
  EXPECT_NEAR(j["camera_centre_m"][2].get<double>(), 6.5, 1e-12);
  std::vector<FieldError> errors;
  auto back = ParseCalibration(j, &errors);
  ASSERT_TRUE(back) << Fields(errors);
  EXPECT_EQ(back->camera.image_size, c.camera.image_size);
  EXPECT_EQ(back->camera.intrinsics.fy, c.camera.intrinsics.fy);
  EXPECT_EQ(back->camera.distortion.model, engine::calib::DistortionModel::kOpenCv);
  EXPECT_EQ(back->camera.distortion.k3, 0.01);
  EXPECT_EQ(back->camera.rotation, c.camera.rotation);
  EXPECT_EQ(back->camera.translation, c.camera.translation);
  EXPECT_EQ(back->ground_z_m, 0.25);
  EXPECT_EQ(back->source, "points");
}

TEST(CalibrationJson, EveryFaultIsNamed) {
  json j = json::parse(CalibrationToJson(Sample()).dump());
  j["intrinsics"]["fx"] = "800";
  j["distortion"]["model"] = "fisheye";
  j["camera_from_world"]["translation_m"] = {1, 2};
  j["colour"] = "blue";
  j.erase("image_size");
  std::vector<FieldError> errors;
  EXPECT_FALSE(ParseCalibration(j, &errors));
  const std::string all = Fields(errors);
  EXPECT_THAT(all, HasSubstr("/intrinsics/fx: fx must be a number"));
  EXPECT_THAT(all, HasSubstr("/distortion/model"));
  EXPECT_THAT(all, HasSubstr("/camera_from_world/translation_m: must be an array of 3"));
  EXPECT_THAT(all, HasSubstr("/colour: unknown field"));
  EXPECT_THAT(all, HasSubstr("/image_size: image_size is required"));
}

TEST(CalibrationJson, ARotationThatIsNotOneIsRefused) {
  json j = json::parse(CalibrationToJson(Sample()).dump());
  j["camera_from_world"]["rotation"][0][0] = 2.0;
  std::vector<FieldError> errors;
  EXPECT_FALSE(ParseCalibration(j, &errors));
  EXPECT_THAT(Fields(errors), HasSubstr("orthonormal"));
  j = json::parse(CalibrationToJson(Sample()).dump());
  j["version"] = 2;
  errors.clear();
  EXPECT_FALSE(ParseCalibration(j, &errors));
  EXPECT_THAT(Fields(errors), HasSubstr("/version"));
  errors.clear();
  EXPECT_FALSE(ParseCalibration(json::array(), &errors));
  EXPECT_THAT(Fields(errors), HasSubstr("JSON object"));
}

TEST(CalibrationJson, QualityWritesNaNAsNull) {
  engine::calib::QualityReport q;
  q.points.push_back({"behind", {1, 2}, {0, 0, -5}, {NAN, NAN}, NAN, NAN, true});
  q.grid = {2, 1, 10, {0.01, NAN}};
  json j = json::parse(QualityToJson(q).dump());
  EXPECT_TRUE(j["points"][0]["reprojection_px"].is_null());
  EXPECT_EQ(j["error_grid"]["metres_per_px"][0], 0.01);
  EXPECT_TRUE(j["error_grid"]["metres_per_px"][1].is_null());
}

}  // namespace
}  // namespace campos::api
